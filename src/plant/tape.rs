//! Several expressions of a model over shared definitions, compiled into one straight-line
//! register program: what a file plant ([`super::file`]) evaluates at every integration stage.
//!
//! The builder turns each expression tree into nodes of one graph: a node is an input slot, a
//! constant, or an operation on earlier nodes. Identical operations on identical operands are
//! one node (`sin(theta)` written in three derivatives is computed once); an operation on
//! constants is computed when it is built (the same function, so the same bits); `sin(a)` and
//! `cos(a)` are one node evaluated together ([`super::trig::sin_cos`], as the built-in plants
//! do); `a^2` is `a·a`. Inputs are marked as varying (time, states, inputs) or fixed for a run
//! (parameters): every node that reads no varying input is computed once per run by the
//! *prepare* program, so only what changes within a run is left in the per-call programs. A
//! node's register is its index, so a program is a list of `register = op(registers)` with no
//! allocation, lookup or recursion when it runs.

use std::collections::HashMap;

use super::expr::{Fun, ONE, TWO, function, truth};
use crate::fuzzy::function::Expr;

/// A node's operation.
#[derive(Debug, Clone, Copy)]
enum Node {
    Input,
    Const(f64),
    Neg(u32),
    Not(u32),
    Bin(Bin, u32, u32),
    /// A function of [`ONE`] by index.
    F1(usize, u32),
    /// A function of [`TWO`] by index.
    F2(usize, u32, u32),
    /// `sin` of the operand; the next node is its `cos`.
    Sin(u32),
    /// `cos` of the `Sin` node's operand, computed by that node (the one before it).
    Cos,
}

/// The binary operators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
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

/// What makes two nodes the same.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum Key {
    Const(u64),
    Neg(u32),
    Not(u32),
    Bin(Bin, u32, u32),
    Call(&'static str, u32, u32),
    Sin(u32),
}

/// One instruction: one node's operation, its result written to the node's register `d` and
/// kept in an accumulator (a local, so a CPU register) for the next instruction. An operand
/// is a register (`R`) or, when it is the previous node, the accumulator (`A`): a chain of
/// operations — most of a model's arithmetic — never waits on memory.
#[derive(Debug, Clone, Copy)]
enum Ins {
    AddRR(u32, u32, u32),
    AddAR(u32, u32),
    SubRR(u32, u32, u32),
    SubAR(u32, u32),
    SubRA(u32, u32),
    MulRR(u32, u32, u32),
    MulAR(u32, u32),
    DivRR(u32, u32, u32),
    DivAR(u32, u32),
    DivRA(u32, u32),
    BinRR(Bin, u32, u32, u32),
    BinAR(Bin, u32, u32),
    BinRA(Bin, u32, u32),
    NegR(u32, u32),
    NegA(u32),
    NotR(u32, u32),
    NotA(u32),
    F1R(usize, u32, u32),
    F1A(usize, u32),
    F2RR(usize, u32, u32, u32),
    F2AR(usize, u32, u32),
    F2RA(usize, u32, u32),
    /// `(d, d + 1) = sin_cos(operand)`; the accumulator keeps the sine.
    SinCosR(u32, u32),
    SinCosA(u32),
}

/// Builds the graph of a model's expressions.
#[derive(Debug, Default)]
pub struct Builder {
    nodes: Vec<Node>,
    /// Per node: the classes of varying input it reads (a bit per class; 0 for a node fixed
    /// within a run).
    reads: Vec<u32>,
    memo: HashMap<Key, u32>,
}

/// A node of the graph (its register in the compiled program).
pub type NodeId = u32;

impl Builder {
    pub fn new() -> Self {
        Builder::default()
    }

    /// A new input slot; `class` is its bit of varying input (time, a state, the control
    /// input, …), 0 for one fixed within a run (a parameter).
    pub fn input(&mut self, class: u32) -> NodeId {
        self.push(Node::Input, class)
    }

    /// The number of nodes so far.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether there is no node.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The classes of varying input node `n` reads (0: fixed within a run).
    pub fn reads(&self, n: NodeId) -> u32 {
        self.reads[n as usize]
    }

    fn push(&mut self, node: Node, reads: u32) -> NodeId {
        self.nodes.push(node);
        self.reads.push(reads);
        (self.nodes.len() - 1) as NodeId
    }

