//! The statistics a robustness claim needs: intervals for a failure rate (Wilson) and for a
//! mean (Student's t), and the two tests a report uses to compare a controller with a
//! reference on the same seeds: Fisher's exact test on the failure counts and the
//! Mann–Whitney U test on a metric of the runs both controllers kept up.
//!
//! Everything here is closed-form or exact enumeration: no random numbers, so a report's
//! verdicts are the same bytes on every machine.

/// The 0.975 quantile of the standard normal distribution (two-sided 95 %).
pub const Z95: f64 = 1.959_963_984_540_054;

/// The Wilson score interval for `k` successes in `n` trials at normal quantile `z`
/// (`Z95` for 95 %). `(NaN, NaN)` when `n == 0`.
pub fn wilson(k: usize, n: usize, z: f64) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    // At k = 0 or k = n the bound is exactly 0 or 1 (rounding aside).
    let lo = if k == 0.0 { 0.0 } else { (centre - half).max(0.0) };
    let hi = if k == n { 1.0 } else { (centre + half).min(1.0) };
    (lo, hi)
}

/// The 95 % confidence interval of the mean of `v` (Student's t with `n − 1` degrees of
/// freedom). `(NaN, NaN)` with fewer than two values.
pub fn mean_ci95(v: &[f64]) -> (f64, f64) {
    if v.len() < 2 {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    let half = student_t_quantile(0.975, n - 1.0) * (var / n).sqrt();
    (mean - half, mean + half)
}

/// `ln Γ(x)` for `x > 0` (Lanczos, g = 7, nine coefficients; relative error about 1e-15).
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x)Γ(1−x) = π / sin(πx).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularised incomplete beta function `I_x(a, b)` (continued fraction, modified
/// Lentz; absolute error below 1e-14 in the range the t distribution uses).
pub fn incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    // The continued fraction converges fast for x < (a + 1) / (a + b + 2); use the symmetry
    // I_x(a, b) = 1 − I_{1−x}(b, a) otherwise.
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - incomplete_beta(b, a, 1.0 - x);
    }
    const TINY: f64 = 1e-300;
    let mut c = 1.0;
    let mut d = 1.0 - (a + b) * x / (a + 1.0);
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut f = d;
    for m in 1..=300 {
        let m = m as f64;
        let num = m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m));
        for num in [num, -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0))] {
            d = 1.0 + num * d;
            if d.abs() < TINY {
                d = TINY;
            }
            c = 1.0 + num / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            f *= c * d;
        }
        if (c * d - 1.0).abs() < 1e-16 {
            break;
        }
    }
    ln_front.exp() * f / a
}

/// The cumulative distribution function of Student's t with `df` degrees of freedom.
pub fn student_t_cdf(t: f64, df: f64) -> f64 {
    let x = df / (df + t * t);
    let tail = 0.5 * incomplete_beta(0.5 * df, 0.5, x);
    if t >= 0.0 { 1.0 - tail } else { tail }
}

