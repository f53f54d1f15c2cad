//! The report's statistics against published values and an independent implementation.

use qfi::sim::stats::{Verdict, Z95, fisher_exact, mann_whitney, mean_ci95, student_t_quantile, wilson};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Newcombe (1998), "Two-sided confidence intervals for the single proportion", Statistics in
/// Medicine 17:857–872, Table I, method 3 (score interval without continuity correction),
/// printed to four decimals.
#[test]
fn wilson_matches_newcombe_1998() {
    for (k, n, lo, hi) in
        [(81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718)]
    {
        let (a, b) = wilson(k, n, Z95);
        assert!(close(a, lo, 5e-5) && close(b, hi, 5e-5), "{k}/{n}: [{a}, {b}] vs [{lo}, {hi}]");
    }
    // All failures: the upper bound is exactly 1.
    let (lo, hi) = wilson(20, 20, Z95);
    assert_eq!(hi, 1.0);
    assert!(close(lo, 1.0 - 0.1611, 5e-5));
    assert!(wilson(0, 0, Z95).0.is_nan());
}

/// Student's t quantiles as printed in every table (and as SciPy 1.x's `t.ppf(0.975, df)`).
#[test]
fn t_quantiles_match_the_tables() {
    for (df, q) in [
        (1.0, 12.706204736174694),
        (5.0, 2.5705818356363146),
        (10.0, 2.228138851986274),
        (30.0, 2.0422724563012378),
        (120.0, 1.9799304050824402),
    ] {
        let t = student_t_quantile(0.975, df);
        assert!(close(t, q, 1e-9), "df {df}: {t} vs {q}");
    }
    // scipy.stats.t.interval(0.95, 4, loc=mean, scale=sem) of these five values.
    let (lo, hi) = mean_ci95(&[0.1, 0.4, 0.35, 0.2, 0.8]);
    assert!(close(lo, 0.03682658737626482, 1e-10) && close(hi, 0.7031734126237352, 1e-10), "[{lo}, {hi}]");
    assert!(mean_ci95(&[1.0]).0.is_nan());
}

/// Fisher's lady tasting tea (Fisher 1935: 3 of 4 cups right, p = 34/70 two-sided) and the
/// dieting example of Wikipedia's "Fisher's exact test" article (p = 0.002759).
#[test]
fn fisher_matches_published_values() {
    assert!(close(fisher_exact(3, 1, 1, 3), 34.0 / 70.0, 1e-12));
    assert!(close(fisher_exact(1, 9, 11, 3), 0.0027594561852200836, 1e-12));
    // Symmetric in the rows and in the columns.
    assert!(close(fisher_exact(11, 3, 1, 9), 0.0027594561852200836, 1e-12));
    assert!(close(fisher_exact(9, 1, 3, 11), 0.0027594561852200836, 1e-12));
    // The shipped QFI's 109 of 500 S3 failures against 6 of 500 (issue 13): SciPy 1.x gives
    // 3.726770264850807e-28.
    let p = fisher_exact(109, 391, 6, 494);
    assert!((p / 3.726770264850807e-28 - 1.0).abs() < 1e-6, "{p}");
    // Equal tables: no evidence at all.
    assert!(close(fisher_exact(5, 95, 5, 95), 1.0, 1e-12));
    assert_eq!(fisher_exact(0, 0, 0, 0), 1.0);
}

#[allow(clippy::approx_constant)] // 3.14 is a data value, not π
/// Against SciPy 1.x's `mannwhitneyu(x, y, alternative="two-sided")`: exact without ties,
/// normal approximation with tie and continuity corrections otherwise.
#[test]
fn mann_whitney_matches_scipy() {
    // Exact: complete separation of 3 and 4 values, p = 2 / C(7, 3).
    let (u, p) = mann_whitney(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0, 7.0]).unwrap();
    assert_eq!(u, 0.0);
    assert!(close(p, 2.0 / 35.0, 1e-12), "{p}");
    // Exact, 9 and 9 values (Hollander & Wolfe's data with the ties broken).
    let x = [1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30];
    let y = [0.878, 0.647, 0.598, 2.05, 1.061, 1.29, 1.06, 3.14, 1.291];
    let (u, p) = mann_whitney(&x, &y).unwrap();
    assert_eq!(u, 58.0);
    assert!(close(p, 0.13591114767585355, 1e-12), "{p}");
    // With ties: the asymptotic test.
    let y = [0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29];
    let (u, p) = mann_whitney(&x, &y).unwrap();
    assert_eq!(u, 58.0);
    assert!(close(p, 0.13291945818531892, 1e-12), "{p}");
    // Larger samples with many ties (one decimal), 60 and 45 values.
    let a = [
        2.0, -2.6, 0.4, -0.6, -0.5, -0.2, -2.0, -0.2, -0.9, 3.3, 0.2, -0.4, -0.3, -0.7, -1.1, -0.4, 0.5, -0.2, 1.0,
        -0.2, 0.0, 1.5, 0.5, -0.5, -0.2, 0.5, 1.9, -0.3, -0.2, 1.0, -0.9, -0.3, 0.9, 0.6, 0.1, 0.7, -2.8, 1.0, -1.0,
        -1.7, 0.3, 0.7, -0.4, -1.1, 0.0, -0.1, 1.4, 0.7, 0.2, 1.1, -0.2, -0.9, 0.6, 0.6, -0.2, -0.8, 0.2, -2.5, 0.7,
        0.5,
    ];
    let b = [
        -1.1, 0.6, -0.5, 1.3, -1.5, -0.4, 1.2, 1.7, -1.7, 0.0, 0.8, -0.1, 2.1, -0.7, 0.9, -0.5, 1.9, 0.5, 0.1, -1.2,
        2.2, 1.3, 1.3, 1.6, 0.8, -0.1, -0.3, -0.3, 1.9, -1.0, -0.1, 0.2, 0.7, 1.1, -0.7, -1.2, 0.5, 1.7, 1.3, 0.7, 0.2,
        0.8, 0.3, 1.3, -0.3,
    ];
    let (u, p) = mann_whitney(&a, &b).unwrap();
    assert_eq!(u, 1056.0);
    assert!(close(p, 0.05717288634493181, 1e-10), "{p}");
    assert!(mann_whitney(&[], &[1.0]).is_none());
}

#[test]
fn verdicts_need_significance() {
    assert_eq!(Verdict::of(0.01, true, false), Verdict::Better);
    assert_eq!(Verdict::of(0.01, false, true), Verdict::Worse);
    assert_eq!(Verdict::of(0.2, true, false), Verdict::NoDifference);
    assert_eq!(Verdict::of(f64::NAN, true, false), Verdict::NoDifference);
}
