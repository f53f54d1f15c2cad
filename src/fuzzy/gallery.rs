//! Engines built in code: the benchmark grid knowledge base with its inputs (what
//! `benches/` time; `cargo run --release --example grid_kb` writes them as files), and random
//! engines for differential testing.

use rand::rngs::StdRng;
use rand::{Rng, RngExt, SeedableRng};

use super::activation::{Activation, Comparison};
use super::defuzz::{Defuzzifier, WeightedKind};
use super::engine::Engine;
use super::hedge::Hedge;
use super::norm::{SNorm, TNorm};
use super::rule::{Antecedent, Conclusion, Proposition, Rule, RuleBlock, VarRef};
use super::term::{Shape, ShapeKind, Term};
use super::variable::{InputVariable, NoRuleFired, OutputVariable};

/// The fuzzy PID gain-scheduling grid: inputs `e`, `de`, `ie` on [-1, 1] with `n` triangular
/// terms each (a uniform partition), Takagi–Sugeno outputs `kp`, `kd`, `ki` on [0, 10] with
/// `3n − 2` constants, and all `n³` rules. Rule `(i, j, k)` (the terms of `e`, `de`, `ie`)
/// concludes `kp` is `c[(|i − n/2| + |j − n/2| + k) mod m]`, `kd` is `c[(i + 2j) mod m]` and
/// `ki` is `c[(2k + ij) mod m]` with `m = 3n − 2`: fixed, and different for each output.
pub fn grid_kb(n: usize) -> Engine {
    let n = n.max(2);
    let step = 2.0 / (n - 1) as f64;
    let mut engine = Engine { name: format!("grid{}", n * n * n), ..Engine::default() };
    for name in ["e", "de", "ie"] {
        let mut v = InputVariable::new(name, -1.0, 1.0);
        for i in 0..n {
            let c = -1.0 + i as f64 * step;
            v.terms.push(Term::new(format!("T{i}"), Shape::Triangle { a: c - step, b: c, c: c + step }));
        }
        engine.inputs.push(v);
    }
    let m = 3 * n - 2;
    for name in ["kp", "kd", "ki"] {
        let mut v = OutputVariable::new(name, 0.0, 10.0);
        v.defuzzifier = Some(Defuzzifier::WeightedAverage(WeightedKind::TakagiSugeno));
        for k in 0..m {
            v.terms.push(Term::new(format!("c{k}"), Shape::Constant(10.0 * k as f64 / (m - 1) as f64)));
        }
        engine.outputs.push(v);
    }
    let mut block = RuleBlock {
        name: "gains".into(),
        conjunction: Some(TNorm::AlgebraicProduct),
        activation: Activation::General,
        ..RuleBlock::default()
    };
    let is = |var: usize, term: usize| {
        Antecedent::Is(Proposition { var: VarRef::Input(var), hedges: vec![], term: Some(term) })
    };
    let half = n / 2;
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let cp = (i.abs_diff(half) + j.abs_diff(half) + k) % m;
                let cd = (i + 2 * j) % m;
                let ci = (2 * k + i * j) % m;
                let antecedent = Antecedent::And(
                    Box::new(Antecedent::And(Box::new(is(0, i)), Box::new(is(1, j)))),
                    Box::new(is(2, k)),
                );
                let consequent = vec![
                    Conclusion { output: 0, hedges: vec![], term: cp },
                    Conclusion { output: 1, hedges: vec![], term: cd },
                    Conclusion { output: 2, hedges: vec![], term: ci },
                ];
                block.rules.push(Rule { antecedent, consequent, weight: 1.0 });
            }
        }
    }
    engine.blocks.push(block);
    engine
}

/// The benchmark's inputs: `rows` vectors drawn uniformly from the inputs' ranges by a
/// `StdRng` seeded with `seed` (the grid KB's speed figures use 10⁴ rows of seed 1).
pub fn grid_inputs(engine: &Engine, rows: usize, seed: u64) -> Vec<Vec<f64>> {
    random_inputs(engine, rows, &mut StdRng::seed_from_u64(seed))
}

/// `rows` input vectors drawn uniformly from the inputs' ranges.
pub fn random_inputs(engine: &Engine, rows: usize, rng: &mut impl Rng) -> Vec<Vec<f64>> {
    (0..rows).map(|_| engine.inputs.iter().map(|v| rng.random_range(v.min..=v.max)).collect()).collect()
}

/// Which inference model [`random_engine`] builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RandomModel {
    Mamdani,
    TakagiSugeno,
}

const BOUNDED_SNORMS: [SNorm; 8] = [
    SNorm::Maximum,
    SNorm::AlgebraicSum,
    SNorm::BoundedSum,
    SNorm::DrasticSum,
    SNorm::EinsteinSum,
    SNorm::HamacherSum,
    SNorm::NilpotentMaximum,
    SNorm::NormalizedSum,
];

fn pick<T: Copy>(rng: &mut impl Rng, xs: &[T]) -> T {
    xs[rng.random_range(0..xs.len())]
}

