//! A PID whose gains follow a time schedule: the controller behind a teaching signal
//! (`schedule:TS.csv`), one gain triple per time segment.

use std::path::Path;

use super::{Controller, Gains, PidChain};
use crate::fuzzy::format::{FormatError, read_text};

/// A PID whose gains follow a time schedule: segment `k` covers `[k·T, (k+1)·T)`.
#[derive(Debug, Clone)]
pub struct ScheduledPid {
    pub segments: Vec<Gains>,
    pub segment: f64,
    chain: PidChain,
    u_max: f64,
    gains: Gains,
}

impl ScheduledPid {
    pub fn new(segments: Vec<Gains>, segment: f64, ts: f64, u_max: f64) -> Self {
        let first = segments.first().copied().unwrap_or(Gains { kp: 0.0, kd: 0.0, ki: 0.0 });
        ScheduledPid { segments, segment, chain: PidChain::new(ts), u_max, gains: first }
    }
}

impl Controller for ScheduledPid {
    fn control(&mut self, t: f64, y: &[f64], u: &mut [f64]) {
        self.chain.update(-y[0]);
        let k = ((t / self.segment + 1e-9).floor() as usize).min(self.segments.len().saturating_sub(1));
        self.gains = self.segments[k];
        let c = &self.chain;
        let raw = self.gains.kp * c.e + self.gains.kd * c.de + self.gains.ki * c.ie;
        u[0] = if raw.is_nan() { 0.0 } else { raw.clamp(-self.u_max, self.u_max) };
    }

    fn reset(&mut self) {
        self.chain.reset();
        self.gains = self.segments.first().copied().unwrap_or(Gains { kp: 0.0, kd: 0.0, ki: 0.0 });
    }

    fn signal_names(&self) -> Vec<String> {
        ["kp", "kd", "ki", "e", "de", "ie"].map(String::from).to_vec()
    }

    fn signals(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend([self.gains.kp, self.gains.kd, self.gains.ki, self.chain.e, self.chain.de, self.chain.ie]);
    }

    fn kd_and_de(&self) -> Option<(f64, f64)> {
        Some((self.gains.kd, self.chain.de))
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
