//! Linguistic terms: a name, a shape and a height.
//!
//! [`ShapeKind`] is the one name shared by the `.fll` token, the native JSON `shape` field and
//! the GA's gene alphabet (`Triangle`, `Trapezoid`, …). [`Shape`] holds the parameters in
//! fuzzylite's order; [`Term::from_params`] and [`Term::params`] convert to and from the flat
//! parameter list every file format uses.

use std::fmt;
use std::str::FromStr;

use super::function::Formula;
use super::op::{is_eq, is_ge, is_gt, is_le, is_lt, scale};

/// The closed set of term shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ShapeKind {
    Triangle,
    Trapezoid,
    Rectangle,
    Gaussian,
    GaussianProduct,
    Bell,
    Sigmoid,
    SigmoidDifference,
    SigmoidProduct,
    PiShape,
    SShape,
    ZShape,
    Ramp,
    Cosine,
    Spike,
    Concave,
    Discrete,
    Constant,
    Linear,
    Function,
}

impl ShapeKind {
    /// Every shape, in a fixed order.
    pub const ALL: [ShapeKind; 20] = [
        ShapeKind::Triangle,
        ShapeKind::Trapezoid,
        ShapeKind::Rectangle,
        ShapeKind::Gaussian,
        ShapeKind::GaussianProduct,
        ShapeKind::Bell,
        ShapeKind::Sigmoid,
        ShapeKind::SigmoidDifference,
        ShapeKind::SigmoidProduct,
        ShapeKind::PiShape,
        ShapeKind::SShape,
        ShapeKind::ZShape,
        ShapeKind::Ramp,
        ShapeKind::Cosine,
        ShapeKind::Spike,
        ShapeKind::Concave,
        ShapeKind::Discrete,
        ShapeKind::Constant,
        ShapeKind::Linear,
        ShapeKind::Function,
    ];

    /// The `.fll` / JSON token.
    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Triangle => "Triangle",
            ShapeKind::Trapezoid => "Trapezoid",
            ShapeKind::Rectangle => "Rectangle",
            ShapeKind::Gaussian => "Gaussian",
            ShapeKind::GaussianProduct => "GaussianProduct",
            ShapeKind::Bell => "Bell",
            ShapeKind::Sigmoid => "Sigmoid",
            ShapeKind::SigmoidDifference => "SigmoidDifference",
            ShapeKind::SigmoidProduct => "SigmoidProduct",
            ShapeKind::PiShape => "PiShape",
            ShapeKind::SShape => "SShape",
            ShapeKind::ZShape => "ZShape",
            ShapeKind::Ramp => "Ramp",
            ShapeKind::Cosine => "Cosine",
            ShapeKind::Spike => "Spike",
            ShapeKind::Concave => "Concave",
            ShapeKind::Discrete => "Discrete",
            ShapeKind::Constant => "Constant",
            ShapeKind::Linear => "Linear",
            ShapeKind::Function => "Function",
        }
    }

    /// Number of shape parameters (without the optional trailing height); `None` for the
    /// variable-length shapes `Discrete` and `Linear`.
    pub fn arity(self) -> Option<usize> {
        Some(match self {
            ShapeKind::Constant => 1,
            ShapeKind::Rectangle
            | ShapeKind::Gaussian
            | ShapeKind::Sigmoid
            | ShapeKind::SShape
            | ShapeKind::ZShape
            | ShapeKind::Ramp
            | ShapeKind::Cosine
            | ShapeKind::Spike
            | ShapeKind::Concave => 2,
            ShapeKind::Triangle | ShapeKind::Bell => 3,
            ShapeKind::Trapezoid
            | ShapeKind::GaussianProduct
            | ShapeKind::SigmoidDifference
            | ShapeKind::SigmoidProduct
            | ShapeKind::PiShape => 4,
            ShapeKind::Discrete | ShapeKind::Linear | ShapeKind::Function => return None,
        })
    }
}

impl fmt::Display for ShapeKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ShapeKind {
    type Err = TermError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ShapeKind::ALL
            .iter()
            .copied()
            .find(|k| k.name() == s)
            .ok_or_else(|| TermError::UnknownShape { found: s.to_string() })
    }
}

