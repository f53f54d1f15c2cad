//! Controller specifications as the command line writes them (DESIGN §3):
//! `pid:KP,KD,KI` or `pid:GAINS.json` · `fc:KB.json` · `replay:FORCES.csv` ·
//! `schedule:TS.csv` (the gain schedule a teaching signal was made with) ·
//! `qfi:KB1.json,KB2.json[,…][:correlation][@CONFIG.json]` (the QFI controller).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::pid::{FixedGains, Gains, PidController, PidCore};
use super::{Controller, ControllerError, FuzzyGains, Replay};
use super::{DocError, DocProblem, SpecProblem};
use crate::fuzzy::Engine;
use crate::fuzzy::format::{FormatError, FormatProblem, ReadOptions, read_engine_with_core, read_text};

/// What a controller drives: one loop (the cart-pole, the wheeled robot) or a chain of joints
/// (the manipulator, one PID per joint).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drives {
    Loop,
    /// This many joints, one PID each.
    Joints(usize),
}

impl Drives {
    /// The PIDs it drives.
    pub fn joints(self) -> usize {
        match self {
            Drives::Loop => 1,
            Drives::Joints(n) => n,
        }
    }
}

/// A parsed and loaded controller specification, for one loop or a chain of joints
/// ([`ControllerSpec::load`] is told which: [`Drives`]).
#[derive(Debug, Clone)]
pub enum ControllerSpec {
    /// `pid:KP,KD,KI` (every joint alike), `pid:GAINS.json` (a `qfi-gains` file: every joint
    /// alike) or, for a chain, `pid:ARM-GAINS.json` (a `qfi-arm-gains` file: per joint).
    Pid {
        gains: Vec<Gains>,
        source: String,
        core: PidCore,
    },
    /// `fc:KB.json` (one loop) or `fc:ARM-FC.json` (a `qfi-arm-fc` file: one KB per joint).
    Fuzzy {
        kbs: Vec<Engine>,
        path: PathBuf,
        core: PidCore,
    },
    Replay {
        replay: Replay,
        path: PathBuf,
    },
    /// The gain schedule a teaching signal was made with (its `schedule` and `segment_s`, or
    /// its `state_schedule` metadata), as a controller.
    Schedule {
        schedule: super::TeachSchedule,
        path: PathBuf,
        core: PidCore,
    },
    /// `mean-gains:SPEC`: a fixed PID (per joint) at the time-mean gains SPEC applied over a
    /// run in the same situation with the same seed (the baseline that tells gain scheduling
    /// from gain level). It is defined by a run, so it runs through
    /// [`simulate_spec`](crate::sim::run::simulate_spec) or
    /// [`simulate_arm_spec`](crate::sim::manipulator::simulate_arm_spec), not `instantiate`.
    MeanGains {
        inner: Box<ControllerSpec>,
    },
    /// `qfi:KB1.json,KB2.json[,…][:correlation][@CONFIG.json]`: one gate fusing the FCs of one
    /// loop.
    Qfi {
        kbs: Vec<Engine>,
        paths: Vec<PathBuf>,
        correlation: crate::gate::Correlation,
        config: Option<crate::gate::GateConfig>,
        text: String,
        core: PidCore,
    },
    /// `lqr:Q1,…,Qn/R`: the linear-quadratic regulator of the plant's nominal linearisation
    /// (DESIGN §3.5). It is designed for a plant, so it runs through the plant's loop
    /// ([`crate::sim::run::simulate_spec`], the file plants'), not `instantiate`.
    Lqr {
        weights: super::lqr::LqrWeights,
        text: String,
    },
    /// `qfi:ARM-FC.json@ARM-QFI.json`, for a chain: an FC per joint and a gate per link over
    /// neighbouring joints' FCs.
    LinkQfi {
        kbs: Vec<Engine>,
        config: super::manipulator::ManipulatorQfiConfig,
        text: String,
        core: PidCore,
    },
}