/// A random membership-function term on `[lo, hi]` (well-conditioned parameters).
pub fn random_term<R: Rng>(rng: &mut R, name: String, lo: f64, hi: f64) -> Term {
    let w = hi - lo;
    let sorted = |rng: &mut R, k: usize| -> Vec<f64> {
        let mut v: Vec<f64> = (0..k).map(|_| lo - 0.1 * w + rng.random::<f64>() * 1.2 * w).collect();
        v.sort_by(f64::total_cmp);
        for i in 1..k {
            if v[i] - v[i - 1] < 1e-3 * w {
                v[i] = v[i - 1] + 1e-3 * w;
            }
        }
        v
    };
    // Every membership-function shape (not the consequent-only ones).
    let kinds: Vec<ShapeKind> = ShapeKind::ALL
        .into_iter()
        .filter(|k| !matches!(k, ShapeKind::Constant | ShapeKind::Linear | ShapeKind::Function))
        .collect();
    let kind = pick(rng, &kinds);
    let p: Vec<f64> = match kind {
        ShapeKind::Triangle => sorted(rng, 3),
        ShapeKind::Trapezoid | ShapeKind::PiShape => sorted(rng, 4),
        ShapeKind::Rectangle | ShapeKind::SShape | ShapeKind::ZShape => sorted(rng, 2),
        ShapeKind::Ramp => {
            let mut v = sorted(rng, 2);
            if rng.random_bool(0.5) {
                v.reverse();
            }
            v
        }
        ShapeKind::Gaussian => vec![lo + rng.random::<f64>() * w, w * (0.05 + 0.3 * rng.random::<f64>())],
        ShapeKind::GaussianProduct => {
            let m = sorted(rng, 2);
            vec![m[0], w * (0.05 + 0.2 * rng.random::<f64>()), m[1], w * (0.05 + 0.2 * rng.random::<f64>())]
        }
        ShapeKind::Bell => {
            vec![lo + rng.random::<f64>() * w, w * (0.05 + 0.3 * rng.random::<f64>()), 1.0 + 3.0 * rng.random::<f64>()]
        }
        ShapeKind::Sigmoid => {
            let s = (2.0 + 20.0 * rng.random::<f64>()) / w;
            vec![lo + rng.random::<f64>() * w, if rng.random_bool(0.5) { s } else { -s }]
        }
        ShapeKind::SigmoidDifference | ShapeKind::SigmoidProduct => {
            let m = sorted(rng, 2);
            let (r, f) = ((4.0 + 20.0 * rng.random::<f64>()) / w, (4.0 + 20.0 * rng.random::<f64>()) / w);
            if kind == ShapeKind::SigmoidDifference { vec![m[0], r, f, m[1]] } else { vec![m[0], r, -f, m[1]] }
        }
        ShapeKind::Cosine => vec![lo + rng.random::<f64>() * w, w * (0.1 + 0.6 * rng.random::<f64>())],
        ShapeKind::Spike => vec![lo + rng.random::<f64>() * w, w * (0.1 + 0.9 * rng.random::<f64>())],
        ShapeKind::Concave => {
            let m = sorted(rng, 2);
            if rng.random_bool(0.5) { vec![m[0], m[1]] } else { vec![m[1], m[0]] }
        }
        _ => {
            let xs = sorted(rng, 4);
            xs.iter().flat_map(|&x| [x, (rng.random::<f64>() * 1000.0).round() / 1000.0]).collect()
        }
    };
    let mut term = Term::from_params(name, kind, &p).unwrap_or_else(|_| Term::new("t", Shape::Constant(0.0)));
    if rng.random_bool(0.15) {
        term.height = 0.5 + 0.5 * rng.random::<f64>();
    }
    term
}

