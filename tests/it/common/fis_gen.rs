//! Pieces of random `.fis` engines of MATLAB's features, shared by the corpus of MATLAB users'
//! files (`real_fis`) and the Octave round trip (`peers/octave`).

use rand::RngExt;
use rand::rngs::StdRng;

/// One of `xs`.
pub fn pick<'a>(rng: &mut StdRng, xs: &[&'a str]) -> &'a str {
    xs[rng.random_range(0..xs.len())]
}

/// A `[System]`'s five method lines: MATLAB's operators, Mamdani's five defuzzifiers or
/// Sugeno's two.
pub fn methods(rng: &mut StdRng, mamdani: bool) -> String {
    format!(
        "AndMethod='{}'\nOrMethod='{}'\nImpMethod='{}'\nAggMethod='{}'\nDefuzzMethod='{}'",
        pick(rng, &["min", "prod"]),
        pick(rng, &["max", "probor"]),
        pick(rng, &["min", "prod"]),
        if mamdani { pick(rng, &["max", "sum", "probor"]) } else { "sum" },
        if mamdani {
            pick(rng, &["centroid", "bisector", "mom", "som", "lom"])
        } else {
            pick(rng, &["wtaver", "wtsum"])
        }
    )
}

/// One of the eleven MATLAB membership functions on [lo, hi] (parameters to 1e-3, vertices
/// apart), as `'type',[parameters]`.
pub fn mf(rng: &mut StdRng, lo: f64, hi: f64) -> String {
    let w = hi - lo;
    let mut p: Vec<f64> = (0..4).map(|_| lo - 0.1 * w + 1.2 * w * rng.random::<f64>()).collect();
    p.sort_by(f64::total_cmp);
    let r = |x: f64| (x * 1000.0).round() / 1000.0;
    let (a, b, c, d) = (r(p[0]), r(p[1]) + 0.001, r(p[2]) + 0.002, r(p[3]) + 0.003);
    let sd = r(0.05 * w + 0.2 * w * rng.random::<f64>());
    let slope = r((4.0 + 20.0 * rng.random::<f64>()) / w);
    match rng.random_range(0..11) {
        0 => format!("'trimf',[{a} {b} {c}]"),
        1 => format!("'trapmf',[{a} {b} {c} {d}]"),
        2 => format!("'gaussmf',[{sd} {b}]"),
        3 => format!("'gauss2mf',[{sd} {b} {} {c}]", r(sd * 1.5)),
        4 => format!("'gbellmf',[{} {} {b}]", r(0.1 * w + 0.2 * w * rng.random::<f64>()), rng.random_range(1..=4)),
        5 => format!("'sigmf',[{} {b}]", if rng.random_bool(0.5) { slope } else { -slope }),
        6 => format!("'dsigmf',[{slope} {a} {slope} {d}]"),
        7 => format!("'psigmf',[{slope} {a} {} {d}]", -slope),
        8 => format!("'pimf',[{a} {b} {c} {d}]"),
        9 => format!("'smf',[{a} {c}]"),
        _ => format!("'zmf',[{b} {d}]"),
    }
}
