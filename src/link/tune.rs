//! Remote optimisation (paper §2 E, §5 L; Figs. 17–18): a GA whose every candidate is judged
//! on the robot, over a number of control cycles while the robot keeps running, or per episode
//! (a `RESET` with a fixed seed before each candidate, so that every candidate meets the same
//! world and a run is reproducible).
//!
//! What the GA varies: for `kb`, the rule consequents of a KB (GA2 of the SCO chain: the
//! constant of each Takagi–Sugeno rule, or the output term each rule concludes for KBs with
//! shared terms); for `qfi-scale`, the QFI gate's scaling factors `Q_kp, Q_kd, Q_ki`; for
//! `teach`, a step-coded PID gain schedule K(t) (as `sco teach` finds on the model), so that
//! the teaching signal comes from the control object itself.
//!
//! Every evaluated candidate is appended to an evaluation log (one JSON line, flushed and synced
//! before the next candidate starts); a resumed run reads it back and asks the robot only about
//! candidates it has not judged yet, so a run killed at any point loses at most the candidate
//! in flight, and with per-episode evaluation ends exactly as an uninterrupted run would.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use serde_json::json;

use super::host::{Host, LinkError, SessionEnd, SessionMetrics};
use super::transport::Transport;
use crate::control::{
    Controller, ControllerError, FuzzyGains, Gains, PidController, PidCore, QfiGains, TeachingSignal, TimeSchedule,
};
use crate::fuzzy::Engine;
use crate::fuzzy::term::Shape;
use crate::gate::GateConfig;
use crate::sco::{Criterion, Fitness, Gene};

/// Why a remote optimisation could not be set up or go on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TuneError {
    #[error("KB `{0}` has no rule consequents to optimise")]
    NoConsequents(String),
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// The evaluation log could not be read, created or appended to.
    #[error("{}: {message}", .path.display())]
    LogIo { path: PathBuf, message: String },
    #[error("{}: cannot write: {message}", .path.display())]
    LogWrite { path: PathBuf, message: String },
    #[error("{}:1: not a qfi remote evaluation log", .0.display())]
    NotALog(PathBuf),
    #[error(
        "{}: this evaluation log belongs to another optimisation (different controller, cycles, criterion or episodes); use another checkpoint directory",
        .0.display()
    )]
    OtherProblem(PathBuf),
    #[error("{}:{line}: {message}", .path.display())]
    LogLine { path: PathBuf, line: usize, message: String },
    /// The controller is not one this kind of tuning starts from.
    #[error("{kind}: expected a controller {expected}")]
    WrongController { kind: &'static str, expected: &'static str },
}

/// What a remote optimisation tunes (`--optimize`): a KB's rule consequents, the QFI gate's
/// scaling factors, or a gain schedule whose run on the robot is a teaching signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TunableKind {
    Kb,
    QfiScale,
    Teach,
}

impl TunableKind {
    pub fn as_str(self) -> &'static str {
        match self {
            TunableKind::Kb => "kb",
            TunableKind::QfiScale => "qfi-scale",
            TunableKind::Teach => "teach",
        }
    }
}

impl std::str::FromStr for TunableKind {
    type Err = crate::choice::UnknownName;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::choice::pick(
            s,
            &[("kb", TunableKind::Kb), ("qfi-scale", TunableKind::QfiScale), ("teach", TunableKind::Teach)],
        )
    }
}

/// What the GA may change.
#[derive(Debug, Clone)]
pub enum Tunable {
    /// The rule consequents of one KB.
    Kb { base: Engine, slots: Vec<Slot>, core: PidCore },
    /// The scaling factors of a QFI controller over these KBs.
    QfiScale { kbs: Vec<Engine>, config: GateConfig, core: PidCore },
    /// A gain schedule: `segments` triples `(kp, kd, ki)`, each held `segment` seconds, within
    /// `[0, max]`, starting from `start` everywhere.
    Schedule { segments: usize, segment: f64, max: [f64; 3], start: Gains, core: PidCore },
}

/// One consequent the GA sets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Slot {
    /// The value of output `output`'s Constant term `term` (one rule's own consequent).
    Constant { output: usize, term: usize },
    /// Which of its output's terms conclusion `conclusion` of rule `rule` (block `block`) names.
    Choice { block: usize, rule: usize, conclusion: usize },
}

