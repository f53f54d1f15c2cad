//! The teaching signal (DESIGN §6.1): the samples `(t, e, ė, ∫e) → (kp, kd, ki)` of a PID whose
//! gains a schedule set, with `key: value` metadata — what the KB chain learns from. One type
//! for every source: built from a run's trace ([`samples_of`]: the simulator, the arm's joints,
//! a robot session), written as CSV with `# key: value` header lines, read back in one read of
//! each file together with the FNV-1a hash of its bytes (its identity in a KB's provenance),
//! and carrying the gain schedule it was made with ([`TeachingSignal::schedule`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::schedule::{TeachSchedule, teach_schedule_in};
use super::{DocError, DocProblem};
use crate::fuzzy::format::dataset::parse_dataset;
use crate::fuzzy::format::read_text;
use crate::fuzzy::op::fmt_scalar;
use crate::hash::Fnv1a64;

/// Samples `(t, e, ė, ∫e) → (kp, kd, ki)`, with `key: value` metadata.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TeachingSignal {
    pub rows: Vec<[f64; 7]>,
    pub meta: Vec<(String, String)>,
}

/// The columns of a teaching-signal CSV.
pub const SIGNAL_COLUMNS: [&str; 7] = ["t", "e", "de", "ie", "kp", "kd", "ki"];

/// The teaching-signal samples of a run's trace: the seven `columns` (named as the trace names
/// them: `e`, … for one PID, `e3`, … for joint 3) of every control sample. A run that did not
/// fail ends with a row that repeats the final state without a new sample; it is left out.
/// An error names the first column the trace does not have.
pub fn samples_of(
    trace_columns: &[String],
    trace_rows: &[Vec<f64>],
    columns: [&str; 7],
    failed: bool,
) -> Result<Vec<[f64; 7]>, MissingColumn> {
    let mut idx = [0usize; 7];
    for (k, name) in columns.iter().enumerate() {
        idx[k] = trace_columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| MissingColumn { column: name.to_string(), have: trace_columns.join(",") })?;
    }
    let n = trace_rows.len().saturating_sub(usize::from(!failed));
    Ok(trace_rows[..n].iter().map(|r| idx.map(|i| r[i])).collect())
}

/// A column a teaching signal reads that a run's trace does not have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the run's trace has no column `{column}` (it has {have})")]
pub struct MissingColumn {
    pub column: String,
    /// The trace's columns, comma-separated.
    pub have: String,
}

/// Reads the schedule a teaching signal records (one read of the file): a state schedule in its
/// `# state_schedule:` line, else a time schedule in its `# schedule:` and `# segment_s:` lines.
/// With it, the PID core the signal was recorded under (its `# pid:` line, DESIGN §4.2; the
/// default core without one).
pub fn read_teach_schedule(path: &Path) -> Result<(TeachSchedule, crate::pid_core::PidCore), DocError> {
    let text = read_text(path)?;
    let meta = header_meta(&text);
    Ok((teach_schedule_in(&meta, path)?, core_in_meta(&meta, path)?))
}

/// The key of a teaching signal's line that records the PID core it was recorded under.
pub const CORE_KEY: &str = "pid";

/// The PID core a teaching signal's `# pid: tf=…,anti_windup=…` line states (the default core
/// without one).
pub fn core_in_meta(meta: &[(String, String)], path: &Path) -> Result<crate::pid_core::PidCore, DocError> {
    match meta.iter().find(|(k, _)| k == CORE_KEY) {
        None => Ok(crate::pid_core::PidCore::default()),
        Some((_, v)) => crate::pid_core::PidCore::from_items(v.split(',').filter(|i| !i.trim().is_empty()))
            .map_err(|e| DocError::whole(crate::fuzzy::format::FormatProblem::PidCore(e)).in_file(path)),
    }
}

/// FNV-1a (64-bit) of bytes, as hex: a teaching signal's identity in a KB's provenance.
pub fn fnv1a64(bytes: &[u8]) -> String {
    let mut h = Fnv1a64::default();
    h.write(bytes);
    h.hex()
}

