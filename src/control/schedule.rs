//! The PIDs behind teaching signals (`schedule:TS.csv`): gains that follow a time schedule
//! (the paper's step-coded K(t), one gain triple per time segment), or a state schedule (gains
//! as a function of |e| and |ė|, interpolated between nodes), so that a teaching signal can
//! carry state and a KB learn more than an average.

use std::path::Path;

use super::{DocError, DocProblem};
use super::{GainSchedule, Gains, PidController};

/// Gains that follow a time schedule: segment `k` covers `[k·T, (k+1)·T)`. It records the
/// `(e, ė, ∫e)` it saw as the signals `e, de, ie`, so a run of it is a teaching signal.
#[derive(Debug, Clone)]
pub struct TimeSchedule {
    pub segments: Vec<Gains>,
    pub segment: f64,
    seen: [f64; 3],
}

/// The PID behind a teaching signal.
pub type ScheduledPid = PidController<TimeSchedule>;

impl TimeSchedule {
    pub fn new(segments: Vec<Gains>, segment: f64) -> Self {
        TimeSchedule { segments, segment, seen: [0.0; 3] }
    }
}

impl GainSchedule for TimeSchedule {
    #[inline]
    fn gains(&mut self, t: f64, e: f64, de: f64, ie: f64) -> Gains {
        self.seen = [e, de, ie];
        let k = ((t / self.segment + 1e-9).floor() as usize).min(self.segments.len().saturating_sub(1));
        self.segments.get(k).copied().unwrap_or(Gains { kp: 0.0, kd: 0.0, ki: 0.0 })
    }

    fn reset(&mut self) {
        self.seen = [0.0; 3];
    }

    fn signal_names(&self) -> Vec<String> {
        ["e", "de", "ie"].map(String::from).to_vec()
    }

    fn signals(&self, out: &mut Vec<f64>) {
        out.extend(self.seen);
    }
}

/// Gains as a function of the state: a grid of nodes over |e| (rad) and |ė| (rad/s), one gain
/// triple per node, bilinear interpolation between them and the edge values beyond. Like
/// [`TimeSchedule`] it records the `(e, ė, ∫e)` it saw.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateSchedule {
    /// Increasing |e| nodes (at least two).
    pub e: Vec<f64>,
    /// Increasing |ė| nodes (at least two).
    pub de: Vec<f64>,
    /// Row-major over (e, de): `gains[i * de.len() + j]` at `(e[i], de[j])`.
    pub gains: Vec<Gains>,
    #[serde(skip)]
    seen: [f64; 3],
}

/// Where `x` falls among increasing `nodes`: the cell index and the weight of its upper node
/// (clamped at both ends).
#[inline]
fn locate(nodes: &[f64], x: f64) -> (usize, f64) {
    let n = nodes.len();
    if x <= nodes[0] {
        return (0, 0.0);
    }
    if x >= nodes[n - 1] {
        return (n - 2, 1.0);
    }
    let mut k = 0;
    while x > nodes[k + 1] {
        k += 1;
    }
    (k, (x - nodes[k]) / (nodes[k + 1] - nodes[k]))
}

impl StateSchedule {
    /// Checks the nodes (finite, strictly increasing, at least two each) and the gain count.
    pub fn new(e: Vec<f64>, de: Vec<f64>, gains: Vec<Gains>) -> Result<Self, super::ControllerError> {
        use super::ControllerError;
        for (name, v) in [("e", &e), ("de", &de)] {
            if v.len() < 2 || !v.iter().all(|x| x.is_finite()) || v.windows(2).any(|w| w[1] <= w[0]) {
                return Err(ControllerError::Nodes(name));
            }
        }
        if gains.len() != e.len() * de.len() {
            return Err(ControllerError::GainCount { found: gains.len(), e: e.len(), de: de.len() });
        }
        if !gains.iter().all(|g| [g.kp, g.kd, g.ki].iter().all(|v| v.is_finite())) {
            return Err(ControllerError::GainsNotFinite);
        }
        Ok(StateSchedule { e, de, gains, seen: [0.0; 3] })
    }

    /// The interpolated gains at `(|e|, |ė|)`.
    #[inline]
    pub fn at(&self, e: f64, de: f64) -> Gains {
        let (i, a) = locate(&self.e, e.abs());
        let (j, b) = locate(&self.de, de.abs());
        let m = self.de.len();
        let g = |ii: usize, jj: usize| self.gains[ii * m + jj];
        let (g00, g01, g10, g11) = (g(i, j), g(i, j + 1), g(i + 1, j), g(i + 1, j + 1));
        let mix = |f: fn(&Gains) -> f64| {
            (1.0 - a) * ((1.0 - b) * f(&g00) + b * f(&g01)) + a * ((1.0 - b) * f(&g10) + b * f(&g11))
        };
        Gains { kp: mix(|g| g.kp), kd: mix(|g| g.kd), ki: mix(|g| g.ki) }
    }
}

impl GainSchedule for StateSchedule {
    #[inline]
    fn gains(&mut self, _t: f64, e: f64, de: f64, ie: f64) -> Gains {
        self.seen = [e, de, ie];
        self.at(e, de)
    }

    fn reset(&mut self) {
        self.seen = [0.0; 3];
    }

    fn signal_names(&self) -> Vec<String> {
        ["e", "de", "ie"].map(String::from).to_vec()
    }

    fn signals(&self, out: &mut Vec<f64>) {
        out.extend(self.seen);
    }
}

/// The schedule a teaching signal was made with.
#[derive(Debug, Clone, PartialEq)]
pub enum TeachSchedule {
    /// `# schedule:` and `# segment_s:`.
    Time { segments: Vec<Gains>, segment: f64 },
    /// `# state_schedule:`.
    State(StateSchedule),
}

/// The schedule in a teaching signal's `key: value` metadata; `origin` names the signal in
/// errors.
pub fn teach_schedule_in(meta: &[(String, String)], origin: &Path) -> Result<TeachSchedule, DocError> {
    let meta = |key: &str| meta.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone());
    let bad = |p: DocProblem| DocError::whole(p).in_file(origin);
    if let Some(json) = meta("state_schedule") {
        let s: StateSchedule = serde_json::from_str(&json).map_err(|e| bad(DocProblem::StateSchedule(e.into())))?;
        // The same checks as a schedule built in code.
        return StateSchedule::new(s.e, s.de, s.gains).map(TeachSchedule::State).map_err(|e| bad(e.into()));
    }
    let missing = || bad(DocProblem::NoSchedule);
    let segments: Vec<Gains> = serde_json::from_str(&meta("schedule").ok_or_else(missing)?).map_err(|_| missing())?;
    let segment: f64 = meta("segment_s")
        .and_then(|v| v.parse().ok())
        .filter(|v: &f64| v.is_finite() && *v > 0.0)
        .ok_or_else(missing)?;
    if segments.is_empty() || !segments.iter().all(|g| [g.kp, g.kd, g.ki].iter().all(|v| v.is_finite())) {
        return Err(missing());
    }
    Ok(TeachSchedule::Time { segments, segment })
}
