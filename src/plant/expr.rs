//! Expressions of a model (a plant's derivatives, outputs and failure condition) compiled once
//! into a flat program: the engine's formula grammar ([`crate::fuzzy::function`]: numbers,
//! names, `^ * / % + -`, unary `- ! ~`, `and` / `or`, parentheses, `pi`, `e`, the functions of
//! `<cmath>`) plus `sign`. Names become slot indices when compiled, constant subexpressions are
//! folded, and evaluation is a loop over the program with a stack its caller owns: no
//! allocation, no name lookup, no recursion per evaluation.

use crate::fuzzy::function::{Expr, FormulaError, parse_expr};

/// Functions a model needs beyond the engine's grammar.
const MODEL_FUNCTIONS: &[(&str, usize)] = &[("sign", 1)];

/// One instruction of a [`Program`].
#[derive(Debug, Clone, Copy)]
enum Op {
    Const(f64),
    Load(u32),
    Neg,
    Not,
    Bin(Bin),
    F1(fn(f64) -> f64),
    F2(fn(f64, f64) -> f64),
}

/// The binary operators.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Bin {
    Add,
    Sub,
    Mul,
    Div,
    Rem,
    Pow,
    And,
    Or,
}

fn truth(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

impl Bin {
    #[inline(always)]
    fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Bin::Add => a + b,
            Bin::Sub => a - b,
            Bin::Mul => a * b,
            Bin::Div => a / b,
            Bin::Rem => a % b,
            Bin::Pow => a.powf(b),
            Bin::And => truth(a != 0.0 && b != 0.0),
            Bin::Or => truth(a != 0.0 || b != 0.0),
        }
    }
}

/// Why an expression does not compile.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExprError {
    #[error(transparent)]
    Syntax(#[from] FormulaError),
    /// Names that are no symbol of the model, each once, in order of appearance.
    #[error("unknown symbol{} {}", if .0.len() == 1 { "" } else { "s" }, .0.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", "))]
    Unknown(Vec<String>),
}

/// A compiled expression.
#[derive(Debug, Clone)]
pub struct Program {
    ops: Vec<Op>,
    /// The stack depth evaluation needs.
    depth: usize,
}

impl Program {
    /// Compiles `text`, resolving each name to a slot with `resolve` (`pi` and `e` are the
    /// constants unless `resolve` knows them). Every unknown name is reported at once.
    pub fn compile(text: &str, resolve: &dyn Fn(&str) -> Option<u32>) -> Result<Program, ExprError> {
        let expr = parse_expr(text, MODEL_FUNCTIONS)?;
        let mut unknown = Vec::new();
        let mut ops = Vec::new();
        emit(&expr, resolve, &mut ops, &mut unknown);
        if !unknown.is_empty() {
            return Err(ExprError::Unknown(unknown));
        }
        let (mut depth, mut max) = (0usize, 0usize);
        for op in &ops {
            match op {
                Op::Const(_) | Op::Load(_) => depth += 1,
                Op::Bin(_) | Op::F2(_) => depth -= 1,
                Op::Neg | Op::Not | Op::F1(_) => {}
            }
            max = max.max(depth);
        }
        Ok(Program { ops, depth: max })
    }

    /// The stack length [`Program::eval`] needs.
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// The value with the slots' current values; `stack` holds at least [`Program::depth`]
    /// values (its contents are scratch).
    #[inline]
    pub fn eval(&self, slots: &[f64], stack: &mut [f64]) -> f64 {
        let mut sp = 0;
        for op in &self.ops {
            match *op {
                Op::Const(v) => {
                    stack[sp] = v;
                    sp += 1;
                }
                Op::Load(i) => {
                    stack[sp] = slots[i as usize];
                    sp += 1;
                }
                Op::Neg => stack[sp - 1] = -stack[sp - 1],
                Op::Not => stack[sp - 1] = truth(stack[sp - 1] == 0.0),
                Op::F1(f) => stack[sp - 1] = f(stack[sp - 1]),
                Op::Bin(b) => {
                    sp -= 1;
                    stack[sp - 1] = b.apply(stack[sp - 1], stack[sp]);
                }
                Op::F2(f) => {
                    sp -= 1;
                    stack[sp - 1] = f(stack[sp - 1], stack[sp]);
                }
            }
        }
        stack[0]
    }
}

