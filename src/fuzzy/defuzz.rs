//! Defuzzifiers: integral ones that sample the aggregated fuzzy set at an explicit
//! resolution, and weighted ones that combine the activated terms directly.

use std::fmt;
use std::str::FromStr;

use super::SyntaxError;
use super::op::{is_eq, is_ge, is_gt, is_le, is_lt};

/// fuzzylite 6's resolution when a file names an integral defuzzifier without one.
pub const DEFAULT_RESOLUTION: usize = 100;

/// How a weighted defuzzifier reads a term's value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightedKind {
    /// Takagi–Sugeno when the first activated term is `Constant` or `Linear`, else Tsukamoto.
    Automatic,
    TakagiSugeno,
    Tsukamoto,
}

/// The closed set of defuzzifiers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Defuzzifier {
    /// Midpoint-rule centroid with the given number of samples.
    Centroid(usize),
    Bisector(usize),
    SmallestOfMaximum(usize),
    MeanOfMaximum(usize),
    LargestOfMaximum(usize),
    WeightedAverage(WeightedKind),
    WeightedSum(WeightedKind),
}

impl Defuzzifier {
    /// The `.fll` token of the defuzzifier's class.
    pub fn name(self) -> &'static str {
        match self {
            Defuzzifier::Centroid(_) => "Centroid",
            Defuzzifier::Bisector(_) => "Bisector",
            Defuzzifier::SmallestOfMaximum(_) => "SmallestOfMaximum",
            Defuzzifier::MeanOfMaximum(_) => "MeanOfMaximum",
            Defuzzifier::LargestOfMaximum(_) => "LargestOfMaximum",
            Defuzzifier::WeightedAverage(_) => "WeightedAverage",
            Defuzzifier::WeightedSum(_) => "WeightedSum",
        }
    }

    /// The resolution of an integral defuzzifier.
    pub fn resolution(self) -> Option<usize> {
        match self {
            Defuzzifier::Centroid(r)
            | Defuzzifier::Bisector(r)
            | Defuzzifier::SmallestOfMaximum(r)
            | Defuzzifier::MeanOfMaximum(r)
            | Defuzzifier::LargestOfMaximum(r) => Some(r),
            _ => None,
        }
    }

    /// The same defuzzifier at another resolution (weighted ones are unchanged).
    pub fn with_resolution(self, r: usize) -> Self {
        match self {
            Defuzzifier::Centroid(_) => Defuzzifier::Centroid(r),
            Defuzzifier::Bisector(_) => Defuzzifier::Bisector(r),
            Defuzzifier::SmallestOfMaximum(_) => Defuzzifier::SmallestOfMaximum(r),
            Defuzzifier::MeanOfMaximum(_) => Defuzzifier::MeanOfMaximum(r),
            Defuzzifier::LargestOfMaximum(_) => Defuzzifier::LargestOfMaximum(r),
            w => w,
        }
    }

    /// Whether it samples the aggregated fuzzy set (needs aggregation and implication).
    pub fn is_integral(self) -> bool {
        self.resolution().is_some()
    }

    /// The abscissae an integral defuzzifier samples: the midpoints of `n` equal cells of
    /// `[min, max]` (fuzzylite's midpoint rule).
    pub fn sample_points(min: f64, max: f64, n: usize) -> Vec<f64> {
        let dx = (max - min) / n as f64;
        (0..n).map(|i| min + (i as f64 + 0.5) * dx).collect()
    }

    /// Defuzzifies the fuzzy set `mu` on `[min, max]` (integral defuzzifiers only; weighted
    /// ones are computed by the evaluator from the activated terms).
    pub fn integrate(self, min: f64, max: f64, mu: impl Fn(f64) -> f64) -> f64 {
        let Some(n) = self.resolution() else {
            return f64::NAN;
        };
        let xs = Self::sample_points(min, max, n);
        let ys: Vec<f64> = xs.iter().map(|&x| mu(x)).collect();
        self.reduce(min, max, &xs, &ys, 0..n)
    }

    /// Defuzzifies sampled memberships `ys` at [`sample_points`](Self::sample_points) `xs`;
    /// `ys` is zero outside `support` (the Centroid sums only there).
    pub fn reduce(self, min: f64, max: f64, xs: &[f64], ys: &[f64], support: std::ops::Range<usize>) -> f64 {
        let n = xs.len().min(ys.len());
        if !(min + max).is_finite() || n == 0 {
            return f64::NAN;
        }
        let dx = (max - min) / n as f64;
        match self {
            Defuzzifier::Centroid(_) => {
                // Four partial sums: the loop is latency-bound otherwise. The result differs
                // from a single running sum by rounding only (~1e-16 relative).
                let (xs, ys) =
                    (&xs[support.start.min(n)..support.end.min(n)], &ys[support.start.min(n)..support.end.min(n)]);
                let (mut a, mut m) = ([0.0f64; 4], [0.0f64; 4]);
                let (xc, yc) = (xs.chunks_exact(4), ys.chunks_exact(4));
                let (xr, yr) = (xc.remainder(), yc.remainder());
                for (x, y) in xc.zip(yc) {
                    for k in 0..4 {
                        m[k] += y[k] * x[k];
                        a[k] += y[k];
                    }
                }
                for (x, y) in xr.iter().zip(yr) {
                    m[0] += y * x;
                    a[0] += y;
                }
                ((m[0] + m[1]) + (m[2] + m[3])) / ((a[0] + a[1]) + (a[2] + a[3]))
            }
            Defuzzifier::Bisector(_) => {
                // Accumulate from both ends, always extending the smaller side; the final
                // inverse-weighted average compensates the last half-step.
                let (mut left_area, mut right_area) = (0.0, 0.0);
                let (mut x_left, mut x_right) = (min, max);
                let (mut left, mut right) = (0usize, 0usize);
                for _ in 0..n {
                    if is_le(left_area, right_area) {
                        x_left = min + (left as f64 + 0.5) * dx;
                        left_area += ys[left];
                        left += 1;
                    } else {
                        x_right = max - (right as f64 + 0.5) * dx;
                        right_area += ys[n - 1 - right];
                        right += 1;
                    }
                }
                (left_area * x_right + right_area * x_left) / (left_area + right_area)
            }
            Defuzzifier::SmallestOfMaximum(_) => {
                let (mut ymax, mut xs_) = (-1.0, min);
                for i in 0..n {
                    if is_gt(ys[i], ymax) {
                        ymax = ys[i];
                        xs_ = xs[i];
                    }
                }
                xs_
            }
            Defuzzifier::LargestOfMaximum(_) => {
                let (mut ymax, mut xl) = (-1.0, max);
                for i in 0..n {
                    if is_ge(ys[i], ymax) {
                        ymax = ys[i];
                        xl = xs[i];
                    }
                }
                xl
            }
            Defuzzifier::MeanOfMaximum(_) => {
                // The mean of the first plateau of maximum membership.
                let (mut ymax, mut xs_, mut xl) = (-1.0, min, max);
                let mut same_plateau = false;
                for i in 0..n {
                    let y = ys[i];
                    if is_gt(y, ymax) {
                        ymax = y;
                        xs_ = xs[i];
                        xl = xs[i];
                        same_plateau = true;
                    } else if is_eq(y, ymax) && same_plateau {
                        xl = xs[i];
                    } else if is_lt(y, ymax) {
                        same_plateau = false;
                    }
                }
                (xl + xs_) / 2.0
            }
            Defuzzifier::WeightedAverage(_) | Defuzzifier::WeightedSum(_) => f64::NAN,
        }
    }

    /// Defuzzifies sampled memberships `ys` at MATLAB's points `xs` (both ends included) as
    /// MATLAB's Fuzzy Logic Toolbox does; `ys` is zero outside `support`. `None` when the set is
    /// empty (no membership above zero), where MATLAB returns the middle of the range.
    ///
    /// Centroid: Σμx/Σμ. Bisector: the first point where the running sum of μ reaches half of
    /// the total. Mean of maximum: the mean of every point where μ equals its maximum (exactly).
    /// Smallest / largest of maximum: of those points, the one of smallest / largest absolute
    /// value (the first, in increasing x, of equal ones).
    pub fn reduce_matlab(self, xs: &[f64], ys: &[f64], support: std::ops::Range<usize>) -> Option<f64> {
        let n = xs.len().min(ys.len());
        let (lo, hi) = (support.start.min(n), support.end.min(n).max(support.start.min(n)));
        let (xs, ys) = (&xs[lo..hi], &ys[lo..hi]);
        match self {
            Defuzzifier::Centroid(_) => {
                let (mut m, mut a) = (0.0, 0.0);
                for (x, y) in xs.iter().zip(ys) {
                    m += y * x;
                    a += y;
                }
                (a > 0.0).then(|| m / a)
            }
            Defuzzifier::Bisector(_) => {
                let total: f64 = ys.iter().sum();
                if total.is_nan() || total <= 0.0 {
                    return None;
                }
                let mut run = 0.0;
                for (x, y) in xs.iter().zip(ys) {
                    run += y;
                    if run >= total / 2.0 {
                        return Some(*x);
                    }
                }
                xs.last().copied()
            }
            Defuzzifier::MeanOfMaximum(_) | Defuzzifier::SmallestOfMaximum(_) | Defuzzifier::LargestOfMaximum(_) => {
                let ymax = ys.iter().copied().fold(0.0f64, f64::max);
                if ymax <= 0.0 {
                    return None;
                }
                let maxima = xs.iter().zip(ys).filter(|(_, y)| **y == ymax).map(|(x, _)| *x);
                Some(match self {
                    Defuzzifier::MeanOfMaximum(_) => {
                        let (sum, count) = maxima.fold((0.0, 0usize), |(s, c), x| (s + x, c + 1));
                        sum / count as f64
                    }
                    Defuzzifier::SmallestOfMaximum(_) => {
                        maxima.reduce(|best, x| if x.abs() < best.abs() { x } else { best })?
                    }
                    _ => maxima.reduce(|best, x| if x.abs() > best.abs() { x } else { best })?,
                })
            }
            Defuzzifier::WeightedAverage(_) | Defuzzifier::WeightedSum(_) => Some(f64::NAN),
        }
    }
}