/// The fixed-gain PID file (`qfi-gains`, version 1) that `qfi sco pid` writes and `pid:FILE.json`
/// reads. Fields are declared in the order they are written (alphabetical, as the files have
/// always been); a reader needs only `kp`, `kd`, `ki`, and refuses a key it does not know. The
/// PID core's settings (`anti_windup`, `derivative`, `tf`, `tt`: DESIGN §4.2) are written only
/// where they differ from the default core.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainsFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub anti_windup: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub derivative: Option<String>,
    #[serde(default = "gains_format")]
    pub format: String,
    pub kd: f64,
    pub ki: f64,
    pub kp: f64,
    /// How the gains were found (free JSON).
    #[serde(default)]
    pub provenance: serde_json::Value,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tf: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tt: Option<f64>,
    #[serde(default = "one")]
    pub version: u32,
}

fn gains_format() -> String {
    GainsFile::FORMAT.into()
}

fn one() -> u32 {
    1
}

impl GainsFile {
    pub const FORMAT: &'static str = "qfi-gains";

    pub fn new(gains: Gains, core: &PidCore, provenance: serde_json::Value) -> Self {
        let c = crate::pid_core::CoreDoc::from(*core);
        GainsFile {
            anti_windup: c.anti_windup,
            derivative: c.derivative,
            format: Self::FORMAT.into(),
            kd: gains.kd,
            ki: gains.ki,
            kp: gains.kp,
            provenance,
            tf: c.tf,
            tt: c.tt,
            version: 1,
        }
    }

    pub fn gains(&self) -> Gains {
        Gains { kp: self.kp, kd: self.kd, ki: self.ki }
    }

    /// The PID core the file states.
    pub fn core(&self) -> Result<PidCore, crate::pid_core::CoreError> {
        let doc = crate::pid_core::CoreDoc {
            tf: self.tf,
            anti_windup: self.anti_windup.clone(),
            tt: self.tt,
            derivative: self.derivative.clone(),
        };
        PidCore::try_from(doc)
    }

    /// The file's text: pretty JSON and a final newline.
    pub fn to_text(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }

    /// Reads a gains file; the error names the file and line.
    pub fn read(path: &Path) -> Result<Self, FormatError> {
        Self::parse(&read_text(path)?, path)
    }

    /// A gains file's text (of `path`, which errors name), its core checked.
    pub fn parse(text: &str, path: &Path) -> Result<Self, FormatError> {
        let file: GainsFile = serde_json::from_str(text).map_err(|e| {
            let expected =
                "{\"kp\": …, \"kd\": …, \"ki\": …} and optionally the PID core's tf, anti_windup, tt, derivative";
            FormatError::at(e.line(), FormatProblem::ShapeOf { expected, cause: e.into() }).in_file(path)
        })?;
        file.core().map_err(|e| FormatError::whole(FormatProblem::PidCore(e)).in_file(path))?;
        Ok(file)
    }
}