/// The `# key: value` lines at the top of a teaching signal's text.
pub fn header_meta(text: &str) -> Vec<(String, String)> {
    text.lines()
        .take_while(|l| l.starts_with('#'))
        .filter_map(|l| {
            l.trim_start_matches('#').split_once(':').map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        })
        .collect()
}

impl TeachingSignal {
    /// CSV: `# key: value` header comments, then `t,e,de,ie,kp,kd,ki` rows.
    pub fn to_csv(&self) -> String {
        let mut s = String::new();
        for (k, v) in &self.meta {
            let _ = writeln!(s, "# {k}: {v}");
        }
        s.push_str(&SIGNAL_COLUMNS.join(","));
        s.push('\n');
        for r in &self.rows {
            let fields: Vec<String> = r.iter().map(|v| fmt_scalar(*v)).collect();
            s.push_str(&fields.join(","));
            s.push('\n');
        }
        s
    }

    /// Parses a TS's text (CSV, or `.fld` when `path` does not end in `.csv`; `path` names it
    /// in errors): every column present, every value finite, at least `min_rows` rows.
    pub fn parse(text: &str, path: &Path, min_rows: usize) -> Result<Self, DocError> {
        let ds = parse_dataset(text, path)?;
        let mut idx = [0usize; 7];
        for (k, name) in SIGNAL_COLUMNS.iter().enumerate() {
            idx[k] = ds.columns.iter().position(|c| c == name).ok_or_else(|| {
                DocError::at(1, DocProblem::SignalColumn { missing: name, columns: &SIGNAL_COLUMNS }).in_file(path)
            })?;
        }
        let mut rows = Vec::with_capacity(ds.rows.len());
        for (r, row) in ds.rows.iter().enumerate() {
            let v = idx.map(|i| row[i]);
            if let Some(bad) = v.iter().position(|x| !x.is_finite()) {
                let problem = DocProblem::SignalNotFinite { row: r + 1, column: SIGNAL_COLUMNS[bad], value: v[bad] };
                return Err(DocError::whole(problem).in_file(path));
            }
            rows.push(v);
        }
        if rows.len() < min_rows {
            return Err(DocError::whole(DocProblem::TsShort { rows: rows.len(), needs: min_rows }).in_file(path));
        }
        Ok(TeachingSignal { rows, meta: header_meta(text) })
    }

    /// Reads a TS file (ours, or measured elsewhere with the same columns); see
    /// [`TeachingSignal::parse`].
    pub fn read(path: &Path, min_rows: usize) -> Result<Self, DocError> {
        Ok(TeachingSignal::read_all(&[path.to_path_buf()], min_rows)?.0)
    }

