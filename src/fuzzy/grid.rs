//! The grid fast path.
//!
//! A knowledge base built by SCO is a grid: each rule is a conjunction with exactly one term of
//! every input, and its consequents are Takagi–Sugeno terms. For an input vector only the rules
//! whose terms all have non-zero membership can fire (every t-norm has `T(a, 0) = 0`), and with
//! triangular partitions that is at most 2ⁿ cells. [`GridIndex`] maps each cell (one term per
//! input) to its rule, and evaluation enumerates only the cells of the non-zero terms, instead
//! of scanning every rule.
//!
//! The result is the general path's to rounding (the sums run in another order); the tests
//! hold it to 1e-12. An input that is NaN sends that evaluation down the general path, since
//! `Minimum` ignores NaN operands and the cells could not be enumerated.

use super::activation::Activation;
use super::defuzz::{Defuzzifier, WeightedKind};
use super::norm::TNorm;
use super::op::MACHEPS;
use super::rule::{Antecedent, RuleBlock, VarRef};
use super::semantics::Semantics;
use super::term::Shape;
use super::variable::{InputVariable, OutputVariable};

#[derive(Debug, Clone)]
struct SortedSupports {
    order: Vec<u32>,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl SortedSupports {
    fn build(terms: &[super::term::Term]) -> Option<SortedSupports> {
        let mut spans: Vec<(u32, f64, f64)> = Vec::with_capacity(terms.len());
        for (t, term) in terms.iter().enumerate() {
            let (a, b) = term.support()?;
            if a.is_nan() || b.is_nan() || a > b {
                return None;
            }
            // fuzzylite's comparisons treat values within MACHEPS of a vertex as on it, so a
            // membership can be non-zero (even slightly negative) just outside the support.
            spans.push((t as u32, a - 2.0 * MACHEPS, b + 2.0 * MACHEPS));
        }
        spans.sort_by(|x, y| x.1.total_cmp(&y.1));
        if spans.windows(2).any(|w| w[1].2 < w[0].2) {
            return None;
        }
        Some(SortedSupports {
            order: spans.iter().map(|s| s.0).collect(),
            lo: spans.iter().map(|s| s.1).collect(),
            hi: spans.iter().map(|s| s.2).collect(),
        })
    }
}

/// A Takagi–Sugeno consequent, resolved once.
#[derive(Debug, Clone)]
enum Consequent {
    Constant(f64),
    Linear(Vec<f64>),
}

/// Cells beyond this many are not indexed (the table would cost more than it saves).
const MAX_CELLS: usize = 1 << 22;
const NO_RULE: u32 = u32::MAX;

/// The cell → rule table of a grid knowledge base, with its scratch buffers.
#[derive(Debug, Clone)]
pub struct GridIndex {
    strides: Vec<usize>,
    cells: Vec<u32>,
    conjunction: Option<TNorm>,
    /// Per rule: its weight and the range of its conclusions in `conclusions`.
    rules: Vec<(f64, u32, u32)>,
    /// Flattened conclusions: the output, and the constant (or the linear coefficients).
    conclusions: Vec<(usize, Consequent)>,
    /// Per output: `Some(true)` for a weighted average, `Some(false)` for a weighted sum,
    /// `None` when no rule concludes on it.
    averages: Vec<Option<bool>>,
    /// Per input, when its terms have bounded supports ordered by both ends: the terms in
    /// that order with their (tolerance-widened) supports, so the covering terms are found by
    /// binary search instead of evaluating every term.
    sorted: Vec<Option<SortedSupports>>,
    /// The three-input path, when every rule concludes on every output once with a constant
    /// and every input's supports are ordered.
    fast3: Option<Fast3>,
    // Scratch: the non-zero terms of every input, flattened, and an odometer over them.
    active: Vec<(u32, f64)>,
    starts: Vec<usize>,
    counters: Vec<usize>,
    sums: Vec<(f64, f64, bool)>,
}

impl GridIndex {
    /// Indexes an engine's variables and rule blocks when they form a grid knowledge base,
    /// else `None`.
    pub fn build(inputs: &[InputVariable], outputs: &[OutputVariable], blocks: &[RuleBlock]) -> Option<GridIndex> {
        let enabled: Vec<usize> =
            (0..blocks.len()).filter(|&b| blocks[b].enabled && !blocks[b].rules.is_empty()).collect();
        let [block] = enabled.as_slice() else {
            return None;
        };
        let rb = &blocks[*block];
        if rb.activation != Activation::General || inputs.is_empty() {
            return None;
        }
        if inputs.iter().any(|v| !v.enabled || v.terms.is_empty()) {
            return None;
        }
        let n_in = inputs.len();
        let mut strides = vec![0usize; n_in];
        let mut size = 1usize;
        for i in (0..n_in).rev() {
            strides[i] = size;
            size = size.checked_mul(inputs[i].terms.len())?;
            if size > MAX_CELLS {
                return None;
            }
        }
        let mut cells = vec![NO_RULE; size];
        let mut rules = Vec::with_capacity(rb.rules.len());
        let mut conclusions = Vec::new();
        let mut concluded = vec![false; outputs.len()];
        for (r, rule) in rb.rules.iter().enumerate() {
            let mut terms = vec![usize::MAX; n_in];
            if !collect_conjunction(&rule.antecedent, &mut terms) || terms.contains(&usize::MAX) {
                return None;
            }
            let cell: usize = terms.iter().zip(&strides).map(|(t, s)| t * s).sum();
            if cells[cell] != NO_RULE {
                return None;
            }
            cells[cell] = u32::try_from(r).ok()?;
            let start = u32::try_from(conclusions.len()).ok()?;
            for c in &rule.consequent {
                if !c.hedges.is_empty() || !outputs[c.output].enabled {
                    return None;
                }
                concluded[c.output] = true;
                let z = match &outputs[c.output].terms[c.term].shape {
                    Shape::Constant(v) => Consequent::Constant(*v),
                    Shape::Linear(coef) => Consequent::Linear(coef.clone()),
                    _ => return None,
                };
                conclusions.push((c.output, z));
            }
            rules.push((rule.weight, start, u32::try_from(conclusions.len()).ok()?));
        }
        let mut averages = Vec::with_capacity(outputs.len());
        for (j, out) in outputs.iter().enumerate() {
            if !concluded[j] {
                averages.push(None);
                continue;
            }
            let average = match out.defuzzifier {
                Some(Defuzzifier::WeightedAverage(k)) if k != WeightedKind::Tsukamoto => true,
                Some(Defuzzifier::WeightedSum(k)) if k != WeightedKind::Tsukamoto => false,
                _ => return None,
            };
            if !out.terms.iter().all(|t| matches!(t.shape, Shape::Constant(_) | Shape::Linear(_))) {
                return None;
            }
            averages.push(Some(average));
        }
        let dense = dense_table(&rules, &conclusions, outputs.len());
        let mut index = GridIndex {
            fast3: None,
            strides,
            cells,
            conjunction: rb.conjunction,
            rules,
            conclusions,
            averages,
            sorted: inputs.iter().map(|v| SortedSupports::build(&v.terms)).collect(),
            active: Vec::new(),
            starts: vec![0; n_in + 1],
            counters: vec![0; n_in],
            sums: vec![(0.0, 0.0, false); outputs.len()],
        };
        index.fast3 = dense.and_then(|d| Fast3::build(&index, inputs, &d));
        Some(index)
    }