impl ControllerSpec {
    /// Parses `SPEC` for what it drives and loads the files it names. Errors name the spec or
    /// file and what was expected.
    pub fn load(spec: &str, drives: Drives) -> Result<Self, DocError> {
        let (per_joint, joints) = (matches!(drives, Drives::Joints(_)), drives.joints());
        let bad = |problem: SpecProblem| DocError::whole(DocProblem::Spec { spec: spec.to_string(), problem });
        let (kind, arg) = spec.split_once(':').ok_or_else(|| bad(SpecProblem::NoKind))?;
        if arg.is_empty() {
            return Err(bad(SpecProblem::NoArgument(kind.into())));
        }
        let count = |found: usize, file: &str| {
            if found == joints { Ok(()) } else { Err(bad(SpecProblem::Joints { file: file.into(), found, joints })) }
        };
        match kind {
            "pid" => {
                // `KP,KD,KI` or `GAINS.json`, then the core's `,KEY=VALUE` items.
                let parts: Vec<&str> = arg.split(',').collect();
                let first_item = parts.iter().position(|p| p.contains('=')).unwrap_or(parts.len());
                if parts[first_item..].iter().any(|p| !p.contains('=')) {
                    return Err(bad(SpecProblem::PidArgument(arg.into())));
                }
                let (head, items) = (parts[..first_item].join(","), &parts[first_item..]);
                let (gains, file_core) = if head.ends_with(".json") {
                    let path = Path::new(&head);
                    let text = read_text(path)?;
                    match super::manipulator::joint_gains_in(&text, path)? {
                        Some((gains, core)) => {
                            count(gains.len(), &head)?;
                            (gains, core)
                        }
                        None => {
                            let file = GainsFile::parse(&text, path)?;
                            let core = file.core().map_err(|e| bad(e.into()))?;
                            (vec![file.gains(); joints], core)
                        }
                    }
                } else {
                    let nums: Option<Vec<f64>> =
                        parts[..first_item].iter().map(|p| p.trim().parse::<f64>().ok()).collect();
                    match nums.as_deref() {
                        Some([kp, kd, ki]) => (vec![Gains { kp: *kp, kd: *kd, ki: *ki }; joints], PidCore::default()),
                        _ => {
                            return Err(bad(SpecProblem::PidArgument(arg.into())));
                        }
                    }
                };
                if !gains.iter().all(|g| [g.kp, g.kd, g.ki].iter().all(|v| v.is_finite())) {
                    return Err(bad(SpecProblem::NonFinite));
                }
                let core = file_core.with_items(items.iter().copied()).map_err(|e| bad(e.into()))?;
                Ok(ControllerSpec::Pid { gains, source: arg.to_string(), core })
            }
            "fc" if per_joint => {
                let (kbs, core) = super::manipulator::read_fc(Path::new(arg))?;
                count(kbs.len(), arg)?;
                Ok(ControllerSpec::Fuzzy { kbs, path: PathBuf::from(arg), core })
            }
            "fc" => {
                let path = PathBuf::from(arg);
                let (kb, core) = read_engine_with_core(&path, ReadOptions::default())?;
                // Check it can be a gain schedule now rather than in the loop.
                FuzzyGains::new(&kb).map_err(|e| DocError::whole(e).in_file(&path))?;
                Ok(ControllerSpec::Fuzzy { kbs: vec![kb], path, core: core.unwrap_or_default() })
            }
            "replay" | "schedule" if per_joint => Err(bad(SpecProblem::OneLoop(kind.into()))),
            "replay" => {
                let path = PathBuf::from(arg);
                Ok(ControllerSpec::Replay { replay: Replay::read(&path)?, path })
            }
            "schedule" => {
                let path = PathBuf::from(arg);
                let (schedule, core) = super::teaching::read_teach_schedule(&path)?;
                Ok(ControllerSpec::Schedule { schedule, path, core })
            }
            "qfi" if per_joint => {
                let Some((fc, cfg)) = arg.split_once('@') else {
                    return Err(bad(SpecProblem::JointsQfi));
                };
                let (kbs, fc_core) = super::manipulator::read_fc(Path::new(fc))?;
                count(kbs.len(), fc)?;
                let config = super::manipulator::ManipulatorQfiConfig::read(Path::new(cfg))?;
                let core = config.pid.unwrap_or(fc_core);
                // The sample period is checked when the controller is made.
                if config.links.len() != joints || config.neighbours == 0 || config.neighbours > joints {
                    let (links, neighbours) = (config.links.len(), config.neighbours);
                    let problem = DocProblem::LinkCount { joints, links, neighbours };
                    return Err(DocError::whole(problem).in_file(Path::new(cfg)));
                }
                for (i, c) in config.links.iter().enumerate() {
                    c.check_structure(config.neighbours).map_err(|source| {
                        DocError::whole(ControllerError::Link { link: i, source }).in_file(Path::new(cfg))
                    })?;
                }
                Ok(ControllerSpec::LinkQfi { kbs, config, text: spec.to_string(), core })
            }
            "qfi" => {
                let (rest, config_path) = match arg.split_once('@') {
                    Some((r, c)) => (r, Some(PathBuf::from(c))),
                    None => (arg, None),
                };
                let (list, correlation) = match rest.rsplit_once(':') {
                    Some((l, c)) => (l, c.parse::<crate::gate::Correlation>().map_err(|e| bad(e.into()))?),
                    None => (rest, crate::gate::Correlation::Spatial),
                };
                let paths: Vec<PathBuf> = list.split(',').filter(|p| !p.is_empty()).map(PathBuf::from).collect();
                if paths.is_empty() {
                    return Err(bad(SpecProblem::Qfi));
                }
                let (kbs, cores) = read_fcs_with_cores(&paths)?;
                let config = match &config_path {
                    None => None,
                    Some(c) => {
                        let text = read_text(c)?;
                        let mut cfg: crate::gate::GateConfig = serde_json::from_str(&text)
                            .map_err(|e| DocError::at(e.line(), FormatProblem::Shape(e.into())).in_file(c))?;
                        if rest.contains(':') {
                            cfg.correlation = correlation;
                        }
                        Some(cfg)
                    }
                };
                let probe = gate_config(&kbs, correlation, config.as_ref());
                probe.check_structure(kbs.len()).map_err(|e| bad(e.into()))?;
                let core = match config.as_ref().and_then(|c| c.pid) {
                    Some(core) => core,
                    None => fcs_core(&paths, &cores).map_err(bad)?,
                };
                Ok(ControllerSpec::Qfi { kbs, paths, correlation, config, text: spec.to_string(), core })
            }
            "lqr" if per_joint => Err(bad(SpecProblem::OneLoop(kind.into()))),
            "lqr" => {
                let weights = super::lqr::LqrWeights::parse(arg).map_err(|e| bad(e.into()))?;
                Ok(ControllerSpec::Lqr { weights, text: spec.to_string() })
            }
            "mean-gains" => {
                let inner = ControllerSpec::load(arg, drives)?;
                if matches!(inner, ControllerSpec::Replay { .. } | ControllerSpec::Lqr { .. }) {
                    let kind = arg.split(':').next().unwrap_or_default().to_string();
                    return Err(bad(SpecProblem::NoGainsToAverage(kind)));
                }
                Ok(ControllerSpec::MeanGains { inner: Box::new(inner) })
            }
            other if per_joint => Err(bad(SpecProblem::UnknownJointsKind(other.into()))),
            other => Err(bad(SpecProblem::UnknownKind(other.into()))),
        }
    }

