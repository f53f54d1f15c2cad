//! The manipulator's controllers (paper §6; DESIGN §10): one PID per joint whose gains come
//! from fixed values, from the joint's own fuzzy controller, or from a QFI gate that fuses the
//! gains of FC i, i+1, …, i+k−1 (indices wrap; k = 3 in the paper) for link i.
//!
//! Files:
//! - `qfi-arm-gains` — per-joint fixed gains (the GA-PID baseline);
//! - `qfi-arm-fc` — the seven KBs, each a native KB document, in joint order;
//! - `qfi-arm-qfi` — one gate config per link, and how many neighbours each fuses.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::pid::{ErrorSignals, GainSchedule, Gains, JointLoop, PidCore};
use super::{Controller, ControllerError, DocError, DocProblem, FuzzyGains};
use crate::fuzzy::Engine;
use crate::fuzzy::format::json::KbDocument;
use crate::fuzzy::format::json::check_header;
use crate::fuzzy::format::{FormatError, FormatProblem, read_text};
use crate::gate::{Gate, GateConfig};

pub const GAINS_FORMAT: &str = "qfi-arm-gains";
pub const FC_FORMAT: &str = "qfi-arm-fc";
pub const QFI_FORMAT: &str = "qfi-arm-qfi";

/// A JSON file as a value.
fn read_json(path: &Path) -> Result<Value, FormatError> {
    let text = read_text(path)?;
    serde_json::from_str(&text).map_err(|e| FormatError::at(e.line(), FormatProblem::Json(e.into())).in_file(path))
}

/// Reads a JSON file and checks its `format` and `version` (1).
fn read_doc(path: &Path, format: &'static str) -> Result<Value, FormatError> {
    let v = read_json(path)?;
    check_header(&v, format, 1).map_err(|p| FormatError::whole(p).in_file(path))?;
    Ok(v)
}

/// The per-joint gains file.
pub fn gains_to_string(gains: &[Gains], core: &PidCore, provenance: Value) -> String {
    serde_json::to_string_pretty(&gains_document(gains, core, provenance)).unwrap_or_default() + "\n"
}

/// The `qfi-arm-gains` document of per-joint gains, with their PID core when it is not the
/// default (`pid`, DESIGN §4.2).
pub fn gains_document(gains: &[Gains], core: &PidCore, provenance: Value) -> Value {
    let mut doc = json!({ "format": GAINS_FORMAT, "version": 1, "joints": gains, "provenance": provenance });
    with_core(&mut doc, core);
    doc
}

/// Puts `core` into `doc` as its `pid` when it is not the default.
fn with_core(doc: &mut Value, core: &PidCore) {
    if let (false, Some(o)) = (core.is_default(), doc.as_object_mut()) {
        o.insert("pid".into(), serde_json::to_value(core).unwrap_or_default());
    }
}

/// The keys a document of the arm's may hold at its top: `keys`, and `format`, `version`,
/// `provenance` and `pid`; any other is refused by name.
fn known_keys(v: &Value, keys: &[&str], path: &Path) -> Result<(), DocError> {
    let Some(o) = v.as_object() else { return Ok(()) };
    for k in o.keys() {
        if !keys.contains(&k.as_str()) && !["format", "version", "provenance", "pid"].contains(&k.as_str()) {
            let expected = format!("{}, format, version, provenance or pid", keys.join(", "));
            return Err(DocError::whole(DocProblem::UnknownKey { key: k.clone(), expected }).in_file(path));
        }
    }
    Ok(())
}

/// The PID core a document of the arm's states (`pid`; the default core without one).
fn core_in(v: &Value, path: &Path) -> Result<PidCore, DocError> {
    match v.get("pid") {
        None => Ok(PidCore::default()),
        Some(p) => serde_json::from_value(p.clone()).map_err(|e| {
            DocError::whole(FormatProblem::ShapeOf { expected: "pid: the PID core's settings", cause: e.into() })
                .in_file(path)
        }),
    }
}

pub fn read_gains(path: &Path) -> Result<(Vec<Gains>, PidCore), DocError> {
    let v = read_doc(path, GAINS_FORMAT)?;
    known_keys(&v, &["joints"], path)?;
    Ok((gains_from_doc(&v, path)?, core_in(&v, path)?))
}

/// The per-joint gains in `text` (of `path`) and their PID core when it is a `qfi-arm-gains`
/// file (`None` for any other text, which a gains reader for one loop then reads).
pub fn joint_gains_in(text: &str, path: &Path) -> Result<Option<(Vec<Gains>, PidCore)>, DocError> {
    let Ok(v) = serde_json::from_str::<Value>(text) else { return Ok(None) };
    if v.get("format").and_then(Value::as_str) != Some(GAINS_FORMAT) {
        return Ok(None);
    }
    check_header(&v, GAINS_FORMAT, 1).map_err(|p| DocError::whole(p).in_file(path))?;
    known_keys(&v, &["joints"], path)?;
    Ok(Some((gains_from_doc(&v, path)?, core_in(&v, path)?)))
}