/// Appends `e`'s instructions, folding what is constant.
fn emit(e: &Expr, resolve: &dyn Fn(&str) -> Option<u32>, ops: &mut Vec<Op>, unknown: &mut Vec<String>) {
    match e {
        Expr::Num(v) => ops.push(Op::Const(*v)),
        Expr::Var(name) => match (resolve(name), name.as_str()) {
            (Some(slot), _) => ops.push(Op::Load(slot)),
            (None, "pi") => ops.push(Op::Const(std::f64::consts::PI)),
            (None, "e") => ops.push(Op::Const(std::f64::consts::E)),
            (None, _) => {
                if !unknown.contains(name) {
                    unknown.push(name.clone());
                }
                ops.push(Op::Const(f64::NAN));
            }
        },
        Expr::Neg(a) | Expr::Not(a) => {
            emit(a, resolve, ops, unknown);
            let op = if matches!(e, Expr::Neg(_)) { Op::Neg } else { Op::Not };
            fold(ops, op, 1);
        }
        Expr::Bin(c, a, b) => {
            emit(a, resolve, ops, unknown);
            emit(b, resolve, ops, unknown);
            let b = match c {
                '+' => Bin::Add,
                '-' => Bin::Sub,
                '*' => Bin::Mul,
                '/' => Bin::Div,
                '%' => Bin::Rem,
                '^' => Bin::Pow,
                '&' => Bin::And,
                _ => Bin::Or,
            };
            fold(ops, Op::Bin(b), 2);
        }
        Expr::Call(name, args) => {
            for a in args {
                emit(a, resolve, ops, unknown);
            }
            let op = match function(name) {
                Some(Fun::One(f)) => Op::F1(f),
                Some(Fun::Two(f)) => Op::F2(f),
                // The parser knows only the functions below.
                None => Op::Const(f64::NAN),
            };
            fold(ops, op, args.len());
        }
    }
}

/// Pushes `op`, which takes the last `arity` values; when they are all constants, pushes its
/// value instead (the same operation at compile time, so the same bits).
fn fold(ops: &mut Vec<Op>, op: Op, arity: usize) {
    let n = ops.len();
    let constants: Option<Vec<f64>> = (n >= arity)
        .then(|| ops[n - arity..].iter().map(|o| if let Op::Const(v) = o { Some(*v) } else { None }).collect())
        .flatten();
    match (constants, op) {
        (Some(c), Op::Neg) => ops[n - 1] = Op::Const(-c[0]),
        (Some(c), Op::Not) => ops[n - 1] = Op::Const(truth(c[0] == 0.0)),
        (Some(c), Op::F1(f)) => ops[n - 1] = Op::Const(f(c[0])),
        (Some(c), Op::Bin(b)) => {
            ops.truncate(n - 2);
            ops.push(Op::Const(b.apply(c[0], c[1])));
        }
        (Some(c), Op::F2(f)) => {
            ops.truncate(n - 2);
            ops.push(Op::Const(f(c[0], c[1])));
        }
        (_, op) => ops.push(op),
    }
}

enum Fun {
    One(fn(f64) -> f64),
    Two(fn(f64, f64) -> f64),
}