    /// A fresh controller of one loop sampled every `ts` with force limit `u_max`.
    pub fn instantiate(&self, ts: f64, u_max: f64) -> Result<Box<dyn Controller + '_>, ControllerError> {
        let one_loop = || ControllerError::NotOneLoop(self.label());
        Ok(match self {
            ControllerSpec::Pid { gains, core, .. } => match gains.as_slice() {
                [g] => Box::new(PidController::with_core(FixedGains(*g), ts, u_max, core)),
                _ => return Err(one_loop()),
            },
            ControllerSpec::Fuzzy { kbs, core, .. } => match kbs.as_slice() {
                [kb] => Box::new(PidController::with_core(FuzzyGains::new(kb)?, ts, u_max, core)),
                _ => return Err(one_loop()),
            },
            ControllerSpec::Replay { replay, .. } => Box::new(replay.clone()),
            ControllerSpec::Schedule { schedule: super::TeachSchedule::Time { segments, segment }, core, .. } => {
                let schedule = super::TimeSchedule::new(segments.clone(), *segment);
                Box::new(PidController::with_core(schedule, ts, u_max, core))
            }
            ControllerSpec::Schedule { schedule: super::TeachSchedule::State(s), core, .. } => {
                Box::new(PidController::with_core(s.clone(), ts, u_max, core))
            }
            ControllerSpec::Qfi { kbs, correlation, config, core, .. } => {
                let refs: Vec<&Engine> = kbs.iter().collect();
                let cfg = gate_config(kbs, *correlation, config.as_ref());
                Box::new(PidController::with_core(super::QfiGains::new(&refs, cfg, ts)?, ts, u_max, core))
            }
            ControllerSpec::LinkQfi { .. } => return Err(one_loop()),
            ControllerSpec::MeanGains { .. } => return Err(ControllerError::MeanGains(self.label())),
            ControllerSpec::Lqr { .. } => return Err(ControllerError::NoLinearisation(self.label())),
        })
    }

    /// A fresh controller of every joint of the loop `lp` (a PID per joint, or the QFI over
    /// neighbouring links).
    pub fn instantiate_joints(&self, lp: &super::JointLoop) -> Result<Box<dyn Controller + '_>, ControllerError> {
        Ok(match self {
            ControllerSpec::Pid { gains, core, .. } => {
                Box::new(super::JointPids::new(gains.iter().map(|g| FixedGains(*g)).collect(), &lp.with_core(*core)))
            }
            ControllerSpec::Fuzzy { kbs, core, .. } => {
                let fcs = kbs.iter().map(FuzzyGains::new).collect::<Result<Vec<_>, _>>()?;
                Box::new(super::JointPids::new(fcs, &lp.with_core(*core)))
            }
            ControllerSpec::LinkQfi { kbs, config, core, .. } => {
                let refs: Vec<&Engine> = kbs.iter().collect();
                Box::new(super::manipulator::ManipulatorQfi::new(&refs, config, &lp.with_core(*core))?)
            }
            ControllerSpec::MeanGains { .. } => return Err(ControllerError::MeanGainsForJoints(self.label())),
            ControllerSpec::Replay { .. }
            | ControllerSpec::Schedule { .. }
            | ControllerSpec::Qfi { .. }
            | ControllerSpec::Lqr { .. } => {
                return Err(ControllerError::NotForJoints(self.label()));
            }
        })
    }

    /// What `mean-gains:SPEC` (this spec) stands for once SPEC (`inner`) has run: a fixed PID
    /// per joint at `means`, the time-mean gains SPEC applied to each joint; an error when SPEC
    /// applied no PID gains to every joint.
    pub fn at_mean_gains(
        &self,
        inner: &ControllerSpec,
        means: Vec<Gains>,
        drives: Drives,
    ) -> Result<ControllerSpec, ControllerError> {
        if means.len() != drives.joints() || means.is_empty() {
            let (spec, inner) = (self.label(), inner.label());
            return Err(match drives {
                Drives::Loop => ControllerError::NoGains { spec, inner },
                Drives::Joints(_) => ControllerError::NoJointGains { spec, inner },
            });
        }
        Ok(ControllerSpec::Pid { gains: means, source: self.label(), core: inner.core().unwrap_or_default() })
    }

    /// The PID core it runs with (DESIGN §4.2); `None` for a force replay.
    pub fn core(&self) -> Option<PidCore> {
        match self {
            ControllerSpec::Pid { core, .. }
            | ControllerSpec::Fuzzy { core, .. }
            | ControllerSpec::Schedule { core, .. }
            | ControllerSpec::Qfi { core, .. }
            | ControllerSpec::LinkQfi { core, .. } => Some(*core),
            ControllerSpec::Replay { .. } | ControllerSpec::Lqr { .. } => None,
            ControllerSpec::MeanGains { inner } => inner.core(),
        }
    }

    /// A short label (`pid:…`, `fc:kb1.json`, …) for reports.
    pub fn label(&self) -> String {
        match self {
            ControllerSpec::Pid { source, .. } => format!("pid:{source}"),
            ControllerSpec::Fuzzy { path, .. } => format!("fc:{}", path.display()),
            ControllerSpec::Replay { path, .. } => format!("replay:{}", path.display()),
            ControllerSpec::Schedule { path, .. } => format!("schedule:{}", path.display()),
            ControllerSpec::Qfi { text, .. }
            | ControllerSpec::LinkQfi { text, .. }
            | ControllerSpec::Lqr { text, .. } => text.clone(),
            ControllerSpec::MeanGains { inner } => format!("mean-gains:{}", inner.label()),
        }
    }

    /// The fuzzy controllers it runs: a run's metrics hold one no-rule fraction per FC.
    pub fn fc_count(&self) -> usize {
        match self {
            ControllerSpec::Fuzzy { kbs, .. }
            | ControllerSpec::Qfi { kbs, .. }
            | ControllerSpec::LinkQfi { kbs, .. } => kbs.len(),
            _ => 0,
        }
    }

    /// Whether it runs a QFI gate (a run's metrics then hold its qubits' bound fraction).
    pub fn has_gate(&self) -> bool {
        matches!(self, ControllerSpec::Qfi { .. } | ControllerSpec::LinkQfi { .. })
    }

    /// Whether it applies PID gains (a run's metrics then hold their means): all but a force
    /// replay.
    pub fn applies_gains(&self) -> bool {
        !matches!(self, ControllerSpec::Replay { .. } | ControllerSpec::Lqr { .. })
    }

    /// The files this spec reads (for provenance look-ups).
    pub fn files(&self) -> Vec<PathBuf> {
        match self {
            ControllerSpec::Pid { source, .. } if source.ends_with(".json") => vec![PathBuf::from(source)],
            ControllerSpec::Pid { .. } | ControllerSpec::Lqr { .. } => Vec::new(),
            ControllerSpec::Fuzzy { path, .. }
            | ControllerSpec::Replay { path, .. }
            | ControllerSpec::Schedule { path, .. } => vec![path.clone()],
            ControllerSpec::Qfi { paths, text, .. } => {
                let mut v = paths.clone();
                if let Some((_, c)) = text.split_once('@') {
                    let c = PathBuf::from(c);
                    v.push(c.with_extension("provenance.json"));
                    v.push(c);
                }
                v
            }
            ControllerSpec::LinkQfi { text, .. } => {
                text.split([':', '@']).filter(|t| t.ends_with(".json")).map(PathBuf::from).collect()
            }
            ControllerSpec::MeanGains { inner } => inner.files(),
        }
    }

    /// The noise seeds the design steps behind this controller saw, as their files record them
    /// (`design_seeds`, or the older `noise_seeds`, anywhere in a JSON file's provenance, in a
    /// KB's teaching-signal metadata, and in a CSV's `# noise_seeds: [1, 2, 3]` comment lines).
    /// Files without provenance add nothing; a QFI config's `.provenance.json` beside it may be
    /// absent. A seed list that is not one is an error, not nothing.
    pub fn design_seeds(&self) -> Result<Vec<u64>, SeedsError> {
        design_seeds_in(&self.files())
    }

    /// The design families whose draws the design steps behind this controller saw, as their
    /// files record them (`design_family`, in a JSON file's provenance, a KB's teaching-signal
    /// metadata or a CSV's `# design_family:` line; DESIGN §3.2).
    pub fn design_families(&self) -> Result<Vec<DesignDraws>, SeedsError> {
        design_families_in(&self.files())
    }
}