    /// Drops the three-input specialisation (tests compare it with the general grid loop).
    pub(crate) fn without_fast3(&mut self) {
        self.fast3 = None;
    }

    pub(crate) fn has_fast3(&self) -> bool {
        self.fast3.is_some()
    }

    /// The three-input path's tables, when it applies (for the C generator, which writes them
    /// out and runs the same loops).
    pub(crate) fn fast3_view(&self) -> Option<Fast3View<'_>> {
        let f = self.fast3.as_ref()?;
        fn axis(a: &Axis) -> AxisView<'_> {
            AxisView { hi: &a.hi, entries: &a.entries }
        }
        let mut rules: Vec<(u32, usize)> =
            self.cells.iter().enumerate().filter(|(_, r)| **r != NO_RULE).map(|(c, &r)| (r, c)).collect();
        rules.sort_unstable();
        Some(Fast3View {
            axes: [axis(&f.axes[0]), axis(&f.axes[1]), axis(&f.axes[2])],
            averages: &f.averages,
            table: &f.table,
            conjunction: self.conjunction,
            strides: &self.strides,
            rule_cells: rules.into_iter().map(|(_, c)| c).collect(),
        })
    }

    /// Number of cells in the table (the product of the inputs' term counts).
    pub fn cells(&self) -> usize {
        self.cells.len()
    }

    /// Evaluates the (already range-locked) inputs; `raw[j]` is `None` when no rule concluding
    /// on output `j` fired. Falls back to the general path's semantics for NaN inputs by
    /// reporting `false`.
    pub(crate) fn evaluate(
        &mut self,
        variables: &[InputVariable],
        inputs: &[f64],
        semantics: Semantics,
        raw: &mut [Option<f64>],
    ) -> bool {
        if inputs.iter().any(|x| x.is_nan()) {
            return false;
        }
        if let Some(fast) = self.fast3.as_mut()
            && fast.evaluate(variables, inputs, self.conjunction, semantics, raw).is_some()
        {
            return true;
        }
        self.active.clear();
        for (i, var) in variables.iter().enumerate() {
            self.starts[i] = self.active.len();
            let x = inputs[i];
            match &self.sorted[i] {
                Some(sup) => {
                    let first = sup.hi.partition_point(|&h| h < x);
                    for k in first..sup.order.len() {
                        if sup.lo[k] > x {
                            break;
                        }
                        let t = sup.order[k];
                        let mu = var.terms[t as usize].membership(x);
                        if mu != 0.0 {
                            self.active.push((t, mu));
                        }
                    }
                }
                None => {
                    for (t, term) in var.terms.iter().enumerate() {
                        let mu = term.membership(x);
                        if mu != 0.0 {
                            self.active.push((t as u32, mu));
                        }
                    }
                }
            }
            if self.active.len() == self.starts[i] {
                // No term of this input covers the value: no rule can fire.
                self.starts[variables.len()] = self.active.len();
                return self.finish(raw, true);
            }
        }
        let n_in = variables.len();
        self.starts[n_in] = self.active.len();
        self.sums.iter_mut().for_each(|s| *s = (0.0, 0.0, false));
        self.counters.iter_mut().for_each(|c| *c = 0);
        loop {
            let mut cell = 0usize;
            let mut degree = f64::NAN;
            for i in 0..n_in {
                let (t, mu) = self.active[self.starts[i] + self.counters[i]];
                cell += t as usize * self.strides[i];
                degree = if i == 0 {
                    mu
                } else {
                    match self.conjunction {
                        Some(tn) => tn.compute(degree, mu),
                        None => f64::NAN,
                    }
                };
            }
            let r = self.cells[cell];
            if r != NO_RULE {
                let (weight, from, to) = self.rules[r as usize];
                let d = weight * degree;
                if semantics.fires(d) {
                    for (output, z) in &self.conclusions[from as usize..to as usize] {
                        let z = match z {
                            Consequent::Constant(v) => *v,
                            Consequent::Linear(c) => super::term::linear(c, inputs),
                        };
                        let s = &mut self.sums[*output];
                        s.0 += d * z;
                        s.1 += d;
                        s.2 = true;
                    }
                }
            }
            // Advance the odometer, last input fastest.
            let mut i = n_in;
            loop {
                if i == 0 {
                    return self.finish(raw, false);
                }
                i -= 1;
                self.counters[i] += 1;
                if self.starts[i] + self.counters[i] < self.starts[i + 1] {
                    break;
                }
                self.counters[i] = 0;
            }
        }
    }

    fn finish(&mut self, raw: &mut [Option<f64>], nothing_fired: bool) -> bool {
        for (j, r) in raw.iter_mut().enumerate() {
            let (wz, w, fired) = self.sums[j];
            *r = match self.averages[j] {
                Some(average) if fired && !nothing_fired => Some(if average { wz / w } else { wz }),
                _ => None,
            };
        }
        true
    }
}

