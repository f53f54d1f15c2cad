//! A run's metrics as a flat list of numbers, every field exactly (non-finite values
//! included): what a sharded command's part file keeps per run
//! ([`crate::sim::scenario::Catalogue::to_record`]). Flags are 0 or 1; an `Option` is a flag
//! and, when set, its values; a list is its length and then its entries. [`Record`] writes one,
//! [`Fields`] reads it back, refusing anything else — a list longer than what is left, a flag
//! that is neither 0 nor 1, numbers left over — so that a part file cannot make a reader
//! allocate what it does not hold.

use crate::control::Gains;

/// A record being written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record(Vec<f64>);

impl Record {
    pub fn new() -> Record {
        Record::default()
    }

    pub fn num(mut self, x: f64) -> Record {
        self.0.push(x);
        self
    }

    pub fn nums(mut self, xs: &[f64]) -> Record {
        self.0.extend_from_slice(xs);
        self
    }

    pub fn flag(self, b: bool) -> Record {
        self.num(f64::from(u8::from(b)))
    }

    /// A count that is not a list's length (read back with [`Fields::count`]).
    pub fn count(self, n: usize) -> Record {
        self.num(n as f64)
    }

    pub fn gains(self, g: Gains) -> Record {
        self.nums(&[g.kp, g.kd, g.ki])
    }

    pub fn opt_num(self, x: Option<f64>) -> Record {
        match x {
            Some(x) => self.flag(true).num(x),
            None => self.flag(false),
        }
    }

    pub fn opt_gains(self, g: Option<Gains>) -> Record {
        match g {
            Some(g) => self.flag(true).gains(g),
            None => self.flag(false),
        }
    }

    /// A list: its length, then its entries.
    pub fn list(self, xs: &[f64]) -> Record {
        self.count(xs.len()).nums(xs)
    }

    pub fn gains_list(self, gs: &[Gains]) -> Record {
        gs.iter().fold(self.count(gs.len()), |r, g| r.gains(*g))
    }

    pub fn into_vec(self) -> Vec<f64> {
        self.0
    }
}

/// A record being read; every method is `None` when the record is not what it expects.
#[derive(Debug, Clone)]
pub struct Fields<'r> {
    rest: &'r [f64],
}

impl<'r> Fields<'r> {
    pub fn new(record: &'r [f64]) -> Fields<'r> {
        Fields { rest: record }
    }

    pub fn num(&mut self) -> Option<f64> {
        let (&x, rest) = self.rest.split_first()?;
        self.rest = rest;
        Some(x)
    }

    pub fn flag(&mut self) -> Option<bool> {
        match self.num()? {
            0.0 => Some(false),
            1.0 => Some(true),
            _ => None,
        }
    }

    /// A whole number up to 10⁹ that is not a list's length.
    pub fn count(&mut self) -> Option<usize> {
        let x = self.num()?;
        (x >= 0.0 && x.fract() == 0.0 && x <= 1e9).then_some(x as usize)
    }

    pub fn gains(&mut self) -> Option<Gains> {
        Some(Gains { kp: self.num()?, kd: self.num()?, ki: self.num()? })
    }

    pub fn opt_num(&mut self) -> Option<Option<f64>> {
        Some(if self.flag()? { Some(self.num()?) } else { None })
    }

    pub fn opt_gains(&mut self) -> Option<Option<Gains>> {
        Some(if self.flag()? { Some(self.gains()?) } else { None })
    }

    /// A list's length: no more than the numbers left, `per` to an entry.
    fn len(&mut self, per: usize) -> Option<usize> {
        self.count().filter(|&n| n.checked_mul(per).is_some_and(|k| k <= self.rest.len()))
    }

    pub fn list(&mut self) -> Option<Vec<f64>> {
        let n = self.len(1)?;
        (0..n).map(|_| self.num()).collect()
    }

    pub fn gains_list(&mut self) -> Option<Vec<Gains>> {
        let n = self.len(3)?;
        (0..n).map(|_| self.gains()).collect()
    }

    /// `value` when nothing is left over.
    pub fn end<T>(self, value: T) -> Option<T> {
        self.rest.is_empty().then_some(value)
    }
}

/// The problems of a run's numbers read back from a part file: what no real run can give
/// (`Checks::problem` is the first, as one phrase).
#[derive(Debug, Default)]
pub struct Checks(Vec<String>);

impl Checks {
    pub fn new() -> Checks {
        Checks::default()
    }