/// A shape with its parameters, in fuzzylite's parameter order.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    Triangle {
        a: f64,
        b: f64,
        c: f64,
    },
    Trapezoid {
        a: f64,
        b: f64,
        c: f64,
        d: f64,
    },
    Rectangle {
        start: f64,
        end: f64,
    },
    Gaussian {
        mean: f64,
        sd: f64,
    },
    GaussianProduct {
        mean_a: f64,
        sd_a: f64,
        mean_b: f64,
        sd_b: f64,
    },
    Bell {
        center: f64,
        width: f64,
        slope: f64,
    },
    Sigmoid {
        inflection: f64,
        slope: f64,
    },
    SigmoidDifference {
        left: f64,
        rising: f64,
        falling: f64,
        right: f64,
    },
    SigmoidProduct {
        left: f64,
        rising: f64,
        falling: f64,
        right: f64,
    },
    PiShape {
        bottom_left: f64,
        top_left: f64,
        top_right: f64,
        bottom_right: f64,
    },
    SShape {
        start: f64,
        end: f64,
    },
    ZShape {
        start: f64,
        end: f64,
    },
    Ramp {
        start: f64,
        end: f64,
    },
    Cosine {
        center: f64,
        width: f64,
    },
    Spike {
        center: f64,
        width: f64,
    },
    Concave {
        inflection: f64,
        end: f64,
    },
    /// Points `(x, y)` sorted by `x`, linearly interpolated.
    Discrete(Vec<(f64, f64)>),
    /// Takagi–Sugeno zero-order consequent.
    Constant(f64),
    /// Takagi–Sugeno first-order consequent: one coefficient per input variable, in input
    /// order, then optionally the constant term.
    Linear(Vec<f64>),
    /// fuzzylite's `Function`: a formula of `x` and the engine's variables.
    Function(Formula),
}

/// A named term of a linguistic variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Term {
    pub name: String,
    /// The name as the file spelt it, when that is no identifier (see [`names`](super::names)).
    pub original: Option<String>,
    pub shape: Shape,
    /// Scales the membership function (1 unless written otherwise).
    pub height: f64,
}

/// Why a term could not be built from its parameters.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TermError {
    #[error("unknown term shape `{found}` (expected one of: {})", ShapeKind::ALL.map(|k| k.name()).join(", "))]
    UnknownShape { found: String },
    #[error("term {kind} needs {needs} parameter{}, found {found}", plural(*.needs))]
    TooFew { kind: ShapeKind, needs: usize, found: usize },
    #[error("term {kind} takes {takes} parameter{}{}, found {found}", plural(*.takes), if *.height { " and an optional height" } else { "" })]
    TooMany { kind: ShapeKind, takes: usize, height: bool, found: usize },
    #[error("term Function takes a formula, not numeric parameters")]
    FunctionParameters,
    #[error("term Discrete needs at least one (x, y) pair, found {0} values")]
    DiscretePairs(usize),
    #[error("term Discrete takes (x, y) pairs, found {0} values (the height goes in `height`)")]
    DiscreteOdd(usize),
    #[error("term Discrete has a NaN abscissa")]
    DiscreteNan,
    #[error(transparent)]
    Formula(#[from] super::function::FormulaError),
}