/// When every rule concludes on every output exactly once with a constant (the KBs SCO
/// builds): per rule its weight and its constants in output order, `1 + outputs` values a rule.
fn dense_table(rules: &[(f64, u32, u32)], conclusions: &[(usize, Consequent)], outputs: usize) -> Option<Vec<f64>> {
    let mut table = Vec::with_capacity(rules.len() * (1 + outputs));
    for &(weight, from, to) in rules {
        let row = table.len();
        table.push(weight);
        table.extend(std::iter::repeat_n(f64::NAN, outputs));
        let mut seen = vec![false; outputs];
        for (output, z) in &conclusions[from as usize..to as usize] {
            match z {
                Consequent::Constant(v) if !seen[*output] => {
                    seen[*output] = true;
                    table[row + 1 + output] = *v;
                }
                _ => return None,
            }
        }
        if !seen.iter().all(|&s| s) {
            return None;
        }
    }
    Some(table)
}

/// One input of [`Fast3`]: the tops of its terms' tolerance-widened supports in support
/// order (searched for the first covering term), and each term's record.
#[derive(Debug, Clone)]
struct Axis {
    hi: Vec<f64>,
    entries: Vec<Covering>,
}

/// One term of an [`Axis`], in support order: the bottom of its widened support, its triangle
/// `[a, b, c, height]` (`None` for another shape, evaluated by its term), the term and its
/// offset in the cell table.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Covering {
    pub lo: f64,
    pub triangle: Option<[f64; 4]>,
    pub term: u32,
    pub offset: u32,
}