/// What a design records of the design family it was made on, and what a report reads back:
/// the family's name, seed and the digest of its distribution, and how many draws it took.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DesignDraws {
    pub name: String,
    pub seed: u64,
    /// FNV-1a (64-bit, hex) of the distribution (plant, base, seed and draws as the family
    /// states them): the same family under another name is still it.
    pub digest: String,
    pub count: usize,
}

/// The key under which a file records the design family its design drew on.
pub const FAMILY_KEY: &str = "design_family";

/// The design families the files record (see [`ControllerSpec::design_families`]), without
/// repeats.
pub fn design_families_in(files: &[PathBuf]) -> Result<Vec<DesignDraws>, SeedsError> {
    let mut out = Vec::new();
    for f in files {
        if crate::shipped::get(f).is_none() && !f.exists() {
            continue;
        }
        let text = read_text(f)?;
        let mut found = Vec::new();
        if f.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) {
            let v = serde_json::from_str::<serde_json::Value>(&text)
                .map_err(|e| SeedsError::NotJson { file: f.clone(), message: e.to_string() })?;
            collect_key(&v, FAMILY_KEY, &mut found);
        } else {
            for line in text.lines() {
                let Some((key, value)) = line.strip_prefix('#').and_then(|l| l.split_once(':')) else { continue };
                if key.trim() == FAMILY_KEY {
                    found.push(serde_json::Value::String(value.trim().to_string()));
                }
            }
        }
        for v in found {
            let bad = || SeedsError::NotSeeds { file: f.clone(), key: FAMILY_KEY.into(), found: v.to_string() };
            let v = match &v {
                serde_json::Value::String(s) => serde_json::from_str::<serde_json::Value>(s).map_err(|_| bad())?,
                other => other.clone(),
            };
            let d: DesignDraws = serde_json::from_value(v.clone()).map_err(|_| bad())?;
            if !out.contains(&d) {
                out.push(d);
            }
        }
    }
    Ok(out)
}