impl fmt::Display for Defuzzifier {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Defuzzifier::WeightedAverage(k) | Defuzzifier::WeightedSum(k) => {
                f.write_str(self.name())?;
                match k {
                    WeightedKind::Automatic => Ok(()),
                    WeightedKind::TakagiSugeno => f.write_str(" TakagiSugeno"),
                    WeightedKind::Tsukamoto => f.write_str(" Tsukamoto"),
                }
            }
            d => write!(f, "{} {}", d.name(), d.resolution().unwrap_or(DEFAULT_RESOLUTION)),
        }
    }
}

impl FromStr for Defuzzifier {
    type Err = SyntaxError;
    /// Parses `Centroid 200`, `MeanOfMaximum`, `WeightedAverage TakagiSugeno`, ….
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = s.split_whitespace().collect();
        let Some(&name) = parts.first() else {
            return Err(SyntaxError::Malformed("empty defuzzifier"));
        };
        let item = || format!("defuzzifier {name}");
        if parts.len() > 2 {
            return Err(SyntaxError::Unexpected { item: item(), found: parts[2].into() });
        }
        let integral = |f: fn(usize) -> Defuzzifier| -> Result<Defuzzifier, SyntaxError> {
            match parts.get(1) {
                None => Ok(f(DEFAULT_RESOLUTION)),
                Some(r) => match r.parse::<usize>() {
                    Ok(n) if n > 0 => Ok(f(n)),
                    _ => Err(SyntaxError::Expected {
                        item: item(),
                        expected: "a positive resolution",
                        found: r.to_string(),
                    }),
                },
            }
        };
        let weighted = |f: fn(WeightedKind) -> Defuzzifier| -> Result<Defuzzifier, SyntaxError> {
            match parts.get(1).copied() {
                None | Some("Automatic") => Ok(f(WeightedKind::Automatic)),
                Some("TakagiSugeno") => Ok(f(WeightedKind::TakagiSugeno)),
                Some("Tsukamoto") => Ok(f(WeightedKind::Tsukamoto)),
                Some(k) => Err(SyntaxError::Expected {
                    item: item(),
                    expected: "Automatic, TakagiSugeno or Tsukamoto",
                    found: k.to_string(),
                }),
            }
        };
        match name {
            "Centroid" => integral(Defuzzifier::Centroid),
            "Bisector" => integral(Defuzzifier::Bisector),
            "SmallestOfMaximum" => integral(Defuzzifier::SmallestOfMaximum),
            "MeanOfMaximum" => integral(Defuzzifier::MeanOfMaximum),
            "LargestOfMaximum" => integral(Defuzzifier::LargestOfMaximum),
            "WeightedAverage" => weighted(Defuzzifier::WeightedAverage),
            "WeightedSum" => weighted(Defuzzifier::WeightedSum),
            other => Err(SyntaxError::Unknown {
                what: "defuzzifier",
                found: other.to_string(),
                expected: "Centroid, Bisector, SmallestOfMaximum, MeanOfMaximum, LargestOfMaximum, WeightedAverage, WeightedSum".into(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centroid_of_a_symmetric_set_is_its_centre() {
        let c = Defuzzifier::Centroid(200).integrate(0.0, 1.0, |x| 1.0 - (2.0 * x - 1.0).abs());
        assert!((c - 0.5).abs() < 1e-12);
        let b = Defuzzifier::Bisector(200).integrate(0.0, 1.0, |x| 1.0 - (2.0 * x - 1.0).abs());
        assert!((b - 0.5).abs() < 1e-9);
    }

    #[test]
    fn maxima() {
        let mu = |x: f64| if (0.2..=0.4).contains(&x) { 1.0 } else { 0.1 };
        let som = Defuzzifier::SmallestOfMaximum(100).integrate(0.0, 1.0, mu);
        let lom = Defuzzifier::LargestOfMaximum(100).integrate(0.0, 1.0, mu);
        let mom = Defuzzifier::MeanOfMaximum(100).integrate(0.0, 1.0, mu);
        assert!((som - 0.205).abs() < 1e-12 && (lom - 0.395).abs() < 1e-12 && (mom - 0.3).abs() < 1e-12);
    }

    #[test]
    fn matlab_reductions() {
        // Points -1, -0.5, 0, 0.5, 1; two equal maxima at -0.5 and 1.
        let xs = [-1.0, -0.5, 0.0, 0.5, 1.0];
        let ys = [0.0, 1.0, 0.5, 0.25, 1.0];
        let r = |d: Defuzzifier| d.reduce_matlab(&xs, &ys, 0..5).unwrap();
        assert!((r(Defuzzifier::Centroid(5)) - (-0.5 + 0.125 + 1.0) / 2.75).abs() < 1e-15);
        // Running sums 0, 1, 1.5, 1.75, 2.75: half is 1.375, first reached at 0.
        assert_eq!(r(Defuzzifier::Bisector(5)), 0.0);
        assert_eq!(r(Defuzzifier::MeanOfMaximum(5)), 0.25);
        assert_eq!(r(Defuzzifier::SmallestOfMaximum(5)), -0.5);
        assert_eq!(r(Defuzzifier::LargestOfMaximum(5)), 1.0);
        assert_eq!(Defuzzifier::Centroid(5).reduce_matlab(&xs, &[0.0; 5], 0..5), None);
        assert_eq!(Defuzzifier::LargestOfMaximum(5).reduce_matlab(&xs, &ys, 0..0), None);
    }

    #[test]
    fn tokens_round_trip() {
        for d in [
            Defuzzifier::Centroid(200),
            Defuzzifier::MeanOfMaximum(500),
            Defuzzifier::WeightedAverage(WeightedKind::TakagiSugeno),
            Defuzzifier::WeightedSum(WeightedKind::Automatic),
        ] {
            assert_eq!(d.to_string().parse::<Defuzzifier>().unwrap(), d);
        }
        assert!("Centroid 0".parse::<Defuzzifier>().is_err());
        assert!("Middle".parse::<Defuzzifier>().is_err());
    }
}