/// At most this many terms of one input may cover a value on the three-input path (a
/// partition has two); more send the evaluation down the general grid loop.
pub(crate) const COVER: usize = 4;

/// One input of the three-input path, read-only: its terms in support order, the tops of
/// their widened supports and their records.
pub(crate) struct AxisView<'a> {
    pub hi: &'a [f64],
    pub entries: &'a [Covering],
}

/// The three-input path's tables, read-only (see [`GridIndex::fast3_view`]).
pub(crate) struct Fast3View<'a> {
    pub axes: [AxisView<'a>; 3],
    /// Per output: weighted average (`true`) or sum.
    pub averages: &'a [bool],
    /// Per cell: the rule's weight (NaN where no rule is) and its constants.
    pub table: &'a [f64],
    pub conjunction: Option<TNorm>,
    /// Per input: the cell index's stride (the last input's is 1).
    pub strides: &'a [usize],
    /// The cell of each rule, in the block's rule order.
    pub rule_cells: Vec<usize>,
}

/// The three-input grid with constant conclusions on every output (what SCO builds): the same
/// sums as the general grid loop, in the same order, without its bookkeeping.
#[derive(Debug, Clone)]
struct Fast3 {
    axes: [Axis; 3],
    /// Per output: weighted average (`true`) or weighted sum.
    averages: Vec<bool>,
    /// Per cell: its rule's weight (NaN where no rule is: its degree is then NaN and does
    /// not fire, as a rule of weight NaN does not) and constants, `1 + outputs` values a cell,
    /// so a covered cell is one read, not a cell → rule → conclusions chain.
    table: Vec<f64>,
    wz: Vec<f64>,
}

/// [`Fast3`]'s cell table is built up to this many values (8 MiB).
const FAST3_TABLE: usize = 1 << 20;