/// A gain schedule's shape, for [`Tunable::of`] with [`TunableKind::Teach`]: `segments` gain
/// triples, each within `[0, max]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduleShape {
    pub segments: usize,
    pub max: [f64; 3],
}

impl Tunable {
    /// What `kind` tunes of the controller `spec` starts from: its KB's consequents (`kb`, an
    /// `fc:` controller), its gate's scaling factors (`qfi-scale`, a `qfi:` controller, its
    /// settings the file's or the defaults), or a step-coded schedule starting from its gains
    /// everywhere (`teach`, a `pid:` controller, shaped by `schedule`; the segment length is
    /// set once the robot's period is known: [`Tunable::set_length`]).
    pub fn of(
        kind: TunableKind,
        spec: &crate::control::ControllerSpec,
        schedule: ScheduleShape,
    ) -> Result<Tunable, TuneError> {
        use crate::control::ControllerSpec;
        let wrong = |expected| TuneError::WrongController { kind: kind.as_str(), expected };
        match (kind, spec) {
            (TunableKind::Kb, ControllerSpec::Fuzzy { kbs, core, .. }) => {
                let mut t = Tunable::kb(kbs[0].clone())?;
                if let Tunable::Kb { core: c, .. } = &mut t {
                    *c = *core;
                }
                Ok(t)
            }
            (TunableKind::QfiScale, ControllerSpec::Qfi { kbs, correlation, config, core, .. }) => {
                Ok(Tunable::QfiScale {
                    kbs: kbs.clone(),
                    config: crate::control::spec::gate_config(kbs, *correlation, config.as_ref()),
                    core: *core,
                })
            }
            (TunableKind::Teach, ControllerSpec::Pid { gains, core, .. }) => Ok(Tunable::Schedule {
                segments: schedule.segments,
                segment: 0.0,
                max: schedule.max,
                start: gains[0],
                core: *core,
            }),
            (TunableKind::Kb, _) => Err(wrong("fc:KB.json")),
            (TunableKind::QfiScale, _) => Err(wrong("qfi:KB1,KB2[…]")),
            (TunableKind::Teach, _) => Err(wrong("pid:KP,KD,KI (the start)")),
        }
    }

    /// Which kind of tuning this is.
    pub fn kind(&self) -> TunableKind {
        match self {
            Tunable::Kb { .. } => TunableKind::Kb,
            Tunable::QfiScale { .. } => TunableKind::QfiScale,
            Tunable::Schedule { .. } => TunableKind::Teach,
        }
    }

    /// A schedule's segments share `length` seconds (one candidate's run); nothing for the
    /// other kinds.
    pub fn set_length(&mut self, length: f64) {
        if let Tunable::Schedule { segments, segment, .. } = self {
            *segment = length / *segments as f64;
        }
    }

    /// The consequents of `kb` as genes: its Constant output terms when every output term is
    /// one (Takagi–Sugeno KBs as `sco train` writes them), else each rule's term choice.
    pub fn kb(kb: Engine) -> Result<Tunable, TuneError> {
        let all_constant = kb
            .outputs
            .iter()
            .all(|o| !o.terms.is_empty() && o.terms.iter().all(|t| matches!(t.shape, Shape::Constant(_))));
        let mut slots = Vec::new();
        if all_constant {
            for (j, o) in kb.outputs.iter().enumerate() {
                slots.extend((0..o.terms.len()).map(|k| Slot::Constant { output: j, term: k }));
            }
        } else {
            for (b, block) in kb.blocks.iter().enumerate() {
                for (r, rule) in block.rules.iter().enumerate() {
                    slots.extend((0..rule.consequent.len()).map(|c| Slot::Choice { block: b, rule: r, conclusion: c }));
                }
            }
        }
        if slots.is_empty() {
            return Err(TuneError::NoConsequents(kb.name.clone()));
        }
        Ok(Tunable::Kb { base: kb, slots, core: PidCore::default() })
    }

