//! Evaluation semantics: the conventions of the last steps of inference, which fuzzylite and
//! MATLAB's Fuzzy Logic Toolbox define differently. An [`Engine`](super::Engine) carries one; a
//! `.fll` is read as fuzzylite evaluates it, a `.fis` as MATLAB's `evalfis` does, and the native
//! JSON keeps the engine's.
//!
//! | step | `fuzzylite` | `matlab` |
//! |---|---|---|
//! | sampling of an output set (resolution `n`) | the midpoints of `n` equal cells | `n` points with both ends (`NumPoints`, default 101) |
//! | centroid | Σμx/Σμ at those samples | Σμx/Σμ at those points |
//! | bisector | areas from both ends, the last half-step interpolated | the first point where the running sum reaches half of Σμ |
//! | mean of maximum | the middle of the first plateau of the maximum (within 1e-6) | the mean of every point where μ equals its maximum |
//! | smallest / largest of maximum | the first / last maximising sample (within 1e-6) | the maximising point of smallest / largest absolute value |
//! | a rule fires when its degree is | above 1e-6 | above 0 |
//! | an output no rule fired (or whose set is empty) | its `default` (NaN unless set) | the middle of its range |
//! | a hedge in a conclusion (`then y is not lo`; `.fis`: `-1`) | modifies the rule's degree, for this conclusion and the ones after it | modifies the output set (`not lo` is `1 − μ_lo(y)`) of an integral output, the degree of a weighted one, this conclusion only (a `.fis` NOT of a Sugeno output is refused, as MATLAB does) |
//!
//! Fuzzification, the operators, implication and aggregation are the same in both: the
//! membership functions are fuzzylite's, whose comparisons at a vertex are tolerant to 1e-6 (a
//! value within 1e-6 of a triangle's peak is on it), where MATLAB compares exactly; the two agree
//! to rounding except within 1e-6 of a vertex.

use std::fmt;
use std::str::FromStr;

use super::SyntaxError;

/// Which tool's conventions an engine is evaluated by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum Semantics {
    /// fuzzylite 6 (its reference data reproduces to 1e-9).
    #[default]
    Fuzzylite,
    /// MATLAB's Fuzzy Logic Toolbox (`evalfis`).
    Matlab,
}

impl Semantics {
    /// The token used on the command line, in JSON and in extension comments.
    pub fn name(self) -> &'static str {
        match self {
            Semantics::Fuzzylite => "fuzzylite",
            Semantics::Matlab => "matlab",
        }
    }

    /// The resolution of an integral defuzzifier a file does not give: fuzzylite's 100 cells,
    /// MATLAB's 101 points (the same spacing).
    pub fn default_resolution(self) -> usize {
        match self {
            Semantics::Fuzzylite => super::defuzz::DEFAULT_RESOLUTION,
            Semantics::Matlab => MATLAB_NUM_POINTS,
        }
    }

    /// The smallest resolution that samples anything (MATLAB's points include both ends).
    pub fn min_resolution(self) -> usize {
        match self {
            Semantics::Fuzzylite => 1,
            Semantics::Matlab => 2,
        }
    }

    /// The abscissae an integral defuzzifier of resolution `n` samples on `[min, max]`.
    pub fn sample_points(self, min: f64, max: f64, n: usize) -> Vec<f64> {
        match self {
            Semantics::Fuzzylite => super::defuzz::Defuzzifier::sample_points(min, max, n),
            Semantics::Matlab => {
                if n < 2 {
                    return Vec::new();
                }
                // linspace as GNU Octave computes it, to the bit: from both ends (`min + i·step`
                // in the first half, `max - i·step` in the second), the middle point of an odd
                // count `(min + max) / 2` (0 on a range symmetric about 0). Other formulas differ
                // by an ulp, which decides ties between maxima (som, lom, mom) only where a
                // plateau's edge falls exactly on a point.
                let step = (max - min) / (n - 1) as f64;
                let mut xs = vec![0.0; n];
                (xs[0], xs[n - 1]) = (min, max);
                let half = n / 2;
                for i in 1..half {
                    xs[i] = min + i as f64 * step;
                    xs[n - 1 - i] = max - i as f64 * step;
                }
                if n % 2 == 1 {
                    xs[half] = if min == -max { 0.0 } else { (min + max) / 2.0 };
                }
                xs
            }
        }
    }

    /// Whether a rule of activation degree `d` fires: fuzzylite's `Op::isGt(d, 0)`, which for
    /// any `d` (NaN included) is `d ≥ MACHEPS`, one comparison; MATLAB's `d > 0`.
    #[inline]
    pub fn fires(self, d: f64) -> bool {
        match self {
            Semantics::Fuzzylite => d >= super::op::MACHEPS,
            Semantics::Matlab => d > 0.0,
        }
    }

    /// The resolution under `to` that samples as `n` does under `self`: the same spacing, so
    /// fuzzylite's `n` cells are MATLAB's `n + 1` points.
    pub fn convert_resolution(self, to: Semantics, n: usize) -> usize {
        match (self, to) {
            (Semantics::Fuzzylite, Semantics::Matlab) => n.saturating_add(1),
            (Semantics::Matlab, Semantics::Fuzzylite) => n.saturating_sub(1).max(1),
            _ => n,
        }
    }
}