/// A function of the grammar by name: the operations `fuzzy::function` evaluates, and `sign`
/// (−1, 0 or 1; NaN for NaN).
fn function(name: &str) -> Option<Fun> {
    use Fun::{One, Two};
    Some(match name {
        "abs" | "fabs" => One(f64::abs),
        "acos" => One(f64::acos),
        "asin" => One(f64::asin),
        "atan" => One(f64::atan),
        "ceil" => One(f64::ceil),
        "cos" => One(f64::cos),
        "cosh" => One(f64::cosh),
        "exp" => One(f64::exp),
        "floor" => One(f64::floor),
        "log" => One(f64::ln),
        "log10" => One(f64::log10),
        "log1p" => One(f64::ln_1p),
        "expm1" => One(f64::exp_m1),
        "round" => One(f64::round),
        "sin" => One(f64::sin),
        "sinh" => One(f64::sinh),
        "sqrt" => One(f64::sqrt),
        "tan" => One(f64::tan),
        "tanh" => One(f64::tanh),
        "acosh" => One(f64::acosh),
        "asinh" => One(f64::asinh),
        "atanh" => One(f64::atanh),
        "sign" => One(|x| {
            if x > 0.0 {
                1.0
            } else if x < 0.0 {
                -1.0
            } else if x == 0.0 {
                0.0
            } else {
                f64::NAN
            }
        }),
        "atan2" => Two(f64::atan2),
        "pow" => Two(f64::powf),
        "fmod" => Two(|a, b| a % b),
        "min" => Two(f64::min),
        "max" => Two(f64::max),
        "gt" => Two(|a, b| truth(a > b)),
        "ge" => Two(|a, b| truth(a >= b)),
        "eq" => Two(|a, b| truth(a == b)),
        "neq" => Two(|a, b| truth(a != b)),
        "le" => Two(|a, b| truth(a <= b)),
        "lt" => Two(|a, b| truth(a < b)),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fuzzy::function::{FUNCTIONS, Formula};
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    const NAMES: [&str; 4] = ["theta", "omega", "u", "m_c"];

    fn resolve(name: &str) -> Option<u32> {
        NAMES.iter().position(|n| *n == name).map(|i| i as u32)
    }

    fn run(text: &str, slots: &[f64]) -> f64 {
        let p = Program::compile(text, &resolve).unwrap_or_else(|e| panic!("{text}: {e}"));
        let mut stack = vec![f64::NAN; p.depth()];
        p.eval(slots, &mut stack)
    }

    #[test]
    fn the_program_computes_the_tree_walks_bits() {
        // Every function of the grammar, every operator, folding, precedence and `^`'s right
        // associativity, against the engine's tree-walking evaluator.
        let mut texts: Vec<String> = FUNCTIONS
            .iter()
            .map(|(f, n)| if *n == 1 { format!("{f}(theta * 0.3 - omega)") } else { format!("{f}(theta, omega - u)") })
            .collect();
        texts.extend(
            [
                "(m_c + 0.1) * 9.81 * sin(theta) - cos(theta) * (u + 0.05 * omega^2 * sin(theta))",
                "2 ^ 3 ^ 2 + -theta ^ 2",
                "-(1 + 2) * u % 0.7 + !(omega) - ~theta",
                "gt(theta, 0) or u and !m_c",
                "(1 + 2) * (3 - 4) / 5 + pi * e",
                "atan2(sin(theta), cos(theta)) + min(max(u, -10), 10)",
                "theta / (omega - omega)",
            ]
            .map(String::from),
        );
        let mut rng = StdRng::seed_from_u64(37);
        for text in &texts {
            let formula = Formula::parse(text).unwrap();
            for _ in 0..50 {
                let slots: Vec<f64> = NAMES.iter().map(|_| rng.random_range(-3.0..3.0)).collect();
                let want = formula.eval(f64::NAN, &|n| resolve(n).map(|i| slots[i as usize]));
                let got = run(text, &slots);
                assert!(got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()), "{text}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn constants_fold_and_depth_is_what_evaluation_needs() {
        let p = Program::compile("(1 + 2) * 3 - sin(0) + pi", &resolve).unwrap();
        assert_eq!(p.ops.len(), 1, "{:?}", p.ops);
        assert_eq!(p.eval(&[], &mut [0.0]), 9.0 + std::f64::consts::PI);
        let p = Program::compile("theta + (omega * (u - (m_c / 2)))", &resolve).unwrap();
        assert_eq!(p.depth(), 5);
        assert_eq!(p.eval(&[1.0, 2.0, 3.0, 4.0], &mut [0.0; 5]), 3.0);
    }

    #[test]
    fn sign_and_the_errors() {
        for (x, s) in [(2.5, 1.0), (-0.1, -1.0), (0.0, 0.0), (-0.0, 0.0)] {
            assert_eq!(run("sign(theta)", &[x, 0.0, 0.0, 0.0]), s, "{x}");
        }
        assert!(run("sign(theta)", &[f64::NAN, 0.0, 0.0, 0.0]).is_nan());
        let e = Program::compile("x + theta * y - x", &resolve).unwrap_err();
        assert_eq!(e, ExprError::Unknown(vec!["x".into(), "y".into()]));
        assert_eq!(e.to_string(), "unknown symbols `x`, `y`");
        assert!(matches!(
            Program::compile("sin(theta, u)", &resolve),
            Err(ExprError::Syntax(FormulaError::Arity { name: "sin", .. }))
        ));
        assert!(matches!(Program::compile("sine(theta)", &resolve), Err(ExprError::Syntax(FormulaError::Function(_)))));
        assert!(matches!(Program::compile("theta +", &resolve), Err(ExprError::Syntax(FormulaError::Truncated))));
    }
}