/// What is wrong with a term's numbers ([`Term::check`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShapeProblem {
    #[error("parameter {index} is {value} (expected a finite number)")]
    NotFinite { index: usize, value: f64 },
    #[error("height {0} is outside [0, 1]")]
    Height(f64),
    #[error("parameters {} are out of order (expected {order})", params.iter().map(|v| crate::fuzzy::op::fmt_scalar(*v)).collect::<Vec<_>>().join(" "))]
    Order { params: Vec<f64>, order: &'static str },
    #[error("{0} is 0 (the membership would divide by zero)")]
    ZeroWidth(&'static str),
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

impl Term {
    /// The name as the file spelt it, else the identifier.
    pub fn label(&self) -> &str {
        self.original.as_deref().unwrap_or(&self.name)
    }

    /// A term of height 1.
    pub fn new(name: impl Into<String>, shape: Shape) -> Self {
        Term { name: name.into(), original: None, shape, height: 1.0 }
    }

    /// Builds a term from the flat parameter list of the file formats: the shape's
    /// parameters, then optionally the height (for `Discrete`, an odd count means the last
    /// value is the height).
    pub fn from_params(name: impl Into<String>, kind: ShapeKind, p: &[f64]) -> Result<Self, TermError> {
        let mut height = 1.0;
        let shape = match kind.arity() {
            Some(n) => {
                if p.len() < n {
                    return Err(TermError::TooFew { kind, needs: n, found: p.len() });
                }
                let with_height = !matches!(kind, ShapeKind::Constant);
                if p.len() > n + usize::from(with_height) {
                    return Err(TermError::TooMany { kind, takes: n, height: with_height, found: p.len() });
                }
                if p.len() == n + 1 {
                    height = p[n];
                }
                match kind {
                    ShapeKind::Triangle => Shape::Triangle { a: p[0], b: p[1], c: p[2] },
                    ShapeKind::Trapezoid => Shape::Trapezoid { a: p[0], b: p[1], c: p[2], d: p[3] },
                    ShapeKind::Rectangle => Shape::Rectangle { start: p[0], end: p[1] },
                    ShapeKind::Gaussian => Shape::Gaussian { mean: p[0], sd: p[1] },
                    ShapeKind::GaussianProduct => {
                        Shape::GaussianProduct { mean_a: p[0], sd_a: p[1], mean_b: p[2], sd_b: p[3] }
                    }
                    ShapeKind::Bell => Shape::Bell { center: p[0], width: p[1], slope: p[2] },
                    ShapeKind::Sigmoid => Shape::Sigmoid { inflection: p[0], slope: p[1] },
                    ShapeKind::SigmoidDifference => {
                        Shape::SigmoidDifference { left: p[0], rising: p[1], falling: p[2], right: p[3] }
                    }
                    ShapeKind::SigmoidProduct => {
                        Shape::SigmoidProduct { left: p[0], rising: p[1], falling: p[2], right: p[3] }
                    }
                    ShapeKind::PiShape => {
                        Shape::PiShape { bottom_left: p[0], top_left: p[1], top_right: p[2], bottom_right: p[3] }
                    }
                    ShapeKind::SShape => Shape::SShape { start: p[0], end: p[1] },
                    ShapeKind::ZShape => Shape::ZShape { start: p[0], end: p[1] },
                    ShapeKind::Ramp => Shape::Ramp { start: p[0], end: p[1] },
                    ShapeKind::Cosine => Shape::Cosine { center: p[0], width: p[1] },
                    ShapeKind::Spike => Shape::Spike { center: p[0], width: p[1] },
                    ShapeKind::Concave => Shape::Concave { inflection: p[0], end: p[1] },
                    ShapeKind::Constant => Shape::Constant(p[0]),
                    ShapeKind::Discrete | ShapeKind::Linear | ShapeKind::Function => unreachable!("variable arity"),
                }
            }
            None if kind == ShapeKind::Linear => Shape::Linear(p.to_vec()),
            None if kind == ShapeKind::Function => {
                return Err(TermError::FunctionParameters);
            }
            None => {
                if p.len() < 2 {
                    return Err(TermError::DiscretePairs(p.len()));
                }
                let mut values = p;
                if values.len() % 2 == 1 {
                    height = values[values.len() - 1];
                    values = &values[..values.len() - 1];
                }
                let mut xy: Vec<(f64, f64)> = values.chunks_exact(2).map(|c| (c[0], c[1])).collect();
                if xy.iter().any(|(x, _)| x.is_nan()) {
                    return Err(TermError::DiscreteNan);
                }
                xy.sort_by(|a, b| a.0.total_cmp(&b.0));
                Shape::Discrete(xy)
            }
        };
        Ok(Term { name: name.into(), original: None, shape, height })
    }

    /// A `Function` term from its formula text.
    pub fn function(name: impl Into<String>, formula: &str) -> Result<Self, super::function::FormulaError> {
        Ok(Term { name: name.into(), original: None, shape: Shape::Function(Formula::parse(formula)?), height: 1.0 })
    }

    /// The formula of a `Function` term.
    pub fn formula(&self) -> Option<&Formula> {
        match &self.shape {
            Shape::Function(f) => Some(f),
            _ => None,
        }
    }

    /// The shape's kind (its file-format token).
    pub fn kind(&self) -> ShapeKind {
        self.shape.kind()
    }

    /// Checks the numbers a membership needs: finite parameters, a height in [0, 1], the points
    /// of a Triangle, Trapezoid or Rectangle in order, no zero width where the shape divides by
    /// it. (A reversed Ramp, Sigmoid or Concave is a falling shape, and is fine.)
    pub fn check(&self) -> Result<(), ShapeProblem> {
        let params = self.params();
        if let Some((index, &value)) = params.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ShapeProblem::NotFinite { index, value });
        }
        if !(0.0..=1.0).contains(&self.height) {
            return Err(ShapeProblem::Height(self.height));
        }
        let order =
            |ok: bool, order| if ok { Ok(()) } else { Err(ShapeProblem::Order { params: params.clone(), order }) };
        let nonzero = |w: f64, what| if w != 0.0 { Ok(()) } else { Err(ShapeProblem::ZeroWidth(what)) };
        match self.shape {
            Shape::Triangle { a, b, c } => order(a <= b && b <= c, "a <= b <= c"),
            Shape::Trapezoid { a, b, c, d } => order(a <= b && b <= c && c <= d, "a <= b <= c <= d"),
            Shape::Rectangle { start, end } => order(start <= end, "start <= end"),
            Shape::Gaussian { sd, .. } => nonzero(sd, "the standard deviation"),
            Shape::GaussianProduct { sd_a, sd_b, .. } => {
                nonzero(sd_a, "the first standard deviation")?;
                nonzero(sd_b, "the second standard deviation")
            }
            Shape::Bell { width, .. } => nonzero(width, "the width"),
            Shape::Cosine { width, .. } | Shape::Spike { width, .. } => nonzero(width, "the width"),
            _ => Ok(()),
        }
    }

    /// The flat parameter list (the shape's parameters, then the height when it is not 1).
    pub fn params(&self) -> Vec<f64> {
        let mut p = match &self.shape {
            Shape::Triangle { a, b, c } => vec![*a, *b, *c],
            Shape::Trapezoid { a, b, c, d } => vec![*a, *b, *c, *d],
            Shape::Rectangle { start, end }
            | Shape::SShape { start, end }
            | Shape::ZShape { start, end }
            | Shape::Ramp { start, end } => vec![*start, *end],
            Shape::Gaussian { mean, sd } => vec![*mean, *sd],
            Shape::GaussianProduct { mean_a, sd_a, mean_b, sd_b } => vec![*mean_a, *sd_a, *mean_b, *sd_b],
            Shape::Bell { center, width, slope } => vec![*center, *width, *slope],
            Shape::Sigmoid { inflection, slope } => vec![*inflection, *slope],
            Shape::SigmoidDifference { left, rising, falling, right }
            | Shape::SigmoidProduct { left, rising, falling, right } => vec![*left, *rising, *falling, *right],
            Shape::PiShape { bottom_left, top_left, top_right, bottom_right } => {
                vec![*bottom_left, *top_left, *top_right, *bottom_right]
            }
            Shape::Cosine { center, width } | Shape::Spike { center, width } => vec![*center, *width],
            Shape::Concave { inflection, end } => vec![*inflection, *end],
            Shape::Discrete(xy) => xy.iter().flat_map(|&(x, y)| [x, y]).collect(),
            Shape::Constant(v) => return vec![*v],
            Shape::Linear(c) => return c.clone(),
            Shape::Function(_) => return Vec::new(),
        };
        if self.height != 1.0 {
            p.push(self.height);
        }
        p
    }

    /// Membership degree of `x` (fuzzylite `Term::membership`). For `Constant` this is the
    /// constant; `Linear` needs the input values, see [`Term::consequent_value`].
    #[inline]
    pub fn membership(&self, x: f64) -> f64 {
        if x.is_nan() {
            return f64::NAN;
        }
        self.shape.membership(x, self.height)
    }

    /// The value a Takagi–Sugeno consequent contributes for activation `w`: the constant, the
    /// linear function of the inputs, or (as fuzzylite does) the membership of `w` for any
    /// other shape.
    #[inline]
    pub fn consequent_value(&self, w: f64, inputs: &[f64]) -> f64 {
        match &self.shape {
            Shape::Constant(v) => *v,
            Shape::Linear(c) => linear(c, inputs),
            _ => self.membership(w),
        }
    }

    /// Whether the shape is one of the monotonic ones Tsukamoto inference can invert.
    pub fn is_monotonic(&self) -> bool {
        matches!(
            self.shape,
            Shape::Ramp { .. }
                | Shape::Sigmoid { .. }
                | Shape::SShape { .. }
                | Shape::ZShape { .. }
                | Shape::Concave { .. }
        )
    }

    /// The abscissa at which a monotonic term reaches activation `w` (Tsukamoto inference), with
    /// the fixed inverses of fuzzylite 7 / pyfuzzylite 8 (which honour the height). Other
    /// shapes return their membership of `w`, as fuzzylite does.
    pub fn tsukamoto(&self, w: f64, inputs: &[f64]) -> f64 {
        let h = self.height;
        match self.shape {
            Shape::Ramp { start, end } => start + (end - start) * w / h,
            Shape::Sigmoid { inflection, slope } => inflection + (h / w - 1.0).ln() / -slope,
            Shape::Concave { inflection, end } => h * (inflection - end) / w + 2.0 * end - inflection,
            Shape::SShape { start, end } => {
                let y = w / h;
                if y <= 0.5 {
                    start + (end - start) * (y / 2.0).sqrt()
                } else {
                    end - (end - start) * ((1.0 - y) / 2.0).sqrt()
                }
            }
            Shape::ZShape { start, end } => {
                let y = w / h;
                if y >= 0.5 {
                    start + (end - start) * ((1.0 - y) / 2.0).sqrt()
                } else {
                    end - (end - start) * (y / 2.0).sqrt()
                }
            }
            _ => self.consequent_value(w, inputs),
        }
    }

    /// The closed interval outside which the membership is exactly zero, when it is bounded
    /// (used by the grid fast path); `None` for shapes with unbounded support.
    pub fn support(&self) -> Option<(f64, f64)> {
        match self.shape {
            Shape::Triangle { a, c, .. } => Some((a, c)),
            Shape::Trapezoid { a, d, .. } => Some((a, d)),
            Shape::Rectangle { start, end } => Some((start, end)),
            Shape::Cosine { center, width } => Some((center - 0.5 * width, center + 0.5 * width)),
            Shape::PiShape { bottom_left, bottom_right, .. } => Some((bottom_left, bottom_right)),
            _ => None,
        }
    }
}