    /// The GA's genes.
    pub fn genes(&self) -> Vec<Gene> {
        match self {
            Tunable::Kb { base, slots, .. } => slots
                .iter()
                .map(|s| match *s {
                    Slot::Constant { output, .. } => {
                        // A gain: within its output's range, never below 0.
                        let o = &base.outputs[output];
                        let lo = o.min.max(0.0);
                        Gene::Real { lo, hi: o.max.max(lo) }
                    }
                    Slot::Choice { block, rule, conclusion } => {
                        let c = &base.blocks[block].rules[rule].consequent[conclusion];
                        Gene::Int { lo: 0, hi: base.outputs[c.output].terms.len() as i64 - 1 }
                    }
                })
                .collect(),
            Tunable::QfiScale { config, .. } => {
                config.ranges.map(|(_, hi)| Gene::Real { lo: 0.0, hi: 2.0 * hi.max(1e-9) }).to_vec()
            }
            Tunable::Schedule { segments, max, .. } => {
                (0..*segments).flat_map(|_| max.map(|hi| Gene::Real { lo: 0.0, hi })).collect()
            }
        }
    }

    /// The genome of the controller as given (the GA's first individual).
    pub fn initial(&self) -> Vec<f64> {
        match self {
            Tunable::Kb { base, slots, .. } => slots
                .iter()
                .map(|s| match *s {
                    Slot::Constant { output, term } => match base.outputs[output].terms[term].shape {
                        Shape::Constant(v) => v,
                        _ => 0.0,
                    },
                    Slot::Choice { block, rule, conclusion } => {
                        base.blocks[block].rules[rule].consequent[conclusion].term as f64
                    }
                })
                .collect(),
            Tunable::QfiScale { config, .. } => config.q.to_vec(),
            Tunable::Schedule { segments, start, .. } => {
                (0..*segments).flat_map(|_| [start.kp, start.kd, start.ki]).collect()
            }
        }
    }

    /// The gain schedule a genome encodes (`teach` only).
    pub fn schedule_of(&self, x: &[f64]) -> Option<Vec<Gains>> {
        let Tunable::Schedule { .. } = self else { return None };
        Some(x.chunks_exact(3).map(|g| Gains { kp: g[0], kd: g[1], ki: g[2] }).collect())
    }

    /// The KB a genome encodes (`kb` only).
    pub fn kb_of(&self, x: &[f64]) -> Option<Engine> {
        let Tunable::Kb { base, slots, .. } = self else { return None };
        let mut kb = base.clone();
        for (s, &v) in slots.iter().zip(x) {
            match *s {
                Slot::Constant { output, term } => kb.outputs[output].terms[term].shape = Shape::Constant(v),
                Slot::Choice { block, rule, conclusion } => {
                    kb.blocks[block].rules[rule].consequent[conclusion].term = v.round().max(0.0) as usize;
                }
            }
        }
        Some(kb)
    }

    /// The gate config a genome encodes (`qfi-scale` only).
    pub fn config_of(&self, x: &[f64]) -> Option<GateConfig> {
        let Tunable::QfiScale { config, .. } = self else { return None };
        let mut c = config.clone();
        c.q = [x[0], x[1], x[2]];
        Some(c)
    }

    /// Runs `f` with the controller a genome encodes.
    pub fn with_controller<R>(
        &self,
        x: &[f64],
        ts: f64,
        u_max: f64,
        f: impl FnOnce(&mut dyn Controller) -> R,
    ) -> Result<R, ControllerError> {
        match self {
            Tunable::Kb { core, .. } => {
                let kb = self.kb_of(x).unwrap_or_else(|| unreachable!());
                let mut c = PidController::with_core(FuzzyGains::new(&kb)?, ts, u_max, core);
                Ok(f(&mut c))
            }
            Tunable::QfiScale { kbs, core, .. } => {
                let refs: Vec<&Engine> = kbs.iter().collect();
                let cfg = self.config_of(x).unwrap_or_else(|| unreachable!());
                let mut c = PidController::with_core(QfiGains::new(&refs, cfg, ts)?, ts, u_max, core);
                Ok(f(&mut c))
            }
            Tunable::Schedule { segment, core, .. } => {
                let schedule = self.schedule_of(x).unwrap_or_default();
                let mut c = PidController::with_core(TimeSchedule::new(schedule, *segment), ts, u_max, core);
                Ok(f(&mut c))
            }
        }
    }

    fn describe(&self) -> String {
        match self {
            Tunable::Kb { base, slots, .. } => format!("kb {} with {} consequents", base.name, slots.len()),
            Tunable::QfiScale { kbs, config, .. } => format!(
                "qfi-scale over {} with {:?}",
                kbs.iter().map(|k| k.name.as_str()).collect::<Vec<_>>().join(","),
                serde_json::to_string(config).unwrap_or_default()
            ),
            Tunable::Schedule { segments, segment, max, start, .. } => {
                format!("teach {segments} segments of {segment} s, max {max:?}, start {start:?}")
            }
        }
    }
}