/// The joints of a gains document already read (and its format checked).
fn gains_from_doc(v: &Value, path: &Path) -> Result<Vec<Gains>, DocError> {
    let gains: Vec<Gains> = serde_json::from_value(v.get("joints").cloned().unwrap_or(Value::Null))
        .map_err(|e| DocError::whole(DocProblem::JointGains(e.into())).in_file(path))?;
    if let Some(i) = gains.iter().position(|g| ![g.kp, g.kd, g.ki].iter().all(|v| v.is_finite())) {
        return Err(DocError::whole(DocProblem::NonFiniteJoint(i)).in_file(path));
    }
    Ok(gains)
}

/// The seven-KB file: `{"format": "qfi-arm-fc", "version": 1, "joints": [KB document, …],
/// "provenance": {…}}`, and `"pid"` when the joints' PID core is not the default.
pub fn fc_to_string(docs: &[KbDocument], core: &PidCore, provenance: Value) -> String {
    let joints: Vec<Value> = docs
        .iter()
        .map(|d| serde_json::from_str(&crate::fuzzy::format::json::to_string(d)).unwrap_or(Value::Null))
        .collect();
    let mut doc = json!({ "format": FC_FORMAT, "version": 1, "joints": joints, "provenance": provenance });
    with_core(&mut doc, core);
    serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n"
}

/// The KBs of a seven-KB file, each checked as a fuzzy PID, and the joints' PID core (the
/// file's `pid`; the joints' KB documents state none of their own).
pub fn read_fc(path: &Path) -> Result<(Vec<Engine>, PidCore), DocError> {
    let v = read_doc(path, FC_FORMAT)?;
    known_keys(&v, &["joints"], path)?;
    let core = core_in(&v, path)?;
    let bad = |p: DocProblem| DocError::whole(p).in_file(path);
    let Some(joints) = v.get("joints").and_then(Value::as_array) else {
        return Err(bad(DocProblem::NoKbArray));
    };
    if joints.is_empty() {
        return Err(bad(DocProblem::NoKb));
    }
    joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let in_joint = |p: DocProblem| bad(DocProblem::Joint { joint: i, problem: Box::new(p) });
            let doc = crate::fuzzy::format::json::parse(&j.to_string()).map_err(|e| in_joint((*e.problem).into()))?;
            FuzzyGains::new(&doc.engine).map_err(|e| in_joint(e.into()))?;
            if doc.pid.is_some() {
                return Err(in_joint(DocProblem::JointCore));
            }
            Ok(doc.engine)
        })
        .collect::<Result<Vec<_>, _>>()
        .map(|kbs| (kbs, core))
}

/// The QFI over neighbouring links: link i fuses FCs `i, i+1, …, i+neighbours−1` (mod n).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManipulatorQfiConfig {
    pub neighbours: usize,
    /// One gate config per link (none of which states a PID core: the arm's is `pid`).
    pub links: Vec<GateConfig>,
    /// The PID core of every joint under this QFI (DESIGN §4.2); absent: the FC file's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pid: Option<PidCore>,
}

impl ManipulatorQfiConfig {
    /// FC indices link `i` of `n` fuses.
    pub fn fused(&self, i: usize, n: usize) -> impl Iterator<Item = usize> {
        (0..self.neighbours).map(move |k| (i + k) % n)
    }

    /// Every link with `base`'s options; link i normalises each gain by the union of its fused
    /// FCs' output ranges and scales it by `multiplier × the top of FC i's own range`.
    pub fn neighbours(kbs: &[&Engine], base: &GateConfig, multiplier: [f64; 3]) -> ManipulatorQfiConfig {
        let n = kbs.len();
        let k = 3.min(n);
        let links = (0..n)
            .map(|i| {
                let group: Vec<&Engine> = (0..k).map(|j| kbs[(i + j) % n]).collect();
                let own = super::qfi::output_ranges(&[kbs[i]]);
                let mut c = base.clone();
                c.ranges = super::qfi::output_ranges(&group);
                c.q = std::array::from_fn(|g| multiplier[g] * own[g].1);
                c
            })
            .collect();
        ManipulatorQfiConfig { neighbours: k, links, pid: None }
    }

    /// Checks the config against `joints` FCs sampled every `ts`.
    pub fn check(&self, joints: usize, ts: f64) -> Result<(), ControllerError> {
        if self.links.len() != joints {
            return Err(ControllerError::Links { joints, found: self.links.len() });
        }
        if self.neighbours == 0 || self.neighbours > joints {
            return Err(ControllerError::Neighbours { joints, found: self.neighbours });
        }
        for (link, c) in self.links.iter().enumerate() {
            c.check(self.neighbours, ts).map_err(|source| ControllerError::Link { link, source })?;
            if c.pid.is_some() {
                return Err(ControllerError::LinkCore(link));
            }
        }
        Ok(())
    }