/// MATLAB's default number of points of an output set (`evalfisOptions`' `NumSamplePoints`).
pub const MATLAB_NUM_POINTS: usize = 101;

impl fmt::Display for Semantics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Semantics {
    type Err = SyntaxError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "fuzzylite" => Ok(Semantics::Fuzzylite),
            "matlab" => Ok(Semantics::Matlab),
            other => {
                Err(SyntaxError::NotOneOf { what: "semantics", found: other.into(), expected: "fuzzylite or matlab" })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn fuzzylite_firing_is_its_tolerant_comparison() {
        let e = crate::fuzzy::op::MACHEPS;
        let mut ds = vec![0.0, -0.0, e, -e, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MIN_POSITIVE, 1.0];
        ds.extend([e * (1.0 - f64::EPSILON), e * (1.0 + f64::EPSILON), 0.5 * e, 2.0 * e, -0.5 * e]);
        ds.extend((0..1000).map(|k| (k as f64 - 500.0) * 1e-8));
        for d in ds {
            assert_eq!(Semantics::Fuzzylite.fires(d), crate::fuzzy::op::is_gt(d, 0.0), "{d:e}");
        }
    }

    use super::*;

    #[test]
    fn matlab_points_include_both_ends() {
        let xs = Semantics::Matlab.sample_points(-1.0, 1.0, 101);
        assert_eq!((xs.len(), xs[0], xs[100]), (101, -1.0, 1.0));
        assert!((xs[50]).abs() < 1e-15 && (xs[1] + 0.98).abs() < 1e-15);
        let fl = Semantics::Fuzzylite.sample_points(-1.0, 1.0, 100);
        assert!((fl[0] + 0.99).abs() < 1e-15 && fl.len() == 100);
        assert!(Semantics::Matlab.sample_points(0.0, 1.0, 1).is_empty());
    }

    #[test]
    fn tokens_and_thresholds() {
        for s in [Semantics::Fuzzylite, Semantics::Matlab] {
            assert_eq!(s.name().parse::<Semantics>().unwrap(), s);
        }
        assert!("MATLAB".parse::<Semantics>().is_err());
        assert!(!Semantics::Fuzzylite.fires(5e-7) && Semantics::Matlab.fires(5e-7));
        assert!(!Semantics::Matlab.fires(0.0) && !Semantics::Matlab.fires(f64::NAN));
        assert_eq!(Semantics::Fuzzylite.convert_resolution(Semantics::Matlab, 100), 101);
        assert_eq!(Semantics::Matlab.convert_resolution(Semantics::Fuzzylite, 101), 100);
    }
}