    fn constant(&mut self, v: f64) -> NodeId {
        let key = Key::Const(v.to_bits());
        if let Some(&n) = self.memo.get(&key) {
            return n;
        }
        let n = self.push(Node::Const(v), 0);
        self.memo.insert(key, n);
        n
    }

    fn value(&self, n: NodeId) -> Option<f64> {
        match self.nodes[n as usize] {
            Node::Const(v) => Some(v),
            _ => None,
        }
    }

    /// The node of `key`, made by `make` (with the operands' reads) when there is none.
    fn node(&mut self, key: Key, operands: &[NodeId], node: Node) -> NodeId {
        if let Some(&n) = self.memo.get(&key) {
            return n;
        }
        let reads = operands.iter().fold(0, |r, &o| r | self.reads[o as usize]);
        let n = self.push(node, reads);
        self.memo.insert(key, n);
        n
    }

    /// The node of expression `e`, names resolved by `resolve` (`pi` and `e` are the constants
    /// unless it knows them). Names it does not know are appended to `unknown` (each once),
    /// and stand for NaN.
    pub(crate) fn expr(
        &mut self,
        e: &Expr,
        resolve: &dyn Fn(&str) -> Option<NodeId>,
        unknown: &mut Vec<String>,
    ) -> NodeId {
        match e {
            Expr::Num(v) => self.constant(*v),
            Expr::Var(name) => match (resolve(name), name.as_str()) {
                (Some(n), _) => n,
                (None, "pi") => self.constant(std::f64::consts::PI),
                (None, "e") => self.constant(std::f64::consts::E),
                (None, _) => {
                    if !unknown.contains(name) {
                        unknown.push(name.clone());
                    }
                    self.constant(f64::NAN)
                }
            },
            Expr::Neg(a) => {
                let a = self.expr(a, resolve, unknown);
                match self.value(a) {
                    Some(v) => self.constant(-v),
                    None => self.node(Key::Neg(a), &[a], Node::Neg(a)),
                }
            }
            Expr::Not(a) => {
                let a = self.expr(a, resolve, unknown);
                match self.value(a) {
                    Some(v) => self.constant(truth(v == 0.0)),
                    None => self.node(Key::Not(a), &[a], Node::Not(a)),
                }
            }
            Expr::Bin(c, a, b) => {
                let (a, b) = (self.expr(a, resolve, unknown), self.expr(b, resolve, unknown));
                let op = match c {
                    '+' => Bin::Add,
                    '-' => Bin::Sub,
                    '*' => Bin::Mul,
                    '/' => Bin::Div,
                    '%' => Bin::Rem,
                    '^' => Bin::Pow,
                    '&' => Bin::And,
                    _ => Bin::Or,
                };
                self.binary(op, a, b)
            }
            Expr::Call(name, args) => {
                let args: Vec<NodeId> = args.iter().map(|a| self.expr(a, resolve, unknown)).collect();
                let constants: Option<Vec<f64>> = args.iter().map(|&a| self.value(a)).collect();
                match (*name, function(name), &args[..]) {
                    ("sin" | "cos", _, &[a]) => {
                        if let Some(v) = self.value(a) {
                            let (s, c) = super::trig::sin_cos(v);
                            return self.constant(if *name == "sin" { s } else { c });
                        }
                        let s = match self.memo.get(&Key::Sin(a)) {
                            Some(&s) => s,
                            None => {
                                let s = self.node(Key::Sin(a), &[a], Node::Sin(a));
                                let reads = self.reads[s as usize];
                                self.push(Node::Cos, reads);
                                s
                            }
                        };
                        if *name == "sin" { s } else { s + 1 }
                    }
                    ("pow", _, &[a, b]) => self.binary(Bin::Pow, a, b),
                    (_, Some(Fun::One(k)), &[a]) => match constants {
                        Some(c) => self.constant((ONE[k].f)(c[0])),
                        None => self.node(Key::Call(name, a, u32::MAX), &[a], Node::F1(k, a)),
                    },
                    (_, Some(Fun::Two(k)), &[a, b]) => match constants {
                        Some(c) => self.constant((TWO[k].f)(c[0], c[1])),
                        None => self.node(Key::Call(name, a, b), &[a, b], Node::F2(k, a, b)),
                    },
                    // The parser checked every call's function and arity.
                    _ => self.constant(f64::NAN),
                }
            }
        }
    }

