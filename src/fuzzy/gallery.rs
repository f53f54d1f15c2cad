//! Engines built in code: the benchmark grid knowledge base (the same engine as
//! `../shared/bench/make_grid_kb.py`), and random engines for differential testing.

use rand::{Rng, RngExt};

use super::activation::Activation;
use super::defuzz::{Defuzzifier, WeightedKind};
use super::engine::Engine;
use super::norm::TNorm;
use super::rule::{Antecedent, Conclusion, Proposition, Rule, RuleBlock, VarRef};
use super::term::{Shape, Term};
use super::variable::{InputVariable, OutputVariable};

/// The fuzzy PID gain-scheduling grid: inputs `e`, `de`, `ie` on [-1, 1] with `n` triangular
/// terms each (a uniform partition), Takagi–Sugeno outputs `kp`, `kd`, `ki` on [0, 10] with
/// `3n − 2` constants, and all `n³` rules with the consequents of `make_grid_kb.py`.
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

/// `rows` input vectors drawn uniformly from the inputs' ranges.
pub fn random_inputs(engine: &Engine, rows: usize, rng: &mut impl Rng) -> Vec<Vec<f64>> {
    (0..rows).map(|_| engine.inputs.iter().map(|v| rng.random_range(v.min..=v.max)).collect()).collect()
}