/// The evaluation log: one JSON line per judged candidate, after a header naming the problem.
pub struct EvalLog {
    path: PathBuf,
    /// `None`: kept in memory only (no checkpoint directory).
    file: Option<std::fs::File>,
    known: HashMap<Vec<u64>, f64>,
}

const LOG_FORMAT: &str = "qfi-remote-evaluations";

fn key(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

impl EvalLog {
    /// Opens (resuming) or creates the log; refuses one written for another problem. A last
    /// line cut short by a kill (no newline after it) is cut off the file: that candidate was
    /// not finished, and the next one is appended on a line of its own.
    pub fn open(path: Option<&Path>, fingerprint: &str) -> Result<EvalLog, TuneError> {
        let Some(path) = path else {
            return Ok(EvalLog { path: PathBuf::new(), file: None, known: HashMap::new() });
        };
        let io = |p: &Path| {
            let p = p.to_path_buf();
            move |e: std::io::Error| TuneError::LogIo { path: p, message: e.to_string() }
        };
        let at_line = |line: usize, message: String| TuneError::LogLine { path: path.to_path_buf(), line, message };
        let mut known = HashMap::new();
        if path.exists() {
            let bytes = crate::fsio::read_capped(path, crate::limits::MAX_LOG_BYTES, false).map_err(io(path))?;
            // What follows the last newline is a line a kill cut short (its candidate was not
            // finished): cut it off, so that the next candidate starts a line of its own.
            let complete = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
            if complete < bytes.len() {
                let f = std::fs::OpenOptions::new().write(true).open(path).map_err(io(path))?;
                f.set_len(complete as u64).map_err(io(path))?;
                f.sync_data().map_err(io(path))?;
            }
            let text = std::str::from_utf8(&bytes[..complete]).map_err(|_| TuneError::NotALog(path.to_path_buf()))?;
            let mut lines = text.lines();
            let header: serde_json::Value = lines
                .next()
                .and_then(|l| serde_json::from_str(l).ok())
                .ok_or_else(|| TuneError::NotALog(path.to_path_buf()))?;
            if header["format"] != LOG_FORMAT {
                return Err(TuneError::NotALog(path.to_path_buf()));
            }
            if header["fingerprint"] != fingerprint {
                return Err(TuneError::OtherProblem(path.to_path_buf()));
            }
            for (i, line) in lines.enumerate() {
                let v: serde_json::Value = serde_json::from_str(line).map_err(|e| at_line(i + 2, e.to_string()))?;
                let genome: Option<Vec<f64>> =
                    v["genome"].as_array().map(|a| a.iter().filter_map(|x| x.as_f64()).collect());
                match (genome, v["fitness"].as_f64()) {
                    (Some(g), Some(f)) => known.insert(key(&g), f),
                    _ => return Err(at_line(i + 2, "expected genome and fitness".into())),
                };
            }
        } else {
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir).map_err(io(dir))?;
            }
            let header = json!({"format": LOG_FORMAT, "version": 1, "fingerprint": fingerprint});
            std::fs::write(path, format!("{header}\n"))
                .map_err(|e| TuneError::LogWrite { path: path.to_path_buf(), message: e.to_string() })?;
        }
        let file = std::fs::OpenOptions::new().append(true).open(path).map_err(io(path))?;
        Ok(EvalLog { path: path.to_path_buf(), file: Some(file), known })
    }

    /// The fitness of a candidate judged before.
    pub fn get(&self, x: &[f64]) -> Option<f64> {
        self.known.get(&key(x)).copied()
    }

    /// Candidates in the log.
    pub fn len(&self) -> usize {
        self.known.len()
    }

    pub fn is_empty(&self) -> bool {
        self.known.is_empty()
    }

    /// Records a judged candidate durably.
    pub fn append(&mut self, x: &[f64], fitness: f64, details: serde_json::Value) -> Result<(), TuneError> {
        // NaN/inf are not JSON numbers: the GA sees them as +inf anyway.
        let f = if fitness.is_finite() { fitness } else { f64::MAX };
        let line = json!({"genome": x, "fitness": f, "details": details});
        let io = |e: std::io::Error| TuneError::LogIo { path: self.path.clone(), message: e.to_string() };
        if let Some(file) = self.file.as_mut() {
            file.write_all(format!("{line}\n").as_bytes()).map_err(io)?;
            file.sync_data().map_err(io)?;
        }
        self.known.insert(key(x), f);
        Ok(())
    }
}