impl Shape {
    /// The shape's kind.
    pub fn kind(&self) -> ShapeKind {
        match self {
            Shape::Triangle { .. } => ShapeKind::Triangle,
            Shape::Trapezoid { .. } => ShapeKind::Trapezoid,
            Shape::Rectangle { .. } => ShapeKind::Rectangle,
            Shape::Gaussian { .. } => ShapeKind::Gaussian,
            Shape::GaussianProduct { .. } => ShapeKind::GaussianProduct,
            Shape::Bell { .. } => ShapeKind::Bell,
            Shape::Sigmoid { .. } => ShapeKind::Sigmoid,
            Shape::SigmoidDifference { .. } => ShapeKind::SigmoidDifference,
            Shape::SigmoidProduct { .. } => ShapeKind::SigmoidProduct,
            Shape::PiShape { .. } => ShapeKind::PiShape,
            Shape::SShape { .. } => ShapeKind::SShape,
            Shape::ZShape { .. } => ShapeKind::ZShape,
            Shape::Ramp { .. } => ShapeKind::Ramp,
            Shape::Cosine { .. } => ShapeKind::Cosine,
            Shape::Spike { .. } => ShapeKind::Spike,
            Shape::Concave { .. } => ShapeKind::Concave,
            Shape::Discrete(_) => ShapeKind::Discrete,
            Shape::Constant(_) => ShapeKind::Constant,
            Shape::Linear(_) => ShapeKind::Linear,
            Shape::Function(_) => ShapeKind::Function,
        }
    }