    /// Reads one TS or several merged (each file once): the rows of all in order, the first's
    /// metadata (with `merged_from` naming every file when there are several), and the FNV-1a
    /// hash of the files' bytes one after another. With several files each needs one row,
    /// with one `min_rows`.
    pub fn read_all(paths: &[PathBuf], min_rows: usize) -> Result<(Self, String), DocError> {
        let mut signal = TeachingSignal::default();
        let mut hash = Fnv1a64::default();
        let mut first_core = None;
        for (k, path) in paths.iter().enumerate() {
            let text = crate::fuzzy::format::read_text_capped(path, crate::limits::MAX_DATA_BYTES)?;
            hash.write(text.as_bytes());
            let part = TeachingSignal::parse(&text, path, if paths.len() == 1 { min_rows } else { 1 })?;
            // Signals recorded under different PID cores are not one signal.
            let core = core_in_meta(&part.meta, path)?;
            match first_core {
                None => first_core = Some(core),
                Some(first) if first != core => {
                    let problem = DocProblem::SignalCores { first: first.to_string(), this: core.to_string() };
                    return Err(DocError::whole(problem).in_file(path));
                }
                Some(_) => {}
            }
            signal.rows.extend(part.rows);
            if k == 0 {
                signal.meta = part.meta;
            }
        }
        if paths.len() > 1 {
            signal.meta.push((
                "merged_from".into(),
                paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" "),
            ));
        }
        Ok((signal, hash.hex()))
    }

    /// The gain schedule the signal was made with (its `state_schedule`, or its `schedule` and
    /// `segment_s` metadata); `origin` names it in errors.
    pub fn schedule(&self, origin: &Path) -> Result<TeachSchedule, DocError> {
        teach_schedule_in(&self.meta, origin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Gains;

    fn signal(schedule: &[Gains]) -> TeachingSignal {
        TeachingSignal {
            rows: (0..12).map(|k| [k as f64 * 0.005, 0.1, -0.2, 0.01, 10.0 + k as f64, 2.0, 0.5]).collect(),
            meta: vec![
                ("situation".into(), "S1".into()),
                ("segment_s".into(), "0.5".into()),
                ("schedule".into(), serde_json::to_string(schedule).unwrap()),
            ],
        }
    }

    #[test]
    fn a_signal_carries_its_schedule_through_its_csv() {
        let gains = [Gains { kp: 70.0, kd: 7.0, ki: 0.5 }, Gains { kp: 90.0, kd: 9.0, ki: 1.0 }];
        let signal = signal(&gains);
        let back = TeachingSignal::parse(&signal.to_csv(), Path::new("ts.csv"), 10).unwrap();
        assert_eq!(back, signal);
        match back.schedule(Path::new("ts.csv")).unwrap() {
            TeachSchedule::Time { segments, segment } => assert_eq!((segments, segment), (gains.to_vec(), 0.5)),
            other => panic!("expected a time schedule, found {other:?}"),
        }
        let bare = TeachingSignal { meta: Vec::new(), ..signal };
        assert!(bare.schedule(Path::new("ts.csv")).unwrap_err().to_string().contains("no `schedule`"));
    }

    #[test]
    fn merged_files_are_read_once_and_hashed_as_one_stream() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
        let (ta, tb) = (signal(&[Gains { kp: 1.0, kd: 2.0, ki: 3.0 }]).to_csv(), signal(&[]).to_csv());
        std::fs::write(&a, &ta).unwrap();
        std::fs::write(&b, &tb).unwrap();
        let (signal, hash) = TeachingSignal::read_all(&[a.clone(), b.clone()], 10).unwrap();
        assert_eq!(hash, fnv1a64(format!("{ta}{tb}").as_bytes()));
        assert_eq!(signal.rows.len(), 24);
        assert_eq!(signal.meta.last().unwrap().0, "merged_from");
        let (one, one_hash) = TeachingSignal::read_all(std::slice::from_ref(&a), 10).unwrap();
        assert_eq!((one_hash, one.rows.len()), (fnv1a64(ta.as_bytes()), 12));
    }

    #[test]
    fn samples_skip_the_final_repeat_row_of_a_run_that_did_not_fail() {
        let columns: Vec<String> = ["t", "x", "e", "de", "ie", "kp", "kd", "ki"].map(String::from).to_vec();
        let rows: Vec<Vec<f64>> = (0..3).map(|k| (0..8).map(|c| (10 * k + c) as f64).collect()).collect();
        let kept = samples_of(&columns, &rows, SIGNAL_COLUMNS, false).unwrap();
        assert_eq!(kept, vec![[0.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], [10.0, 12.0, 13.0, 14.0, 15.0, 16.0, 17.0]]);
        assert_eq!(samples_of(&columns, &rows, SIGNAL_COLUMNS, true).unwrap().len(), 3);
        let missing = samples_of(&columns, &rows, ["t", "e1", "de", "ie", "kp", "kd", "ki"], false).unwrap_err();
        assert_eq!(missing.column, "e1");
        assert_eq!(missing.to_string(), "the run's trace has no column `e1` (it has t,x,e,de,ie,kp,kd,ki)");
    }
}