/// How each candidate is judged.
#[derive(Debug, Clone)]
pub struct Judging {
    /// Control cycles per candidate.
    pub cycles: u64,
    pub criterion: Criterion,
    /// `Some(params)`: a `RESET` with these before every candidate; `None`: the robot keeps
    /// running from candidate to candidate (a `RESET` only after a plant failure).
    pub episode: Option<Vec<(String, String)>>,
    pub u_max: f64,
}

/// The GA problem: candidates judged on the robot.
pub struct RemoteTuning<'a, T: Transport> {
    host: Mutex<&'a mut Host<T>>,
    target: &'a Tunable,
    judging: Judging,
    genes: Vec<Gene>,
    log: Mutex<EvalLog>,
    interrupt: Arc<AtomicBool>,
    error: Mutex<Option<String>>,
    needs_reset: AtomicBool,
    /// Candidates judged on the robot in this run, and answered from the log.
    pub judged: AtomicU64,
    pub recalled: AtomicU64,
    on_eval: Mutex<Box<dyn FnMut(f64, bool) + Send + 'a>>,
    /// Names the problem in the evaluation log and the GA checkpoint alike.
    fingerprint: String,
}

impl<'a, T: Transport> RemoteTuning<'a, T> {
    pub fn new(
        host: &'a mut Host<T>,
        target: &'a Tunable,
        judging: Judging,
        log_path: Option<&Path>,
        interrupt: Arc<AtomicBool>,
        on_eval: Box<dyn FnMut(f64, bool) + Send + 'a>,
    ) -> Result<Self, TuneError> {
        let genes = target.genes();
        let fingerprint = format!(
            "remote {} robot={} period_ms={} cycles={} criterion={} episode={:?} u_max={}",
            target.describe(),
            host.info.name,
            host.info.period_ms,
            judging.cycles,
            judging.criterion,
            judging.episode,
            judging.u_max
        );
        let log = EvalLog::open(log_path, &fingerprint)?;
        let fingerprint = format!("remote-tuning {fingerprint}");
        Ok(RemoteTuning {
            host: Mutex::new(host),
            target,
            judging,
            genes,
            log: Mutex::new(log),
            interrupt,
            error: Mutex::new(None),
            needs_reset: AtomicBool::new(false),
            judged: AtomicU64::new(0),
            recalled: AtomicU64::new(0),
            on_eval: Mutex::new(on_eval),
            fingerprint,
        })
    }

    /// Why the run stopped early (a link error or Ctrl-C), if it did.
    pub fn error(&self) -> Option<String> {
        self.error.lock().ok().and_then(|e| e.clone())
    }

    fn fail(&self, why: String) -> f64 {
        if let Ok(mut e) = self.error.lock()
            && e.is_none()
        {
            *e = Some(why);
        }
        f64::INFINITY
    }

    /// Judges one candidate on the robot: the criterion (failures penalised) and its metrics.
    fn judge(&self, host: &mut Host<T>, x: &[f64]) -> Result<(f64, serde_json::Value), LinkError> {
        let j = &self.judging;
        let ts = host.period();
        let mut tries = 0;
        let (metrics, end) = loop {
            match &j.episode {
                Some(params) => host.reset(params)?,
                None if self.needs_reset.swap(false, Ordering::SeqCst) => host.reset(&[])?,
                None => {}
            }
            let mut metrics = SessionMetrics::default();
            let end = self
                .target
                .with_controller(x, ts, j.u_max, |c| host.session(c, j.cycles, &mut |cy, ctl| metrics.push(cy, ctl)))
                .map_err(LinkError::from)??;
            tries += 1;
            if metrics.episodes() <= 1 {
                break (metrics, end);
            }
            // The robot rebooted while judging: the candidate ran part of an episode, then
            // another from another state. It is judged again from a fresh episode, once.
            self.needs_reset.store(true, Ordering::SeqCst);
            if tries == 2 {
                return Ok((f64::INFINITY, json!({"failure": "the robot rebooted twice during the judging"})));
            }
        };
        let failure = match &end {
            SessionEnd::Done => None,
            SessionEnd::PlantFailed(why) => {
                self.needs_reset.store(true, Ordering::SeqCst);
                Some(why.clone())
            }
        };
        let duration = j.cycles as f64 * ts;
        let Some(m) = metrics.finish(failure.as_deref()) else {
            return Ok((f64::INFINITY, json!({"failure": failure})));
        };
        // The host cannot see the plant's entropy: a criterion using it is refused up front.
        let f = j.criterion.penalised(&m, duration);
        // Metrics of well-ordered samples are never negative; a fitness that is (or is not a
        // number) is not a result to keep.
        let f = if f >= 0.0 { f } else { f64::INFINITY };
        Ok((f, json!({"ise": m.ise, "iae": m.iae, "failed": m.failed, "failure": failure, "t_end": m.t_end})))
    }
}