    /// Membership of a non-NaN `x` at height `h`. The branches follow fuzzylite's tolerant
    /// comparisons exactly, so that values on a vertex match its reference data, and `h` enters
    /// each formula where fuzzylite puts it (`h * (x - a) / (b - a)` rounds differently from
    /// `h * ((x - a) / (b - a))`, and a hedge such as `seldom` turns a degree of 1 + 2⁻⁵² into
    /// NaN).
    #[inline]
    fn membership(&self, x: f64, h: f64) -> f64 {
        match *self {
            Shape::Triangle { a, b, c } => triangle(x, a, b, c, h),
            Shape::Trapezoid { a, b, c, d } => {
                if is_lt(x, a) || is_gt(x, d) {
                    h * 0.0
                } else if is_lt(x, b) {
                    if a == f64::NEG_INFINITY { h } else { h * ((x - a) / (b - a)).min(1.0) }
                } else if is_le(x, c) {
                    h
                } else if is_lt(x, d) {
                    if d == f64::INFINITY { h } else { h * (d - x) / (d - c) }
                } else if d == f64::INFINITY {
                    h
                } else {
                    h * 0.0
                }
            }
            Shape::Rectangle { start, end } => {
                if is_ge(x, start) && is_le(x, end) {
                    h
                } else {
                    h * 0.0
                }
            }
            Shape::Gaussian { mean, sd } => h * (-(x - mean) * (x - mean) / (2.0 * sd * sd)).exp(),
            Shape::GaussianProduct { mean_a, sd_a, mean_b, sd_b } => {
                let a = if is_lt(x, mean_a) { (-(x - mean_a) * (x - mean_a) / (2.0 * sd_a * sd_a)).exp() } else { 1.0 };
                let b = if is_gt(x, mean_b) { (-(x - mean_b) * (x - mean_b) / (2.0 * sd_b * sd_b)).exp() } else { 1.0 };
                h * a * b
            }
            Shape::Bell { center, width, slope } => h * (1.0 / (1.0 + ((x - center) / width).abs().powf(2.0 * slope))),
            Shape::Sigmoid { inflection, slope } => h / (1.0 + (-slope * (x - inflection)).exp()),
            Shape::SigmoidDifference { left, rising, falling, right } => {
                let a = 1.0 / (1.0 + (-rising * (x - left)).exp());
                let b = 1.0 / (1.0 + (-falling * (x - right)).exp());
                h * (a - b).abs()
            }
            Shape::SigmoidProduct { left, rising, falling, right } => {
                let a = 1.0 + (-rising * (x - left)).exp();
                let b = 1.0 + (-falling * (x - right)).exp();
                h / (a * b)
            }
            Shape::PiShape { bottom_left, top_left, top_right, bottom_right } => {
                let s = if is_le(x, bottom_left) {
                    0.0
                } else if is_le(x, 0.5 * (bottom_left + top_left)) {
                    2.0 * ((x - bottom_left) / (top_left - bottom_left)).powi(2)
                } else if is_lt(x, top_left) {
                    1.0 - 2.0 * ((x - top_left) / (top_left - bottom_left)).powi(2)
                } else {
                    1.0
                };
                let z = if is_le(x, top_right) {
                    1.0
                } else if is_le(x, 0.5 * (top_right + bottom_right)) {
                    1.0 - 2.0 * ((x - top_right) / (bottom_right - top_right)).powi(2)
                } else if is_lt(x, bottom_right) {
                    2.0 * ((x - bottom_right) / (bottom_right - top_right)).powi(2)
                } else {
                    0.0
                };
                h * s * z
            }
            Shape::SShape { start, end } => {
                if is_le(x, start) {
                    h * 0.0
                } else if is_le(x, 0.5 * (start + end)) {
                    h * (2.0 * ((x - start) / (end - start)).powi(2))
                } else if is_lt(x, end) {
                    h * (1.0 - 2.0 * ((x - end) / (end - start)).powi(2))
                } else {
                    h
                }
            }
            Shape::ZShape { start, end } => {
                if is_le(x, start) {
                    h
                } else if is_le(x, 0.5 * (start + end)) {
                    h * (1.0 - 2.0 * ((x - start) / (end - start)).powi(2))
                } else if is_lt(x, end) {
                    h * (2.0 * ((x - end) / (end - start)).powi(2))
                } else {
                    h * 0.0
                }
            }
            Shape::Ramp { start, end } => {
                if is_eq(start, end) {
                    h * 0.0
                } else if is_lt(start, end) {
                    if is_le(x, start) {
                        h * 0.0
                    } else if is_ge(x, end) {
                        h
                    } else {
                        h * (x - start) / (end - start)
                    }
                } else if is_ge(x, start) {
                    h * 0.0
                } else if is_le(x, end) {
                    h
                } else {
                    h * (start - x) / (start - end)
                }
            }
            Shape::Cosine { center, width } => {
                if is_lt(x, center - 0.5 * width) || is_gt(x, center + 0.5 * width) {
                    h * 0.0
                } else {
                    h * (0.5 * (1.0 + (2.0 / width * std::f64::consts::PI * (x - center)).cos()))
                }
            }
            Shape::Spike { center, width } => h * (-(10.0 / width * (x - center)).abs()).exp(),
            Shape::Concave { inflection, end } => {
                if is_le(inflection, end) {
                    if is_lt(x, end) {
                        return h * (end - inflection) / (2.0 * end - inflection - x);
                    }
                } else if is_gt(x, end) {
                    return h * (inflection - end) / (inflection - 2.0 * end + x);
                }
                h
            }
            Shape::Discrete(ref xy) => h * discrete(xy, x),
            Shape::Constant(v) => v,
            // A first-order consequent has no membership of its own; without inputs it is its
            // constant term.
            Shape::Linear(ref c) => c.last().copied().unwrap_or(0.0),
            // Without an engine a formula sees only `x`.
            Shape::Function(ref f) => h * f.eval(x, &|_| None),
        }
    }
}