    fn binary(&mut self, op: Bin, a: NodeId, b: NodeId) -> NodeId {
        match (self.value(a), self.value(b)) {
            (Some(x), Some(y)) => self.constant(op.apply(x, y)),
            // a² is a·a: one rounding, as the correctly rounded power has.
            (_, Some(y)) if op == Bin::Pow && y == 2.0 => self.binary(Bin::Mul, a, a),
            _ => self.node(Key::Bin(op, a, b), &[a, b], Node::Bin(op, a, b)),
        }
    }

    /// The operands of node `i`.
    fn operands(&self, i: usize) -> [Option<u32>; 2] {
        match self.nodes[i] {
            Node::Input | Node::Const(_) | Node::Cos => [None, None],
            Node::Neg(a) | Node::Not(a) | Node::F1(_, a) | Node::Sin(a) => [Some(a), None],
            Node::Bin(_, a, b) | Node::F2(_, a, b) => [Some(a), Some(b)],
        }
    }

    /// The instructions computing the nodes of `order` (operands first), one each: every
    /// result goes to its node's register, and an operand that is the previous node's result
    /// is read from the accumulator.
    fn emit(&self, order: &[usize]) -> Vec<Ins> {
        let mut out = Vec::with_capacity(order.len());
        let mut acc: Option<u32> = None;
        for &i in order {
            let d = i as u32;
            let is_acc = |x: u32| acc == Some(x);
            let ins = match self.nodes[i] {
                Node::Input | Node::Const(_) | Node::Cos => continue,
                Node::Neg(a) if is_acc(a) => Ins::NegA(d),
                Node::Neg(a) => Ins::NegR(a, d),
                Node::Not(a) if is_acc(a) => Ins::NotA(d),
                Node::Not(a) => Ins::NotR(a, d),
                Node::F1(f, a) if is_acc(a) => Ins::F1A(f, d),
                Node::F1(f, a) => Ins::F1R(f, a, d),
                Node::Sin(a) if is_acc(a) => Ins::SinCosA(d),
                Node::Sin(a) => Ins::SinCosR(a, d),
                Node::F2(f, a, b) if is_acc(a) => Ins::F2AR(f, b, d),
                Node::F2(f, a, b) if is_acc(b) => Ins::F2RA(f, a, d),
                Node::F2(f, a, b) => Ins::F2RR(f, a, b, d),
                Node::Bin(op, a, b) => match (op, is_acc(a), is_acc(b)) {
                    // Addition and multiplication are exact in either order.
                    (Bin::Add, true, _) => Ins::AddAR(b, d),
                    (Bin::Add, false, true) => Ins::AddAR(a, d),
                    (Bin::Add, false, false) => Ins::AddRR(a, b, d),
                    (Bin::Mul, true, _) => Ins::MulAR(b, d),
                    (Bin::Mul, false, true) => Ins::MulAR(a, d),
                    (Bin::Mul, false, false) => Ins::MulRR(a, b, d),
                    (Bin::Sub, true, _) => Ins::SubAR(b, d),
                    (Bin::Sub, false, true) => Ins::SubRA(a, d),
                    (Bin::Sub, false, false) => Ins::SubRR(a, b, d),
                    (Bin::Div, true, _) => Ins::DivAR(b, d),
                    (Bin::Div, false, true) => Ins::DivRA(a, d),
                    (Bin::Div, false, false) => Ins::DivRR(a, b, d),
                    (_, true, _) => Ins::BinAR(op, b, d),
                    (_, false, true) => Ins::BinRA(op, a, d),
                    (_, false, false) => Ins::BinRR(op, a, b, d),
                },
            };
            out.push(ins);
            acc = Some(d);
        }
        out
    }