impl<T: Transport> Fitness for RemoteTuning<'_, T> {
    fn genes(&self) -> &[Gene] {
        &self.genes
    }

    fn evaluate(&self, x: &[f64]) -> f64 {
        if self.error().is_some() {
            return f64::INFINITY;
        }
        if let Some(f) = self.log.lock().ok().and_then(|l| l.get(x)) {
            self.recalled.fetch_add(1, Ordering::SeqCst);
            if let Ok(mut cb) = self.on_eval.lock() {
                cb(f, true);
            }
            return f;
        }
        if self.interrupt.load(Ordering::SeqCst) {
            return self.fail("interrupted".into());
        }
        let Ok(mut host) = self.host.lock() else { return self.fail("the link is unusable".into()) };
        match self.judge(&mut host, x) {
            Ok((f, details)) => {
                self.judged.fetch_add(1, Ordering::SeqCst);
                let appended = match self.log.lock() {
                    Ok(mut log) => log.append(x, f, details).map_err(|e| e.to_string()),
                    Err(_) => Err("the evaluation log is unusable".to_string()),
                };
                if let Err(e) = appended {
                    return self.fail(e);
                }
                if let Ok(mut cb) = self.on_eval.lock() {
                    cb(f, false);
                }
                f
            }
            Err(e) => self.fail(e.to_string()),
        }
    }

    fn fingerprint(&self) -> String {
        self.fingerprint.clone()
    }

    fn aborted(&self) -> bool {
        self.error().is_some()
    }

    /// Every run on the robot is a new measurement; its log recalls the genomes it judged.
    fn repeatable(&self) -> bool {
        false
    }
}

/// What [`optimize`] found.
#[derive(Debug)]
pub struct Optimized {
    pub result: crate::sco::GaResult,
    /// The given controller's own score: the first individual of generation 0, from the log.
    pub initial_fitness: f64,
    /// Candidates judged on the robot in this run, and answered from the evaluation log
    /// (repeats, or judged before a resume).
    pub judged: u64,
    pub recalled: u64,
}

/// Why [`optimize`] stopped short.
#[derive(Debug, thiserror::Error)]
pub enum OptimizeError {
    /// The GA's settings or its checkpoint were refused.
    #[error(transparent)]
    Ga(crate::sco::GaError),
    /// The evaluation log was refused.
    #[error(transparent)]
    Log(#[from] TuneError),
    #[error("a thread pool: {0}")]
    Pool(String),
    /// The link failed while a candidate was judged (every judged candidate is in the log).
    #[error("{0}")]
    Stopped(String),
    /// Ctrl-C, after this generation.
    #[error("interrupted")]
    Interrupted { generation: usize },
}

/// Where a remote optimisation is recorded and who follows it.
pub struct Records<'a> {
    /// The evaluation log every judged candidate is appended to (a resumed run asks the robot
    /// only about the others).
    pub log: Option<&'a Path>,
    /// Called after every candidate: `(fitness, from_log)`.
    pub on_eval: Box<dyn FnMut(f64, bool) + Send + 'a>,
    /// Sees every generation.
    pub observer: &'a mut (dyn crate::sco::Observer + Send),
}