impl Fast3 {
    /// Over the rules' [`dense_table`].
    fn build(index: &GridIndex, inputs: &[InputVariable], dense: &[f64]) -> Option<Fast3> {
        if inputs.len() != 3 {
            return None;
        }
        let width = 1 + index.averages.len();
        if index.cells.len().checked_mul(width)? > FAST3_TABLE {
            return None;
        }
        let mut table = vec![f64::NAN; index.cells.len() * width];
        for (cell, &r) in index.cells.iter().enumerate() {
            if r != NO_RULE {
                table[cell * width..][..width].copy_from_slice(&dense[r as usize * width..][..width]);
            }
        }
        let mut axes = Vec::with_capacity(3);
        for (i, var) in inputs.iter().enumerate() {
            let sup = index.sorted[i].as_ref()?;
            let offset = sup.order.iter().map(|&t| u32::try_from(t as usize * index.strides[i] * width).ok());
            let offset = offset.collect::<Option<Vec<u32>>>()?;
            let entries = (0..sup.order.len())
                .map(|k| {
                    let t = sup.order[k];
                    let term = &var.terms[t as usize];
                    let triangle = match term.shape {
                        Shape::Triangle { a, b, c } => Some([a, b, c, term.height]),
                        _ => None,
                    };
                    Covering { lo: sup.lo[k], triangle, term: t, offset: offset[k] }
                })
                .collect();
            axes.push(Axis { hi: sup.hi.clone(), entries });
        }
        let averages = index.averages.iter().copied().collect::<Option<Vec<bool>>>()?;
        let n_out = averages.len();
        Some(Fast3 { axes: axes.try_into().ok()?, averages, table, wz: vec![0.0; n_out] })
    }

    /// The covering terms of `x` on `axis`: their cell offsets and memberships; `None` when
    /// more than [`COVER`] cover it.
    #[inline(always)]
    fn cover(axis: &Axis, var: &InputVariable, x: f64, out: &mut [(u32, f64); COVER]) -> Option<usize> {
        let mut n = 0;
        // The first support reaching `x`: the supports' tops are sorted, so it is the count
        // of those below `x` — branch-free over a few terms, a binary search over many.
        let first = if axis.hi.len() <= 16 {
            axis.hi.iter().map(|&h| usize::from(h < x)).sum()
        } else {
            axis.hi.partition_point(|&h| h < x)
        };
        for e in axis.entries.get(first..)? {
            if e.lo > x {
                break;
            }
            let mu = match e.triangle {
                Some([a, b, c, h]) => super::term::triangle(x, a, b, c, h),
                None => var.terms[e.term as usize].membership(x),
            };
            if mu != 0.0 {
                *out.get_mut(n)? = (e.offset, mu);
                n += 1;
            }
        }
        Some(n)
    }

    /// Evaluates non-NaN inputs into `raw` (`None` where no rule fired); `None` when an input
    /// has more covering terms than this path holds.
    #[inline]
    fn evaluate(
        &mut self,
        variables: &[InputVariable],
        inputs: &[f64],
        conjunction: Option<TNorm>,
        semantics: Semantics,
        raw: &mut [Option<f64>],
    ) -> Option<()> {
        let table = &self.table[..];
        let mut cover = [[(0u32, 0.0f64); COVER]; 3];
        let mut counts = [0usize; 3];
        for i in 0..3 {
            counts[i] = Self::cover(&self.axes[i], &variables[i], inputs[i], &mut cover[i])?;
            if counts[i] == 0 {
                raw.iter_mut().for_each(|r| *r = None);
                return Some(());
            }
        }
        let [a, b, c] = [&cover[0][..counts[0]], &cover[1][..counts[1]], &cover[2][..counts[2]]];
        let fired = if self.wz.len() == 3 {
            // The usual gain schedule (kp, kd, ki): the sums stay in registers.
            let mut wz = [0.0; 3];
            let fired = Self::sum_with(a, b, c, conjunction, table, semantics, &mut wz);
            self.wz.copy_from_slice(&wz);
            fired
        } else {
            self.wz.iter_mut().for_each(|v| *v = 0.0);
            Self::sum_with(a, b, c, conjunction, table, semantics, &mut self.wz[..])
        };
        for ((r, &wz), &average) in raw.iter_mut().zip(&self.wz).zip(&self.averages) {
            *r = fired.map(|w| if average { wz / w } else { wz });
        }
        Some(())
    }