/// Every value under `key` anywhere in `v`.
fn collect_key(v: &serde_json::Value, key: &str, out: &mut Vec<serde_json::Value>) {
    match v {
        serde_json::Value::Object(map) => {
            for (k, x) in map {
                if k == key {
                    out.push(x.clone());
                } else {
                    collect_key(x, key, out);
                }
            }
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| collect_key(x, key, out)),
        _ => {}
    }
}

/// A file whose record of design seeds cannot be read.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SeedsError {
    #[error(transparent)]
    Read(#[from] FormatError),
    #[error("{}: not JSON ({message})", .file.display())]
    NotJson { file: PathBuf, message: String },
    #[error("{}: {key}: expected a list of whole-number seeds, found `{found}`", .file.display())]
    NotSeeds { file: PathBuf, key: String, found: String },
}

/// The keys under which a file records the noise seeds its design saw.
const SEED_KEYS: [&str; 2] = ["design_seeds", "noise_seeds"];

/// The design seeds the files record (see [`ControllerSpec::design_seeds`]), sorted and
/// without repeats.
pub fn design_seeds_in(files: &[PathBuf]) -> Result<Vec<u64>, SeedsError> {
    let mut seeds = Vec::new();
    for f in files {
        if crate::shipped::get(f).is_none() && !f.exists() {
            continue;
        }
        let text = read_text(f)?;
        if f.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) {
            let v = serde_json::from_str::<serde_json::Value>(&text)
                .map_err(|e| SeedsError::NotJson { file: f.clone(), message: e.to_string() })?;
            collect_seeds(&v, f, &mut seeds)?;
        } else {
            // A CSV's metadata: `# key: value` comment lines.
            for line in text.lines() {
                let Some((key, value)) = line.strip_prefix('#').and_then(|l| l.split_once(':')) else { continue };
                if SEED_KEYS.contains(&key.trim()) {
                    seed_list(&serde_json::Value::String(value.trim().to_string()), f, key.trim(), &mut seeds)?;
                }
            }
        }
    }
    seeds.sort_unstable();
    seeds.dedup();
    Ok(seeds)
}