/// The remote optimisation: the GA over `target`'s genes, started from the given controller
/// ([`Tunable::initial`]), every candidate judged on the robot as `judging` says, one at a time
/// (there is one robot), recorded as `records` says; the interrupt of `control` stops the run
/// between candidates.
pub fn optimize<'a, T: Transport>(
    host: &'a mut Host<T>,
    target: &'a Tunable,
    judging: Judging,
    config: &crate::sco::GaConfig,
    control: &crate::sco::RunControl,
    records: Records<'a>,
) -> Result<Optimized, OptimizeError> {
    use crate::sco::ga::{StopReason, run};
    let Records { log, on_eval, observer } = records;
    let interrupt = control.interrupt.clone().unwrap_or_default();
    host.set_interrupt(interrupt.clone());
    let problem = RemoteTuning::new(host, target, judging, log, interrupt, on_eval)?;
    let pool =
        rayon::ThreadPoolBuilder::new().num_threads(1).build().map_err(|e| OptimizeError::Pool(e.to_string()))?;
    let starts = vec![target.initial()];
    let result = match pool.install(|| run(&problem, config, &starts, control, observer)) {
        Err(_) if problem.error().is_some() => return Err(OptimizeError::Stopped(problem.error().unwrap_or_default())),
        Err(e) => return Err(OptimizeError::Ga(e)),
        Ok(r) if r.reason == StopReason::Interrupted => {
            return Err(OptimizeError::Interrupted { generation: r.state.generation });
        }
        Ok(r) => r,
    };
    let genes = target.genes();
    let initial: Vec<f64> = genes.iter().zip(&starts[0]).map(|(g, v)| g.decode(g.clamp(*v))).collect();
    let initial_fitness = problem.evaluate(&initial);
    Ok(Optimized {
        result,
        initial_fitness,
        judged: problem.judged.load(Ordering::SeqCst),
        recalled: problem.recalled.load(Ordering::SeqCst),
    })
}

/// What a remote optimisation was, as the files it writes record it.
#[derive(Debug, Clone, Copy)]
pub struct RemoteRun<'a> {
    pub kind: TunableKind,
    /// The robot's name and the port it is on.
    pub robot: &'a str,
    pub port: &'a str,
    /// The given controller's label.
    pub controller: &'a str,
    pub criterion: &'a Criterion,
    pub cycles: u64,
    pub episodes: bool,
    pub reset: &'a [String],
    pub seed: u64,
}

impl RemoteRun<'_> {
    /// The provenance of what `optimized` found: the run, the given controller's score and the
    /// best, and the GA's history.
    pub fn provenance(&self, optimized: &Optimized) -> serde_json::Value {
        let state = &optimized.result.state;
        json!({
            "tool": format!("qfi {}", env!("CARGO_PKG_VERSION")),
            "method": format!("remote optimisation ({}) on robot `{}` over {}", self.kind.as_str(), self.robot, self.port),
            "controller": self.controller,
            "criterion": self.criterion.to_string(),
            "cycles_per_candidate": self.cycles,
            "episodes": self.episodes,
            "reset": self.reset,
            "seed": self.seed,
            "initial_fitness": optimized.initial_fitness,
            "best_fitness": state.best_fitness,
            "improved": state.best_fitness < optimized.initial_fitness,
            "generations": state.generation,
            "evaluations": state.evaluations,
            "stop": optimized.result.reason,
            "history": state.history.iter().map(|g| json!([g.generation, g.best, g.mean])).collect::<Vec<_>>(),
        })
    }
}

/// The KB document of a `kb` target's best genome: its provenance fields from `provenance`
/// (`method`, `seed`, `criterion` where the document has its own fields, the rest as extra).
pub fn kb_document(kb: Engine, provenance: &serde_json::Value) -> crate::fuzzy::format::json::KbDocument {
    let mut doc = crate::fuzzy::format::json::KbDocument::new(kb);
    doc.provenance.method = "remote optimisation of the rule consequents (qfi remote --optimize kb)".into();
    doc.provenance.seed = provenance["seed"].as_u64();
    doc.provenance.criterion = provenance["criterion"].as_str().map(String::from);
    if let serde_json::Value::Object(m) = provenance {
        let mut m = m.clone();
        for k in ["tool", "method", "seed", "criterion"] {
            m.remove(k);
        }
        doc.provenance.extra = m;
    }
    doc
}

/// What a teaching signal recorded on the robot says of its making.
#[derive(Debug, Clone, Copy)]
pub struct RecordedSignal<'a> {
    /// The serial port the robot is on.
    pub port: &'a str,
    /// The criterion, reset parameters and GA seed of the optimisation.
    pub criterion: &'a str,
    pub reset: &'a [String],
    pub seed: u64,
    /// The best fitness the GA found, as it is printed.
    pub fitness: &'a str,
}

