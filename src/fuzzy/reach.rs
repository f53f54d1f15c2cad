//! What an engine's outputs attain over its input box, sampled: every input on a uniform grid
//! from its minimum to its maximum (corners included) together with every term parameter inside
//! its range (the peaks and shoulders where a Sugeno output's extremes sit), all combinations
//! evaluated. It tells whether a gain schedule can emit a negative gain anywhere a controller
//! may take it (`kb show`).

use super::engine::Engine;

/// Uniform grid points per input, before the term parameters are added.
pub const DEFAULT_POINTS: usize = 33;
/// Most combinations evaluated; with more inputs the grid thins so that it fits.
pub const MAX_SAMPLES: usize = 2_000_000;

/// The sampled extremes of each output.
#[derive(Debug, Clone, PartialEq)]
pub struct Reach {
    /// Per output, the least and greatest finite value seen (`None` when none was finite).
    pub ranges: Vec<Option<(f64, f64)>>,
    /// The combinations evaluated.
    pub samples: usize,
}

/// Each input's sample points: `points` evenly over its range with its terms' parameters
/// inside it, or fewer evenly spaced points alone when the combinations would pass
/// [`MAX_SAMPLES`].
fn axes(engine: &Engine, points: usize) -> Vec<Vec<f64>> {
    let even = |lo: f64, hi: f64, n: usize| -> Vec<f64> {
        if !(lo.is_finite() && hi.is_finite()) || n < 2 || hi <= lo {
            return vec![if lo.is_finite() { lo } else { 0.0 }];
        }
        (0..n).map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64).collect()
    };
    let full: Vec<Vec<f64>> = engine
        .inputs
        .iter()
        .map(|v| {
            let mut xs = even(v.min, v.max, points);
            xs.extend(v.terms.iter().flat_map(|t| t.params()).filter(|p| p.is_finite() && *p >= v.min && *p <= v.max));
            xs.sort_by(f64::total_cmp);
            xs.dedup();
            xs
        })
        .collect();
    let count = full.iter().try_fold(1usize, |n, a| n.checked_mul(a.len()));
    if count.is_some_and(|n| n <= MAX_SAMPLES) {
        return full;
    }
    let n = engine.inputs.len().max(1) as f64;
    let per = ((MAX_SAMPLES as f64).powf(1.0 / n).floor() as usize).clamp(2, points.max(2));
    engine.inputs.iter().map(|v| even(v.min, v.max, per)).collect()
}

/// Samples every combination of the inputs' points and keeps each output's extremes.
pub fn sample(engine: &Engine, points: usize) -> Reach {
    let axes = axes(engine, points);
    let mut ev = engine.evaluator();
    let mut ranges: Vec<Option<(f64, f64)>> = vec![None; engine.outputs.len()];
    let mut index = vec![0usize; axes.len()];
    let mut x: Vec<f64> = axes.iter().map(|a| a[0]).collect();
    let mut samples = 0;
    loop {
        for (r, &y) in ranges.iter_mut().zip(ev.evaluate(&x)) {
            if y.is_finite() {
                *r = Some(r.map_or((y, y), |(lo, hi)| (lo.min(y), hi.max(y))));
            }
        }
        samples += 1;
        // The next combination (the last input fastest).
        let mut k = axes.len();
        loop {
            if k == 0 {
                return Reach { ranges, samples };
            }
            k -= 1;
            index[k] += 1;
            if index[k] < axes[k].len() {
                x[k] = axes[k][index[k]];
                break;
            }
            index[k] = 0;
            x[k] = axes[k][0];
        }
    }
}
