//! A PID whose gains follow a time schedule: the controller behind a teaching signal
//! (`schedule:TS.csv`), one gain triple per time segment.

use std::path::Path;

use super::{GainSchedule, Gains, PidController};
use crate::fuzzy::format::{FormatError, read_text};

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

/// Reads the schedule a teaching signal records in its `# schedule:` and `# segment_s:` lines.
pub fn read_schedule(path: &Path) -> Result<(Vec<Gains>, f64), FormatError> {
    let text = read_text(path)?;
    let meta = |key: &str| {
        text.lines().take_while(|l| l.starts_with('#')).find_map(|l| {
            l.trim_start_matches('#')
                .trim()
                .strip_prefix(key)
                .and_then(|r| r.strip_prefix(':'))
                .map(|v| v.trim().to_string())
        })
    };
    let missing = || {
        FormatError::whole(format!(
            "{}: no `schedule` and `segment_s` metadata (not written by `qfi sco teach`)",
            path.display()
        ))
    };
    let segments: Vec<Gains> = serde_json::from_str(&meta("schedule").ok_or_else(missing)?).map_err(|_| missing())?;
    let segment: f64 = meta("segment_s")
        .and_then(|v| v.parse().ok())
        .filter(|v: &f64| v.is_finite() && *v > 0.0)
        .ok_or_else(missing)?;
    if segments.is_empty() || !segments.iter().all(|g| [g.kp, g.kd, g.ki].iter().all(|v| v.is_finite())) {
        return Err(missing());
    }
    Ok((segments, segment))
}