    /// The program computing the roots of each list (one per-call program per list) after
    /// what is fixed within a run; only the nodes some root needs are kept.
    pub fn finish(self, lists: &[&[NodeId]]) -> Program {
        let n = self.nodes.len();
        // Which nodes each list needs (operands precede their nodes, so one backward pass).
        let needed = |roots: &[NodeId]| -> Vec<bool> {
            let mut need = vec![false; n];
            for &r in roots {
                need[r as usize] = true;
            }
            for i in (0..n).rev() {
                if !need[i] {
                    continue;
                }
                if matches!(self.nodes[i], Node::Cos) {
                    need[i - 1] = true;
                }
                for o in self.operands(i).into_iter().flatten() {
                    need[o as usize] = true;
                }
            }
            need
        };
        let mut image = vec![0.0; n];
        for (i, node) in self.nodes.iter().enumerate() {
            if let Node::Const(v) = node {
                image[i] = *v;
            }
        }
        let needs: Vec<Vec<bool>> = lists.iter().map(|l| needed(l)).collect();
        let computed = |i: usize| !matches!(self.nodes[i], Node::Input | Node::Const(_) | Node::Cos);
        let prepare_order: Vec<usize> =
            (0..n).filter(|&i| self.reads[i] == 0 && computed(i) && needs.iter().any(|need| need[i])).collect();
        // What is fixed within a run is kept in its register for every per-call program.
        let prepare = self.emit(&prepare_order);
        let programs = needs
            .iter()
            .map(|need| {
                let order: Vec<usize> = (0..n).filter(|&i| self.reads[i] != 0 && need[i] && computed(i)).collect();
                self.emit(&order)
            })
            .collect();
        let roots = lists.iter().map(|l| l.to_vec()).collect();
        Program { image, prepare, programs, roots }
    }
}

/// A compiled model: the registers' initial values (constants in place), the instructions
/// computing what is fixed within a run, and one per-call program per list of roots.
#[derive(Debug, Clone)]
pub struct Program {
    image: Vec<f64>,
    prepare: Vec<Ins>,
    programs: Vec<Vec<Ins>>,
    /// Each per-call program's roots, in the order given.
    roots: Vec<Vec<NodeId>>,
}

impl Program {
    /// A register file for one run: the constants, then `inputs` written by the caller, then
    /// [`Program::prepare`].
    pub fn registers(&self) -> Vec<f64> {
        self.image.clone()
    }

    /// Computes what reads only fixed inputs (call after writing them).
    pub fn prepare(&self, r: &mut [f64]) {
        run(&self.prepare, r, self.image.len());
    }

    /// Runs per-call program `k` (call after writing the varying inputs).
    #[inline]
    pub fn run(&self, k: usize, r: &mut [f64]) {
        run(&self.programs[k], r, self.image.len());
    }

    /// Instructions per call of program `k` (what one evaluation costs).
    pub fn len(&self, k: usize) -> usize {
        self.programs[k].len()
    }

    /// Instructions run once per run.
    pub fn prepared(&self) -> usize {
        self.prepare.len()
    }
}