    pub fn to_file(&self, provenance: Value) -> String {
        let mut doc = json!({
            "format": QFI_FORMAT, "version": 1, "neighbours": self.neighbours, "links": self.links,
            "provenance": provenance,
        });
        if let Some(core) = &self.pid {
            with_core(&mut doc, core);
        }
        serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n"
    }

    pub fn read(path: &Path) -> Result<ManipulatorQfiConfig, FormatError> {
        let mut v = read_doc(path, QFI_FORMAT)?;
        if let Some(o) = v.as_object_mut() {
            for k in ["format", "version", "provenance"] {
                o.remove(k);
            }
        }
        serde_json::from_value(v).map_err(|e| {
            let expected = "{\"neighbours\": K, \"links\": [gate config, …], \"pid\": {…} (optional)}";
            FormatError::whole(FormatProblem::ShapeOf { expected, cause: e.into() }).in_file(path)
        })
    }
}

/// The QFI manipulator controller: every joint's FC on its own `(e, ė, ∫e)`, then link i's
/// gains from the gate over its neighbours' gains.
pub struct ManipulatorQfi<'e> {
    fcs: Vec<FuzzyGains<'e>>,
    gates: Vec<Gate>,
    groups: Vec<Vec<usize>>,
    errors: Vec<ErrorSignals>,
    targets: Vec<f64>,
    limits: Vec<f64>,
    per_fc: Vec<[f64; 3]>,
    fused_in: Vec<[f64; 3]>,
    gains: Vec<Gains>,
}

impl<'e> ManipulatorQfi<'e> {
    pub fn new(kbs: &[&'e Engine], config: &ManipulatorQfiConfig, lp: &JointLoop) -> Result<Self, ControllerError> {
        let n = kbs.len();
        let ts = lp.ts;
        config.check(n, ts)?;
        if lp.targets.len() != n || lp.limits.len() != n {
            return Err(ControllerError::Chain { kbs: n, joints: lp.targets.len() });
        }
        let fcs = kbs.iter().map(|kb| FuzzyGains::new(kb)).collect::<Result<Vec<_>, _>>()?;
        Ok(ManipulatorQfi {
            fcs,
            gates: config.links.iter().map(|c| Gate::new(c.clone(), config.neighbours, ts)).collect(),
            groups: (0..n).map(|i| config.fused(i, n).collect()).collect(),
            errors: vec![lp.chain(); n],
            targets: lp.targets.clone(),
            limits: lp.limits.clone(),
            per_fc: vec![[0.0; 3]; n],
            fused_in: vec![[0.0; 3]; config.neighbours],
            gains: vec![Gains { kp: 0.0, kd: 0.0, ki: 0.0 }; n],
        })
    }
}

impl Controller for ManipulatorQfi<'_> {
    // Joint i's chain, FC, gate, target and limit are indexed together.
    #[allow(clippy::needless_range_loop)]
    fn control(&mut self, t: f64, y: &[f64], u: &mut [f64]) {
        for i in 0..self.fcs.len() {
            let c = &mut self.errors[i];
            c.update_measured(self.targets[i], y[i]);
            let g = self.fcs[i].gains(t, c.e, c.de, c.ie);
            self.per_fc[i] = [g.kp, g.kd, g.ki];
        }
        for i in 0..self.fcs.len() {
            for (slot, &j) in self.fused_in.iter_mut().zip(&self.groups[i]) {
                *slot = self.per_fc[j];
            }
            let [kp, kd, ki] = self.gates[i].fuse(&self.fused_in);
            self.gains[i] = Gains { kp, kd, ki };
            u[i] = self.errors[i].command(self.gains[i], self.limits[i]);
        }
    }

    fn reset(&mut self) {
        self.errors.iter_mut().for_each(ErrorSignals::reset);
        self.fcs.iter_mut().for_each(|f| f.reset());
        self.gates.iter_mut().for_each(Gate::reset);
        self.gains.iter_mut().for_each(|g| *g = Gains { kp: 0.0, kd: 0.0, ki: 0.0 });
    }

    fn signal_names(&self) -> Vec<String> {
        super::pid::joint_signal_names(self.fcs.len())
    }

    fn signals(&self, out: &mut Vec<f64>) {
        out.clear();
        for (c, g) in self.errors.iter().zip(&self.gains) {
            out.extend([c.e, c.de, c.ie, g.kp, g.kd, g.ki]);
        }
    }

    fn probe(&self, p: &mut crate::control::SampleProbe) {
        self.fcs.iter().for_each(|fc| crate::control::GainSchedule::probe(fc, p));
        for g in &self.gates {
            let (qubits, at_bound) = g.last_qubits();
            p.qubits += qubits;
            p.qubits_at_bound += at_bound;
        }
    }
}