/// Why [`teaching_signal`] recorded nothing.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The schedule could not be built into a controller.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    #[error("a teaching signal needs a gain-schedule target")]
    NotASchedule,
    #[error("recording the teaching signal: {0}")]
    Link(#[from] LinkError),
    #[error("the best schedule's recording run ended with {0}; no teaching signal written")]
    PlantFailed(String),
}

/// The teaching signal of a gain-schedule target's best genome, recorded on the robot: reset
/// it (`reset`), run the schedule for `cycles` with force limit `u_max`, and keep every cycle's
/// `(t, e, ė, ∫e) → (kp, kd, ki)`, with the schedule and `about` as metadata. A session the
/// robot ends with a plant failure records nothing.
pub fn teaching_signal<T: Transport>(
    host: &mut Host<T>,
    target: &Tunable,
    best: &[f64],
    reset: &[(String, String)],
    cycles: u64,
    u_max: f64,
    about: &RecordedSignal<'_>,
) -> Result<TeachingSignal, RecordError> {
    let Tunable::Schedule { segment, segments, .. } = *target else {
        return Err(RecordError::NotASchedule);
    };
    host.reset(reset)?;
    let mut signal = TeachingSignal::default();
    let period = host.period();
    let end = target
        .with_controller(best, period, u_max, |c| {
            host.session(c, cycles, &mut |cy, ctl| {
                if let Some((g, [e, de, ie])) = ctl.pid_state() {
                    signal.rows.push([cy.t, e, de, ie, g.kp, g.kd, g.ki]);
                }
            })
        })
        .map_err(RecordError::Controller)??;
    if let SessionEnd::PlantFailed(why) = end {
        return Err(RecordError::PlantFailed(why));
    }
    let schedule = target.schedule_of(best).unwrap_or_default();
    signal.meta = vec![
        (
            "source".into(),
            format!("control object: robot `{}` on {} (qfi remote --optimize teach)", host.info.name, about.port),
        ),
        ("criterion".into(), about.criterion.to_string()),
        ("reset".into(), about.reset.join(" ")),
        ("seed".into(), about.seed.to_string()),
        ("fitness".into(), about.fitness.to_string()),
        ("segments".into(), segments.to_string()),
        ("segment_s".into(), crate::fuzzy::op::fmt_scalar(segment)),
        ("schedule".into(), serde_json::to_string(&schedule).unwrap_or_default()),
    ];
    if let Tunable::Schedule { core, .. } = target
        && !core.is_default()
    {
        // Before the schedule's own lines, as `sco teach` writes it.
        let at = signal.meta.len() - 2;
        signal.meta.insert(at, (crate::control::teaching::CORE_KEY.into(), core.items().join(",")));
    }
    Ok(signal)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A kill while a candidate was being appended leaves a last line cut short; the resumed
    /// run must not write its next candidate onto that fragment (it did: the log then held a
    /// line that was neither candidate, and the next resume refused it or lost both).
    #[test]
    fn a_resume_after_a_torn_last_line_appends_clean_lines() {
        let dir = std::env::temp_dir().join(format!("qfi-evallog-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let path = dir.join("log.jsonl");
        let mut log = EvalLog::open(Some(&path), "fp").unwrap();
        log.append(&[1.0, 2.0], 0.5, json!({})).unwrap();
        drop(log);
        // The kill: half of the next line's bytes reached the file.
        let full = json!({"genome": [3.0, 4.0], "fitness": 0.25, "details": {}}).to_string();
        let mut f = std::fs::OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(&full.as_bytes()[..full.len() / 2]).unwrap();
        drop(f);
        let mut log = EvalLog::open(Some(&path), "fp").unwrap();
        assert_eq!((log.len(), log.get(&[1.0, 2.0])), (1, Some(0.5)));
        log.append(&[3.0, 4.0], 0.25, json!({})).unwrap();
        drop(log);
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 3, "{text}");
        assert!(text.lines().skip(1).all(|l| serde_json::from_str::<serde_json::Value>(l).is_ok()), "{text}");
        let log = EvalLog::open(Some(&path), "fp").unwrap();
        assert_eq!((log.len(), log.get(&[3.0, 4.0])), (2, Some(0.25)));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