    /// A finite number ≥ 0 (an integral of squares or magnitudes, a time, a spread).
    pub fn nonneg(mut self, name: &str, x: f64) -> Checks {
        if !(x.is_finite() && x >= 0.0) {
            self.0.push(format!("{name} {x:?} is not a finite number ≥ 0"));
        }
        self
    }

    pub fn finite(mut self, name: &str, x: f64) -> Checks {
        if !x.is_finite() {
            self.0.push(format!("{name} {x:?} is not finite"));
        }
        self
    }

    /// A fraction in [0, 1].
    pub fn fraction(mut self, name: &str, x: f64) -> Checks {
        if !(0.0..=1.0).contains(&x) {
            self.0.push(format!("{name} {x:?} is not a fraction in [0, 1]"));
        }
        self
    }

    pub fn gains(self, name: &str, g: &Gains, spread: bool) -> Checks {
        let check = |c: Checks, part: &str, x: f64| {
            let n = format!("{name}.{part}");
            if spread { c.nonneg(&n, x) } else { c.finite(&n, x) }
        };
        let c = check(self, "kp", g.kp);
        let c = check(c, "kd", g.kd);
        check(c, "ki", g.ki)
    }

    /// What a run of `spec` records about the controller: one no-rule fraction per FC, a
    /// qubit fraction exactly when it has a gate, applied gains exactly when it applies some
    /// (`gains`: whether the record holds them); every fraction in [0, 1].
    pub fn controller(
        self,
        spec: &crate::control::ControllerSpec,
        no_rule: &[f64],
        qubits: Option<f64>,
        gains: bool,
    ) -> Checks {
        let fcs = spec.fc_count();
        let mut c = self
            .holds(no_rule.len() == fcs, || {
                format!("{} no-rule fractions for a controller of {fcs} FCs", no_rule.len())
            })
            .holds(qubits.is_some() == spec.has_gate(), || {
                "a gate's qubit fraction that the controller does not have (or none where it has a gate)".into()
            })
            .holds(gains == spec.applies_gains(), || {
                "gains where the controller applies none (or none where it does)".into()
            });
        for x in no_rule {
            c = c.fraction("no_rule_fraction", *x);
        }
        if let Some(q) = qubits {
            c = c.fraction("qubit_bound_fraction", q);
        }
        c
    }

    /// `what` must hold, else `problem`.
    pub fn holds(mut self, what: bool, problem: impl FnOnce() -> String) -> Checks {
        if !what {
            self.0.push(problem());
        }
        self
    }

    pub fn problem(self) -> Option<String> {
        self.0.into_iter().next()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_reads_back_and_refuses_what_it_does_not_hold() {
        let g = Gains { kp: 1.0, kd: f64::NAN, ki: -0.0 };
        let r =
            Record::new().num(0.3).flag(true).count(7).opt_gains(Some(g)).opt_num(None).list(&[0.5]).gains_list(&[g]);
        let v = r.into_vec();
        let mut f = Fields::new(&v);
        assert_eq!((f.num(), f.flag(), f.count()), (Some(0.3), Some(true), Some(7)));
        assert_eq!(format!("{:?}", f.opt_gains()), format!("{:?}", Some(Some(g))));
        assert_eq!((f.opt_num(), f.list()), (Some(None), Some(vec![0.5])));
        assert_eq!(format!("{:?}", f.gains_list()), format!("{:?}", Some(vec![g])));
        assert_eq!(f.end(()), Some(()));
        // A list claiming a billion entries is refused before anything is allocated for it.
        assert_eq!(Fields::new(&[1e9, 0.0]).list(), None);
        assert_eq!(Fields::new(&[2.0, 0.0, 0.0, 0.0, 0.0, 0.0]).gains_list(), None);
        assert_eq!(Fields::new(&[0.5]).flag(), None);
        assert_eq!(Fields::new(&[1.0, 2.0]).list().map(|_| ()), Some(()));
        let mut left = Fields::new(&[1.0, 2.0]);
        left.num();
        assert_eq!(left.end(()), None);
    }
}