impl Program {
    /// The per-call programs `which` as C99, one function each, `void qfi_pK(double t, const
    /// double *x, const double *u, double *out, const double *r, F1 f1, F2 f2, SC sc)`: the
    /// varying inputs read from `t`, `x` and `u` as `inputs` maps their nodes (to `t`, `x[i]`,
    /// `u[i]`), everything fixed within a run from the prepared register file `r` (read only),
    /// and program K's roots written to `out` in order. Every operation is one statement on a
    /// local (no reassociation: C evaluates what is written): `+ − · /`, negation, comparisons
    /// and `and` / `or` inline, every function through the tables of `expr::ONE` and `TWO`'s C
    /// wrappers of the same Rust code, `sin`-`cos` through `sc`. With FP contraction off it
    /// computes the interpreter's bits.
    pub fn c_source(&self, which: &[usize], inputs: &[(NodeId, String)]) -> String {
        let mut s = String::from(
            "/* A qfi plant model, generated. */\ntypedef double (*qfi_f1)(double);\ntypedef double (*qfi_f2)(double, double);\ntypedef void (*qfi_sc)(double, double *, double *);\n",
        );
        let input: std::collections::HashMap<u32, &str> = inputs.iter().map(|(n, e)| (*n, e.as_str())).collect();
        for &k in which {
            s += &format!(
                "\nvoid qfi_p{k}(double t, const double *restrict x, const double *restrict u, double *restrict out, const double *restrict r, const qfi_f1 *f1, const qfi_f2 *f2, qfi_sc sc) {{\n    (void)t; (void)x; (void)u; (void)f1; (void)f2; (void)sc;\n"
            );
            let mut local = std::collections::HashSet::new();
            let mut prev = 0u32;
            let reg = |local: &std::collections::HashSet<u32>, a: u32| match input.get(&a) {
                _ if local.contains(&a) => format!("v{a}"),
                Some(e) => e.to_string(),
                None => format!("r[{a}]"),
            };
            for ins in &self.programs[k] {
                let acc = format!("v{prev}");
                let r = |a: u32| reg(&local, a);
                let (d, expr) = match *ins {
                    Ins::AddRR(a, b, d) => (d, format!("{} + {}", r(a), r(b))),
                    Ins::AddAR(b, d) => (d, format!("{acc} + {}", r(b))),
                    Ins::SubRR(a, b, d) => (d, format!("{} - {}", r(a), r(b))),
                    Ins::SubAR(b, d) => (d, format!("{acc} - {}", r(b))),
                    Ins::SubRA(a, d) => (d, format!("{} - {acc}", r(a))),
                    Ins::MulRR(a, b, d) => (d, format!("{} * {}", r(a), r(b))),
                    Ins::MulAR(b, d) => (d, format!("{acc} * {}", r(b))),
                    Ins::DivRR(a, b, d) => (d, format!("{} / {}", r(a), r(b))),
                    Ins::DivAR(b, d) => (d, format!("{acc} / {}", r(b))),
                    Ins::DivRA(a, d) => (d, format!("{} / {acc}", r(a))),
                    Ins::BinRR(op, a, b, d) => (d, c_bin(op, &r(a), &r(b))),
                    Ins::BinAR(op, b, d) => (d, c_bin(op, &acc, &r(b))),
                    Ins::BinRA(op, a, d) => (d, c_bin(op, &r(a), &acc)),
                    Ins::NegR(a, d) => (d, format!("-{}", r(a))),
                    Ins::NegA(d) => (d, format!("-{acc}")),
                    Ins::NotR(a, d) => (d, format!("({} == 0.0 ? 1.0 : 0.0)", r(a))),
                    Ins::NotA(d) => (d, format!("({acc} == 0.0 ? 1.0 : 0.0)")),
                    Ins::F1R(f, a, d) => (d, format!("f1[{f}]({})", r(a))),
                    Ins::F1A(f, d) => (d, format!("f1[{f}]({acc})")),
                    Ins::F2RR(f, a, b, d) => (d, format!("f2[{f}]({}, {})", r(a), r(b))),
                    Ins::F2AR(f, b, d) => (d, format!("f2[{f}]({acc}, {})", r(b))),
                    Ins::F2RA(f, a, d) => (d, format!("f2[{f}]({}, {acc})", r(a))),
                    Ins::SinCosR(..) | Ins::SinCosA(..) => {
                        let (x, d) = match *ins {
                            Ins::SinCosR(a, d) => (r(a), d),
                            Ins::SinCosA(d) => (acc.clone(), d),
                            _ => unreachable!("matched above"),
                        };
                        s += &format!("    double v{d}, v{}; sc({x}, &v{d}, &v{});\n", d + 1, d + 1);
                        local.extend([d, d + 1]);
                        prev = d;
                        continue;
                    }
                };
                s += &format!("    const double v{d} = {expr};\n");
                local.insert(d);
                prev = d;
            }
            for (i, &root) in self.roots[k].iter().enumerate() {
                s += &format!("    out[{i}] = {};\n", reg(&local, root));
            }
            s += "}\n";
        }
        s
    }

    /// The register file's length.
    pub fn registers_len(&self) -> usize {
        self.image.len()
    }
}

/// A binary operation other than `+ − · /` as C.
fn c_bin(op: Bin, a: &str, b: &str) -> String {
    match op {
        Bin::Add => format!("{a} + {b}"),
        Bin::Sub => format!("{a} - {b}"),
        Bin::Mul => format!("{a} * {b}"),
        Bin::Div => format!("{a} / {b}"),
        Bin::Rem => format!("f2[{}]({a}, {b})", super::expr::two("fmod")),
        Bin::Pow => format!("f2[{}]({a}, {b})", super::expr::two("pow")),
        Bin::And => format!("(({a}) != 0.0 && ({b}) != 0.0 ? 1.0 : 0.0)"),
        Bin::Or => format!("(({a}) != 0.0 || ({b}) != 0.0 ? 1.0 : 0.0)"),
    }
}