/// The `p` quantile of Student's t with `df` degrees of freedom (`0 < p < 1`), by bisection
/// on [`student_t_cdf`] to 1e-13.
pub fn student_t_quantile(p: f64, df: f64) -> f64 {
    if p == 0.5 {
        return 0.0;
    }
    let (mut lo, mut hi) = (-1.0, 1.0);
    while student_t_cdf(lo, df) > p {
        lo *= 2.0;
    }
    while student_t_cdf(hi, df) < p {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if student_t_cdf(mid, df) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-13 * hi.abs().max(1.0) {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// The standard normal CDF (through the complementary error function of [`erfc`]).
pub fn normal_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

/// The complementary error function: `erfc(x) = Q(½, x²)` for `x ≥ 0`, the regularised upper
/// incomplete gamma function, by its series for small `x` and Lentz's continued fraction
/// otherwise (relative error about 1e-14; no cancellation in the far tail).
pub fn erfc(x: f64) -> f64 {
    if x < 0.0 {
        return 2.0 - erfc(-x);
    }
    let a: f64 = 0.5;
    let y = x * x;
    if y < 1.5 {
        // P(a, y) by its series; erfc = 1 − P.
        let mut sum = 1.0 / a;
        let mut term = 1.0 / a;
        let mut n = 1.0;
        while term.abs() > 1e-17 * sum.abs() {
            term *= y / (a + n);
            sum += term;
            n += 1.0;
        }
        let p = sum * (-y + a * y.ln() - ln_gamma(a)).exp();
        return 1.0 - p;
    }
    // Q(a, y) by Lentz's continued fraction.
    const TINY: f64 = 1e-300;
    let mut b = y + 1.0 - a;
    let mut c = 1.0 / TINY;
    let mut d = 1.0 / b;
    let mut h = d;
    for i in 1..=300 {
        let an = -(i as f64) * (i as f64 - a);
        b += 2.0;
        d = an * d + b;
        if d.abs() < TINY {
            d = TINY;
        }
        c = b + an / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    (-y + a * y.ln() - ln_gamma(a)).exp() * h
}

/// `ln C(n, k)`.
fn ln_choose(n: usize, k: usize) -> f64 {
    ln_gamma(n as f64 + 1.0) - ln_gamma(k as f64 + 1.0) - ln_gamma((n - k) as f64 + 1.0)
}

/// Fisher's exact test, two-sided, on the 2×2 table `[[a, b], [c, d]]` (rows: the two
/// controllers; columns: failed, kept up). The p-value sums the probabilities of every table
/// with the same margins that is no more likely than the observed one (relative tolerance
/// 1e-7, as R's `fisher.test`).
pub fn fisher_exact(a: usize, b: usize, c: usize, d: usize) -> f64 {
    let (r1, c1, n) = (a + b, a + c, a + b + c + d);
    if n == 0 {
        return 1.0;
    }
    let ln_p = |x: usize| ln_choose(r1, x) + ln_choose(n - r1, c1 - x) - ln_choose(n, c1);
    let lo = c1.saturating_sub(n - r1);
    let hi = r1.min(c1);
    let observed = ln_p(a);
    let mut p = 0.0;
    for x in lo..=hi {
        let q = ln_p(x);
        if q <= observed + 1e-7_f64.ln_1p() {
            p += q.exp();
        }
    }
    p.min(1.0)
}

/// The Mann–Whitney U test, two-sided: `U` of `x` (the number of pairs with `x` above `y`,
/// ties counting one half) and its p-value. Exact (enumerated null distribution) when both
/// samples have at most 20 values and there are no ties; otherwise the normal approximation
/// with the tie correction and a continuity correction of ½ (as SciPy's `mannwhitneyu`).
/// `None` when a sample is empty.
pub fn mann_whitney(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let (n1, n2) = (x.len(), y.len());
    if n1 == 0 || n2 == 0 {
        return None;
    }
    // Ranks of the pooled sample, ties at mid-rank.
    let mut pooled: Vec<(f64, usize)> = x.iter().map(|&v| (v, 0)).chain(y.iter().map(|&v| (v, 1))).collect();
    pooled.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = pooled.len();
    let mut rank_sum_x = 0.0;
    let mut tie_term = 0.0;
    let mut i = 0;
    while i < n {
        let mut j = i;
        while j + 1 < n && pooled[j + 1].0 == pooled[i].0 {
            j += 1;
        }
        let rank = 0.5 * ((i + 1) + (j + 1)) as f64;
        let t = (j - i + 1) as f64;
        tie_term += t * t * t - t;
        for item in &pooled[i..=j] {
            if item.1 == 0 {
                rank_sum_x += rank;
            }
        }
        i = j + 1;
    }
    let (f1, f2) = (n1 as f64, n2 as f64);
    let u = rank_sum_x - f1 * (f1 + 1.0) / 2.0;
    let mean = f1 * f2 / 2.0;
    if tie_term == 0.0 && n1 <= 20 && n2 <= 20 {
        // Exact: counts of U values over all C(n1 + n2, n1) arrangements, by the recurrence
        // c(m, k, u) = c(m − 1, k, u − k) + c(m, k − 1, u) (the largest value from x or y).
        let max_u = n1 * n2;
        // counts[i][j][u]: i values of x, j of y.
        let mut prev: Vec<Vec<f64>> = vec![vec![0.0; max_u + 1]; n2 + 1];
        for row in prev.iter_mut() {
            row[0] = 1.0;
        }
        for i in 1..=n1 {
            let mut cur: Vec<Vec<f64>> = vec![vec![0.0; max_u + 1]; n2 + 1];
            cur[0][0] = 1.0;
            for j in 1..=n2 {
                for uu in 0..=i * j {
                    let from_x = if uu >= j { prev[j][uu - j] } else { 0.0 };
                    let from_y = cur[j - 1][uu];
                    cur[j][uu] = from_x + from_y;
                }
            }
            prev = cur;
        }
        let counts = &prev[n2];
        let total: f64 = counts.iter().sum();
        let ui = u.round() as usize;
        let (lo, hi) = if u >= mean { (max_u - ui, ui) } else { (ui, max_u - ui) };
        let tail_lo: f64 = counts[..=lo].iter().sum::<f64>() / total;
        let tail_hi: f64 = counts[hi..].iter().sum::<f64>() / total;
        return Some((u, (tail_lo + tail_hi).min(1.0)));
    }
    let var = f1 * f2 / 12.0 * ((n as f64 + 1.0) - tie_term / (n as f64 * (n as f64 - 1.0)));
    if var <= 0.0 {
        return Some((u, 1.0));
    }
    let z = ((u - mean).abs() - 0.5).max(0.0) / var.sqrt();
    Some((u, erfc(z / std::f64::consts::SQRT_2).min(1.0)))
}

/// What a test at 5 % says of a controller against a reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Better,
    Worse,
    NoDifference,
}

impl Verdict {
    /// `better` when `p < 0.05` and the controller's statistic is lower (fewer failures, lower
    /// ISE), `worse` when it is higher, else `no_difference`.
    pub fn of(p: f64, lower: bool, higher: bool) -> Self {
        if p.is_nan() || p >= 0.05 {
            Verdict::NoDifference
        } else if lower {
            Verdict::Better
        } else if higher {
            Verdict::Worse
        } else {
            Verdict::NoDifference
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Better => "better",
            Verdict::Worse => "worse",
            Verdict::NoDifference => "no difference",
        }
    }
}

/// Mean and sample standard deviation (NaN, NaN for no values).
pub fn mean_sd(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 { v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (mean, var.sqrt())
}

/// One test's outcome against the reference.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Test {
    /// `fisher_exact` or `mann_whitney` (two-sided).
    pub test: &'static str,
    pub p: f64,
    pub verdict: Verdict,
    /// The runs the test used (for the metric: the seeds both controllers finished).
    pub runs: usize,
}

/// A controller's runs against the reference's on the same situation and seeds: Fisher's
/// exact test on the failure counts, and Mann–Whitney U on one metric (the scenario's compared
/// metric: the cart-pole's ISE, the manipulator's positioning error) of the seeds both
/// finished. Serialised as `{"controller", "failures", "<metric>"}`.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The reference's label.
    pub controller: String,
    pub failures: Test,
    /// The compared metric's name.
    pub metric: &'static str,
    /// `None` when no seed qualifies.
    pub on_metric: Option<Test>,
}

impl serde::Serialize for Comparison {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(Some(3))?;
        map.serialize_entry("controller", &self.controller)?;
        map.serialize_entry("failures", &self.failures)?;
        map.serialize_entry(self.metric, &self.on_metric)?;
        map.end()
    }
}

impl Comparison {
    /// The two tests on `(failed, metric)` per seed of a controller and of the reference (same
    /// seeds, same order); lower is better. A verdict says better or worse only where its test
    /// does at 5 %.
    pub fn of(runs: &[(bool, f64)], reference: &[(bool, f64)], label: &str, metric: &'static str) -> Comparison {
        let fails = |r: &[(bool, f64)]| r.iter().filter(|m| m.0).count();
        let (fa, fb) = (fails(runs), fails(reference));
        let p = fisher_exact(fa, runs.len() - fa, fb, reference.len() - fb);
        let failures = Test {
            test: "fisher_exact",
            p,
            verdict: Verdict::of(p, fa * reference.len() < fb * runs.len(), fa * reference.len() > fb * runs.len()),
            runs: runs.len() + reference.len(),
        };
        let (x, y): (Vec<f64>, Vec<f64>) =
            runs.iter().zip(reference).filter(|(a, b)| !a.0 && !b.0).map(|(a, b)| (a.1, b.1)).unzip();
        let on_metric = mann_whitney(&x, &y).map(|(u, p)| {
            let half = 0.5 * (x.len() * y.len()) as f64;
            Test { test: "mann_whitney", p, verdict: Verdict::of(p, u < half, u > half), runs: x.len() }
        });
        Comparison { controller: label.to_string(), failures, metric, on_metric }
    }
}