/// Every `design_seeds` / `noise_seeds` list under `v` (as a JSON array of integers, or as the
/// text of one, the way a teaching signal's `# noise_seeds: [1, 2, 3]` line is kept).
fn collect_seeds(v: &serde_json::Value, file: &Path, out: &mut Vec<u64>) -> Result<(), SeedsError> {
    match v {
        serde_json::Value::Object(map) => {
            for (k, x) in map {
                if SEED_KEYS.contains(&k.as_str()) {
                    seed_list(x, file, k, out)?;
                } else {
                    collect_seeds(x, file, out)?;
                }
            }
        }
        serde_json::Value::Array(a) => {
            for x in a {
                collect_seeds(x, file, out)?;
            }
        }
        _ => {}
    }
    Ok(())
}

/// One seed list: a JSON array of whole numbers, or the text of one.
fn seed_list(x: &serde_json::Value, file: &Path, key: &str, out: &mut Vec<u64>) -> Result<(), SeedsError> {
    let bad = || SeedsError::NotSeeds { file: file.to_path_buf(), key: key.to_string(), found: x.to_string() };
    let list = match x {
        serde_json::Value::String(s) => serde_json::from_str::<serde_json::Value>(s).map_err(|_| bad())?,
        other => other.clone(),
    };
    let seeds: Option<Vec<u64>> = list.as_array().ok_or_else(bad)?.iter().map(|n| n.as_u64()).collect();
    out.extend(seeds.ok_or_else(bad)?);
    Ok(())
}