/// A random engine for differential testing: 1–4 inputs with 2–5 random terms, 1–2 outputs,
/// 3–12 rules with random connectives, hedges and weights, random operators.
pub fn random_engine(rng: &mut impl Rng, model: RandomModel, index: usize) -> Engine {
    let mut engine = Engine { name: format!("random{index}"), ..Engine::default() };
    let n_in = rng.random_range(1..=4usize);
    for i in 0..n_in {
        let lo = (rng.random::<f64>() * 20.0 - 10.0).round();
        let hi = lo + 1.0 + (rng.random::<f64>() * 10.0).round();
        let mut v = InputVariable::new(format!("in{i}"), lo, hi);
        v.lock_range = rng.random_bool(0.3);
        for t in 0..rng.random_range(2..=5usize) {
            v.terms.push(random_term(rng, format!("A{t}"), lo, hi));
        }
        engine.inputs.push(v);
    }
    let n_out = rng.random_range(1..=2usize);
    for o in 0..n_out {
        let (lo, hi) = (0.0, 1.0 + (rng.random::<f64>() * 20.0).round());
        let mut v = OutputVariable::new(format!("out{o}"), lo, hi);
        v.lock_range = rng.random_bool(0.2);
        v.no_rule_fired = match rng.random_range(0..4) {
            0 => NoRuleFired::Value(lo + (hi - lo) * 0.25),
            1 => NoRuleFired::HoldPrevious(f64::NAN),
            _ => NoRuleFired::Value(f64::NAN),
        };
        let n_terms = rng.random_range(2..=4usize);
        match model {
            RandomModel::Mamdani => {
                v.aggregation = Some(pick(rng, &BOUNDED_SNORMS));
                let res = rng.random_range(50..=300usize);
                v.defuzzifier = Some(match rng.random_range(0..8) {
                    0 => Defuzzifier::Bisector(res),
                    1 => Defuzzifier::SmallestOfMaximum(res),
                    2 => Defuzzifier::MeanOfMaximum(res),
                    3 => Defuzzifier::LargestOfMaximum(res),
                    _ => Defuzzifier::Centroid(res),
                });
                for t in 0..n_terms {
                    v.terms.push(random_term(rng, format!("B{t}"), lo, hi));
                }
            }
            RandomModel::TakagiSugeno => {
                let kind = if rng.random_bool(0.5) { WeightedKind::TakagiSugeno } else { WeightedKind::Automatic };
                v.defuzzifier = Some(if rng.random_bool(0.8) {
                    Defuzzifier::WeightedAverage(kind)
                } else {
                    Defuzzifier::WeightedSum(kind)
                });
                for t in 0..n_terms {
                    let shape = if rng.random_bool(0.5) {
                        Shape::Constant(lo + (hi - lo) * rng.random::<f64>())
                    } else {
                        let mut c: Vec<f64> = (0..n_in).map(|_| rng.random::<f64>() * 2.0 - 1.0).collect();
                        if rng.random_bool(0.7) {
                            c.push(hi * rng.random::<f64>());
                        }
                        Shape::Linear(c)
                    };
                    v.terms.push(Term::new(format!("B{t}"), shape));
                }
            }
        }
        engine.outputs.push(v);
    }
    let tnorms = TNorm::ALL;
    let mut block = RuleBlock {
        name: "rules".into(),
        conjunction: Some(pick(rng, tnorms)),
        disjunction: Some(pick(rng, &BOUNDED_SNORMS)),
        implication: if model == RandomModel::Mamdani { Some(pick(rng, tnorms)) } else { None },
        activation: match rng.random_range(0..14) {
            0 => Activation::Proportional,
            4 => Activation::Highest(rng.random_range(1..=3)),
            5 => Activation::Lowest(rng.random_range(1..=3)),
            1 => Activation::First { n: rng.random_range(1..=3), threshold: 0.1 * rng.random_range(0..5) as f64 },
            2 => Activation::Last { n: rng.random_range(1..=3), threshold: 0.1 * rng.random_range(0..5) as f64 },
            3 => Activation::Threshold {
                comparison: pick(rng, &[Comparison::Ge, Comparison::Gt, Comparison::Le]),
                value: 0.05 + 0.5 * rng.random::<f64>(),
            },
            _ => Activation::General,
        },
        ..RuleBlock::default()
    };
    let hedges = [Hedge::Not, Hedge::Very, Hedge::Somewhat, Hedge::Extremely, Hedge::Seldom];
    for _ in 0..rng.random_range(3..=12usize) {
        let mut vars: Vec<usize> = (0..n_in).collect();
        let k = rng.random_range(1..=n_in);
        let mut antecedent: Option<Antecedent> = None;
        for _ in 0..k {
            let var = vars.swap_remove(rng.random_range(0..vars.len()));
            let mut hs = Vec::new();
            while hs.len() < 2 && rng.random_bool(0.25) {
                hs.push(pick(rng, &hedges));
            }
            let any = rng.random_bool(0.03);
            if any {
                hs.push(Hedge::Any);
            }
            let term = if any { None } else { Some(rng.random_range(0..engine.inputs[var].terms.len())) };
            let p = Antecedent::Is(Proposition { var: VarRef::Input(var), hedges: hs, term });
            antecedent = Some(match antecedent {
                None => p,
                Some(prev) => {
                    // Both groupings: a left-leaning chain and a parenthesised right operand.
                    let (l, r) = if rng.random_bool(0.3) { (p, prev) } else { (prev, p) };
                    if rng.random_bool(0.5) {
                        Antecedent::And(Box::new(l), Box::new(r))
                    } else {
                        Antecedent::Or(Box::new(l), Box::new(r))
                    }
                }
            });
        }
        let mut consequent = Vec::new();
        for o in 0..n_out {
            if consequent.is_empty() || rng.random_bool(0.5) {
                let mut hs = Vec::new();
                if rng.random_bool(0.15) {
                    hs.push(pick(rng, &hedges[1..]));
                }
                consequent.push(Conclusion {
                    output: o,
                    hedges: hs,
                    term: rng.random_range(0..engine.outputs[o].terms.len()),
                });
            }
        }
        let weight =
            if rng.random_bool(0.7) { 1.0 } else { (0.1 + 0.9 * rng.random::<f64>() * 1000.0).round() / 1000.0 };
        if let Some(antecedent) = antecedent {
            block.rules.push(Rule { antecedent, consequent, weight });
        }
    }
    engine.blocks.push(block);
    engine
}