    /// [`Fast3::sum`] with the conjunction resolved once, outside the loops.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn sum_with<O: Sums + ?Sized>(
        a: &[(u32, f64)],
        b: &[(u32, f64)],
        c: &[(u32, f64)],
        conjunction: Option<TNorm>,
        table: &[f64],
        semantics: Semantics,
        wz: &mut O,
    ) -> Option<f64> {
        match conjunction {
            Some(TNorm::Minimum) => Self::sum(a, b, c, f64::min, table, semantics, wz),
            Some(TNorm::AlgebraicProduct) => Self::sum(a, b, c, |x, y| x * y, table, semantics, wz),
            Some(tn) => Self::sum(a, b, c, |x, y| tn.compute(x, y), table, semantics, wz),
            None => Self::sum(a, b, c, |_, _| f64::NAN, table, semantics, wz),
        }
    }

    /// Σ d·z per output and Σ d (the same for every output: every rule concludes on each
    /// once) over the covered cells, last input fastest, the conjunction folded left: the
    /// general loop's operations in its order. `None` when no rule fired.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn sum<O: Sums + ?Sized>(
        a: &[(u32, f64)],
        b: &[(u32, f64)],
        c: &[(u32, f64)],
        tn: impl Fn(f64, f64) -> f64,
        table: &[f64],
        semantics: Semantics,
        wz: &mut O,
    ) -> Option<f64> {
        let n_out = wz.outputs();
        let (mut w, mut fired) = (0.0, false);
        for &(oa, ma) in a {
            for &(ob, mb) in b {
                let ab = (oa + ob) as usize;
                let dab = tn(ma, mb);
                for &(oc, mc) in c {
                    let row = &table[ab + oc as usize..][..1 + n_out];
                    let d = row[0] * tn(dab, mc);
                    if semantics.fires(d) {
                        wz.add(d, &row[1..]);
                        w += d;
                        fired = true;
                    }
                }
            }
        }
        fired.then_some(w)
    }
}

/// The per-output sums Σ d·z of [`Fast3`]: a fixed-size array (kept in registers) or a slice.
trait Sums {
    fn outputs(&self) -> usize;
    /// Adds `d·z[j]` to output j's sum.
    fn add(&mut self, d: f64, z: &[f64]);
}

impl<const N: usize> Sums for [f64; N] {
    #[inline(always)]
    fn outputs(&self) -> usize {
        N
    }
    #[inline(always)]
    fn add(&mut self, d: f64, z: &[f64]) {
        for (s, &z) in self.iter_mut().zip(&z[..N]) {
            *s += d * z;
        }
    }
}

impl Sums for [f64] {
    #[inline(always)]
    fn outputs(&self) -> usize {
        self.len()
    }
    #[inline(always)]
    fn add(&mut self, d: f64, z: &[f64]) {
        for (s, &z) in self.iter_mut().zip(z) {
            *s += d * z;
        }
    }
}

/// Collects `var is term` propositions of a pure conjunction over inputs; `false` when the
/// antecedent is anything else (an `or`, a hedge, an output variable, an input twice).
fn collect_conjunction(a: &Antecedent, terms: &mut [usize]) -> bool {
    match a {
        Antecedent::Is(p) => match (p.var, p.term) {
            (VarRef::Input(i), Some(t)) if p.hedges.is_empty() && terms[i] == usize::MAX => {
                terms[i] = t;
                true
            }
            _ => false,
        },
        Antecedent::And(l, r) => collect_conjunction(l, terms) && collect_conjunction(r, terms),
        Antecedent::Or(..) => false,
    }
}