/// Runs `program` on the register file `r`.
///
/// Every register an instruction names is a node of the graph it was built from, and a sine's
/// cosine is the node after it, so each index is below the graph's node count; [`Program`]
/// runs only its own programs on a register file of exactly that length (checked on entry),
/// which is what makes the unchecked accesses sound. Without the bounds checks an instruction
/// is a handful of machine instructions instead of twenty.
#[inline]
fn run(program: &[Ins], r: &mut [f64], len: usize) {
    assert_eq!(r.len(), len, "a register file of another program");
    let p = r.as_mut_ptr();
    // SAFETY: see above: `i < len == r.len()` for every index the program holds.
    let get = |i: u32| unsafe { *p.add(i as usize) };
    let mut acc = 0.0f64;
    for ins in program {
        let d = match *ins {
            Ins::AddRR(a, b, d) => {
                acc = get(a) + get(b);
                d
            }
            Ins::AddAR(b, d) => {
                acc += get(b);
                d
            }
            Ins::SubRR(a, b, d) => {
                acc = get(a) - get(b);
                d
            }
            Ins::SubAR(b, d) => {
                acc -= get(b);
                d
            }
            Ins::SubRA(a, d) => {
                acc = get(a) - acc;
                d
            }
            Ins::MulRR(a, b, d) => {
                acc = get(a) * get(b);
                d
            }
            Ins::MulAR(b, d) => {
                acc *= get(b);
                d
            }
            Ins::DivRR(a, b, d) => {
                acc = get(a) / get(b);
                d
            }
            Ins::DivAR(b, d) => {
                acc /= get(b);
                d
            }
            Ins::DivRA(a, d) => {
                acc = get(a) / acc;
                d
            }
            Ins::BinRR(op, a, b, d) => {
                acc = op.apply(get(a), get(b));
                d
            }
            Ins::BinAR(op, b, d) => {
                acc = op.apply(acc, get(b));
                d
            }
            Ins::BinRA(op, a, d) => {
                acc = op.apply(get(a), acc);
                d
            }
            Ins::NegR(a, d) => {
                acc = -get(a);
                d
            }
            Ins::NegA(d) => {
                acc = -acc;
                d
            }
            Ins::NotR(a, d) => {
                acc = truth(get(a) == 0.0);
                d
            }
            Ins::NotA(d) => {
                acc = truth(acc == 0.0);
                d
            }
            Ins::F1R(f, a, d) => {
                acc = (ONE[f].f)(get(a));
                d
            }
            Ins::F1A(f, d) => {
                acc = (ONE[f].f)(acc);
                d
            }
            Ins::F2RR(f, a, b, d) => {
                acc = (TWO[f].f)(get(a), get(b));
                d
            }
            Ins::F2AR(f, b, d) => {
                acc = (TWO[f].f)(acc, get(b));
                d
            }
            Ins::F2RA(f, a, d) => {
                acc = (TWO[f].f)(get(a), acc);
                d
            }
            Ins::SinCosR(a, d) => {
                let c;
                (acc, c) = super::trig::sin_cos(get(a));
                // SAFETY: as above.
                unsafe { *p.add(d as usize + 1) = c };
                d
            }
            Ins::SinCosA(d) => {
                let c;
                (acc, c) = super::trig::sin_cos(acc);
                // SAFETY: as above.
                unsafe { *p.add(d as usize + 1) = c };
                d
            }
        };
        // SAFETY: as above.
        unsafe { *p.add(d as usize) = acc };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fuzzy::function::{FUNCTIONS, Formula, parse_expr};
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    /// Builds `texts` over inputs `theta, omega` (varying) and `u, m_c` (fixed), one root each.
    fn build(texts: &[&str]) -> (Program, Vec<NodeId>, [NodeId; 4]) {
        let mut b = Builder::new();
        let inputs = [b.input(1), b.input(1), b.input(0), b.input(0)];
        let names = ["theta", "omega", "u", "m_c"];
        let resolve = |n: &str| names.iter().position(|m| *m == n).map(|i| inputs[i]);
        let mut unknown = Vec::new();
        let roots: Vec<NodeId> = texts
            .iter()
            .map(|t| b.expr(&parse_expr(t, super::super::expr::MODEL_FUNCTIONS).unwrap(), &resolve, &mut unknown))
            .collect();
        assert!(unknown.is_empty(), "{unknown:?}");
        (b.finish(&[&roots]), roots, inputs)
    }

    fn eval(p: &Program, roots: &[NodeId], inputs: [NodeId; 4], values: &[f64]) -> Vec<f64> {
        let mut r = p.registers();
        for (i, v) in inputs.iter().zip(values) {
            r[*i as usize] = *v;
        }
        p.prepare(&mut r);
        p.run(0, &mut r);
        roots.iter().map(|&n| r[n as usize]).collect()
    }

    #[test]
    fn the_program_computes_the_tree_walks_bits() {
        // Every function and operator, against the engine's tree-walking evaluator; sin and cos
        // are the plants' (within 2 ulp of the library's, checked in `trig`), so the texts
        // with them are compared to the tree walk with `trig`'s values substituted.
        let mut texts: Vec<String> = FUNCTIONS
            .iter()
            .filter(|(f, _)| !matches!(*f, "sin" | "cos"))
            .map(|(f, n)| if *n == 1 { format!("{f}(theta * 0.3 - omega)") } else { format!("{f}(theta, omega - u)") })
            .collect();
        texts.extend(
            [
                "(m_c + 0.1) * 9.81 * theta - omega * (u + 0.05 * omega^2 * theta)",
                "2 ^ 3 ^ 2 + -theta ^ 2 + omega ^ 2.5",
                "-(1 + 2) * u % 0.7 + !(omega) - ~theta",
                "gt(theta, 0) or u and !m_c",
                "(1 + 2) * (3 - 4) / 5 + pi * e / m_c",
                "min(max(u, -10), 10) * atan2(theta, omega)",
                "theta / (omega - omega)",
            ]
            .map(String::from),
        );
        let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
        let (p, roots, inputs) = build(&refs);
        let names = ["theta", "omega", "u", "m_c"];
        let mut rng = StdRng::seed_from_u64(37);
        for _ in 0..50 {
            let values: Vec<f64> = names.iter().map(|_| rng.random_range(-3.0..3.0)).collect();
            let got = eval(&p, &roots, inputs, &values);
            for (text, got) in texts.iter().zip(got) {
                let want = Formula::parse(text)
                    .unwrap()
                    .eval(f64::NAN, &|n| names.iter().position(|m| *m == n).map(|i| values[i]));
                assert!(got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()), "{text}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn sign_is_minus_one_zero_or_one_and_nan_for_nan() {
        let (p, roots, inputs) = build(&["sign(theta) + 0 * omega", "sign(u)"]);
        for (x, s) in [(2.5, 1.0), (-0.1, -1.0), (0.0, 0.0), (-0.0, 0.0)] {
            assert_eq!(eval(&p, &roots, inputs, &[x, 1.0, x, 0.0]), vec![s, s], "{x}");
        }
        assert!(eval(&p, &roots, inputs, &[f64::NAN, 1.0, 0.0, 0.0])[0].is_nan());
    }

    #[test]
    fn shared_work_is_done_once_and_fixed_work_once_per_run() {
        let (p, roots, inputs) = build(&[
            "m_c * sin(theta) + cos(theta) * omega",
            "sin(theta) * cos(theta) / (m_c + u)",
            "(m_c + u) * omega * omega",
        ]);
        // Per call: sin-cos, m_c·sin, cos·ω, +, sin·cos, /, (m_c+u)·ω, ·ω; m_c + u once per run.
        assert_eq!((p.len(0), p.prepared()), (8, 1), "{p:?}");
        let (th, om, u, m) = (0.7f64, -1.3f64, 0.4f64, 2.0f64);
        let (s, c) = crate::plant::trig::sin_cos(th);
        let got = eval(&p, &roots, inputs, &[th, om, u, m]);
        assert_eq!(got, vec![m * s + c * om, s * c / (m + u), (m + u) * om * om]);
        // Constants fold to nothing at all.
        let (p, roots, inputs) = build(&["(1 + 2) * 3 - sin(0) + pi"]);
        assert_eq!((p.len(0), p.prepared()), (0, 0));
        assert_eq!(eval(&p, &roots, inputs, &[0.0; 4]), vec![9.0 + std::f64::consts::PI]);
    }
}