/// The FCs a QFI gate fuses, checked to be gain schedules: a KB per file for one loop (KB1,
/// KB2, …), one `qfi-arm-fc` file with a KB per joint for a chain.
pub fn read_fcs(paths: &[PathBuf], drives: Drives) -> Result<Vec<Engine>, DocError> {
    match (drives, paths) {
        (Drives::Loop, _) => read_fcs_with_cores(paths).map(|(kbs, _)| kbs),
        (Drives::Joints(joints), [path]) => {
            let (kbs, _) = super::manipulator::read_fc(path)?;
            if kbs.len() != joints {
                return Err(DocError::whole(ControllerError::Chain { kbs: kbs.len(), joints }).in_file(path));
            }
            Ok(kbs)
        }
        (Drives::Joints(joints), _) => Err(DocError::whole(DocProblem::FcFiles { found: paths.len(), joints })),
    }
}

/// The FCs of one loop with the PID core each states (`None`: none stated).
pub fn read_fcs_with_cores(paths: &[PathBuf]) -> Result<(Vec<Engine>, Vec<Option<PidCore>>), DocError> {
    let mut kbs = Vec::with_capacity(paths.len());
    let mut cores = Vec::with_capacity(paths.len());
    for p in paths {
        let (kb, core) = read_engine_with_core(p, ReadOptions::default())?;
        FuzzyGains::new(&kb).map_err(|e| DocError::whole(e).in_file(p))?;
        kbs.push(kb);
        cores.push(core);
    }
    Ok((kbs, cores))
}

/// The PID core of FCs fused by one gate whose config states none: the one they all state
/// (the default core for one that states none), refused when they differ.
pub fn fcs_core(paths: &[PathBuf], cores: &[Option<PidCore>]) -> Result<PidCore, SpecProblem> {
    let all: Vec<PidCore> = cores.iter().map(|c| c.unwrap_or_default()).collect();
    match all.split_first() {
        None => Ok(PidCore::default()),
        Some((first, rest)) if rest.iter().all(|c| c == first) => Ok(*first),
        Some(_) => {
            let each: Vec<String> = paths.iter().zip(&all).map(|(p, c)| format!("{}: {c}", p.display())).collect();
            Err(SpecProblem::FcCores(each.join("; ")))
        }
    }
}

/// The gate configuration of `qfi:KB1,KB2…[:CORRELATION][@CONFIG]`: the file's, or else the
/// gate's defaults for `correlation` over the KBs' output ranges (the paper's configuration).
pub fn gate_config(
    kbs: &[Engine],
    correlation: crate::gate::Correlation,
    config: Option<&crate::gate::GateConfig>,
) -> crate::gate::GateConfig {
    config.cloned().unwrap_or_else(|| {
        crate::gate::GateConfig::defaults(correlation, super::qfi::output_ranges(&kbs.iter().collect::<Vec<_>>()))
    })
}