/// `Σ cᵢ·xᵢ (+ c₀)`: one coefficient per input, then the optional constant.
#[inline]
pub fn linear(c: &[f64], inputs: &[f64]) -> f64 {
    let mut r = 0.0;
    for (ci, xi) in c.iter().zip(inputs) {
        r += ci * xi;
    }
    if c.len() > inputs.len() {
        r += c[c.len() - 1];
    }
    r
}

fn discrete(xy: &[(f64, f64)], x: f64) -> f64 {
    let (first, last) = match (xy.first(), xy.last()) {
        (Some(f), Some(l)) => (f, l),
        _ => return f64::NAN,
    };
    if is_le(x, first.0) {
        return first.1;
    }
    if is_ge(x, last.0) {
        return last.1;
    }
    // First point with abscissa >= x; it exists and is not the first (x > first.0 here).
    let lower_bound = xy.partition_point(|p| p.0 < x);
    if is_eq(x, xy[lower_bound].0) {
        return xy[lower_bound].1;
    }
    let upper = xy.partition_point(|p| p.0 <= x);
    let lo = xy[lower_bound - 1];
    let hi = xy[upper.min(xy.len() - 1)];
    scale(x, lo.0, hi.0, lo.1, hi.1)
}

/// fuzzylite's triangle of height `h` at a non-NaN `x` (the grid fast path calls it directly):
/// `x` outside `[a, c]` by [`MACHEPS`](super::op::MACHEPS) or more → 0, within it of `b` → `h`,
/// else the sloped side.
///
/// fuzzylite writes the tests with its tolerant comparisons (`Op::isLt(x, a)`, …, three tests
/// each); for a non-NaN `x` they reduce to one subtraction and comparison: `is_lt(x, q)` holds
/// exactly when `q − x ≥ MACHEPS` (the difference's sign is the exact one's, and ±∞ and NaN
/// operands fall on the same side), `is_gt(x, q)` when `x − q ≥ MACHEPS`, and once `is_eq(x, b)`
/// is false `is_lt(x, b)` is `x < b`. The same branch is taken, so the same bits come out
/// (`tests::triangle_equals_fuzzylites_comparisons`).
#[inline(always)]
pub(crate) fn triangle(x: f64, a: f64, b: f64, c: f64, h: f64) -> f64 {
    use super::op::MACHEPS;
    if a - x >= MACHEPS || x - c >= MACHEPS {
        h * 0.0
    } else if x == b || (x - b).abs() < MACHEPS {
        h
    } else if x < b {
        if a == f64::NEG_INFINITY { h } else { h * (x - a) / (b - a) }
    } else if c == f64::INFINITY {
        h
    } else {
        h * (c - x) / (c - b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(kind: ShapeKind, p: &[f64]) -> Term {
        Term::from_params("t", kind, p).unwrap()
    }

    /// fuzzylite's triangle as written there, with its tolerant comparisons.
    fn triangle_reference(x: f64, a: f64, b: f64, c: f64, h: f64) -> f64 {
        if is_lt(x, a) || is_gt(x, c) {
            h * 0.0
        } else if is_eq(x, b) {
            h
        } else if is_lt(x, b) {
            if a == f64::NEG_INFINITY { h } else { h * (x - a) / (b - a) }
        } else if c == f64::INFINITY {
            h
        } else {
            h * (c - x) / (c - b)
        }
    }

    #[test]
    fn triangle_equals_fuzzylites_comparisons() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(18);
        let e = super::super::op::MACHEPS;
        let specials = [f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 0.0, -0.0, f64::MIN_POSITIVE, 1e300];
        let mut checked = 0;
        for k in 0..200_000 {
            let mut p = [rng.random_range(-2.0..2.0), 0.0, 0.0];
            p[1] = p[0] + rng.random_range(0.0..1.0) * [1.0, 1e-7, 0.0][k % 3];
            p[2] = p[1] + rng.random_range(0.0..1.0) * [1.0, 1e-6, 0.0][k % 5 % 3];
            if k % 11 == 0 {
                p[rng.random_range(0..3)] = specials[rng.random_range(0..specials.len())];
            }
            let h = [1.0, 0.5, 0.0][k % 7 % 3];
            // Points on, within and just beyond the tolerance of every vertex, and anywhere.
            let v = p[rng.random_range(0..3)];
            let offsets = [0.0, e, -e, 0.999_999 * e, -1.000_001 * e, 1e-12, -1e-12];
            for x in [v + offsets[rng.random_range(0..offsets.len())], rng.random_range(-3.0..3.0), specials[k % 2]] {
                if x.is_nan() {
                    continue;
                }
                let (fast, reference) = (triangle(x, p[0], p[1], p[2], h), triangle_reference(x, p[0], p[1], p[2], h));
                assert!(fast.to_bits() == reference.to_bits(), "x = {x:e}, {p:?}, h = {h}: {fast} vs {reference}");
                checked += 1;
            }
        }
        assert!(checked > 500_000);
    }

    #[test]
    fn triangle_and_trapezoid() {
        let tri = t(ShapeKind::Triangle, &[0.0, 1.0, 2.0]);
        assert_eq!(tri.membership(0.5), 0.5);
        assert_eq!(tri.membership(1.0), 1.0);
        assert_eq!(tri.membership(2.5), 0.0);
        assert!(tri.membership(f64::NAN).is_nan());
        let trap = t(ShapeKind::Trapezoid, &[0.0, 1.0, 2.0, 4.0, 0.5]);
        assert_eq!(trap.membership(3.0), 0.25);
        assert_eq!(trap.height, 0.5);
    }

    #[test]
    fn params_round_trip_for_every_kind() {
        for kind in ShapeKind::ALL.into_iter().filter(|k| *k != ShapeKind::Function) {
            let n = kind.arity().unwrap_or(4);
            let p: Vec<f64> = (0..n).map(|i| i as f64 + 0.5).collect();
            let term = t(kind, &p);
            assert_eq!(term.kind(), kind);
            assert_eq!(term.params(), p, "{kind}");
            assert_eq!(kind.name().parse::<ShapeKind>().unwrap(), kind);
        }
    }

    #[test]
    fn wrong_arity_is_an_error() {
        assert!(Term::from_params("t", ShapeKind::Triangle, &[1.0, 2.0]).is_err());
        assert!(Term::from_params("t", ShapeKind::Triangle, &[1.0, 2.0, 3.0, 1.0, 5.0]).is_err());
        assert!(Term::from_params("t", ShapeKind::Discrete, &[1.0]).is_err());
        assert!(Term::from_params("t", ShapeKind::Constant, &[1.0, 2.0]).is_err());
    }

    #[test]
    fn discrete_interpolates() {
        let d = t(ShapeKind::Discrete, &[0.0, 0.0, 1.0, 1.0, 3.0, 0.0]);
        assert_eq!(d.membership(0.5), 0.5);
        assert_eq!(d.membership(2.0), 0.5);
        assert_eq!(d.membership(1.0), 1.0);
        assert_eq!(d.membership(-1.0), 0.0);
    }

    #[test]
    fn tsukamoto_inverts_monotonic_terms() {
        for (kind, p) in [
            (ShapeKind::Ramp, vec![0.2, 0.8]),
            (ShapeKind::Ramp, vec![0.8, 0.2]),
            (ShapeKind::Sigmoid, vec![0.5, 12.0]),
            (ShapeKind::SShape, vec![0.1, 0.9]),
            (ShapeKind::ZShape, vec![0.1, 0.9]),
            (ShapeKind::Concave, vec![0.3, 0.9]),
            (ShapeKind::Concave, vec![0.9, 0.3]),
        ] {
            let term = t(kind, &p);
            for w in [0.3, 0.45, 0.6, 0.8] {
                let z = term.tsukamoto(w, &[]);
                assert!((term.membership(z) - w).abs() < 1e-9, "{kind} {p:?} w={w} z={z}");
            }
        }
    }
}
