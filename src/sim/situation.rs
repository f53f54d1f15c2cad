//! Situations: the plant's parameters, initial state, disturbance, control-error delay,
//! sensor noise and timing, as data. S0–S4 are built in (DESIGN §4); any other is a JSON file.
//! S1 and S2 are the only situations a design step may see; S3 and S4 are test-only.

use rand::{Rng, RngExt};
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::plant::{CartPoleParams, PlantParams, WipParams};

/// Why a situation was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SituationError {
    #[error("unknown situation `{name}` (expected {presets}, or a FILE.json)")]
    Unknown { name: String, presets: &'static str },
    /// A name that is none of a file plant's situations.
    #[error("unknown situation `{name}` (expected {presets}, or a FILE.json)")]
    UnknownOf { name: String, presets: String },
    /// A file plant's situation with problems (each with its place).
    #[error("{0}")]
    Problems(String),
    /// The file could not be read.
    #[error(transparent)]
    Read(#[from] crate::fuzzy::format::FormatError),
    #[error("{file}:{line}: {message}")]
    Json { file: String, line: usize, message: String },
    /// A check failed on the situation a file holds.
    #[error("{file}: {source}")]
    InFile { file: String, source: Box<SituationError> },
    #[error(transparent)]
    Param(#[from] crate::plant::ParamError),
    #[error(transparent)]
    Chain(#[from] crate::plant::manipulator::ChainError),
    #[error("disturbance: invalid parameters {0:?}")]
    Disturbance(Disturbance),
    #[error("ts: {ts} s is not a whole number of integration steps dt = {dt} s")]
    Substeps { ts: f64, dt: f64 },
    #[error("delay: {delay} s is not a whole number of control samples ts = {ts} s")]
    Delay { delay: f64, ts: f64 },
    #[error("duration: {0} s is shorter than one control sample")]
    Duration(f64),
    /// A run longer than [`crate::limits`] allow.
    #[error(
        "duration: {duration} s is {samples} control samples and {steps} integration steps, over the limit of {} samples or {} steps per run",
        crate::limits::MAX_SAMPLES,
        crate::limits::MAX_STEPS
    )]
    TooLong { duration: f64, samples: f64, steps: f64 },
    #[error("delay: {delay} s is not shorter than the run ({duration} s)")]
    DelayPastEnd { delay: f64, duration: f64 },
    #[error("{0}: expected finite numbers")]
    NotFinite(&'static str),
    /// A pose with the wrong number of angles for the chain.
    #[error("{field}: expected {joints} joint angles (one per link), found {found}")]
    Pose { field: &'static str, joints: usize, found: usize },
    #[error("{field}: expected finite angles")]
    PoseNotFinite { field: &'static str },
    /// A chain file whose links do not match the situation's poses.
    #[error("{}: {links} links, but situation {situation} poses {joints} joints (give a situation file for this chain)", .file.display())]
    ChainMismatch { file: std::path::PathBuf, links: usize, situation: String, joints: usize },
}

/// Why a `KEY=VALUE` assignment ([`BalanceSituation::set`]) was refused. Its text names the key;
/// [`SetError::flagged`] puts the command line's flag in front.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetError {
    #[error("`{0}`: expected KEY=VALUE")]
    NotAssignment(String),
    #[error("unknown key `{key}` (known here: {})", .known.join(", "))]
    UnknownKey { key: String, known: Vec<String> },
    #[error("{key}: expected a number, found `{found}`")]
    NotNumber { key: String, found: String },
    #[error("`{0}` is a group; name one of its fields")]
    Group(String),
    #[error("`{0}` cannot be set")]
    NotSettable(String),
    #[error("disturbance.kind: expected none, gaussian, rayleigh or uniform, found `{0}`")]
    DisturbanceKind(String),
    /// The value does not fit the field.
    #[error("{key}: {message}")]
    Invalid { key: String, message: String },
    /// The situation it makes fails its check.
    #[error("{key}={value}: {source}")]
    Check { key: String, value: String, source: SituationError },
}

impl SetError {
    /// The message after a flag (`--set`), as the command line prints it.
    pub fn flagged(&self, flag: &str) -> String {
        match self {
            SetError::UnknownKey { .. } | SetError::Group(_) | SetError::NotSettable(_) => format!("{flag}: {self}"),
            _ => format!("{flag} {self}"),
        }
    }
}

/// A situation file (`FILE.json`, checked), for the situation kinds' `load`; `presets` names
/// the built-in ones in the error for anything else.
pub(crate) fn load_file<S: serde::de::DeserializeOwned>(
    spec: &str,
    presets: &'static str,
    check: impl Fn(&S) -> Result<(), SituationError>,
) -> Result<S, SituationError> {
    if !spec.ends_with(".json") {
        return Err(SituationError::Unknown { name: spec.to_string(), presets });
    }
    let path = std::path::Path::new(spec);
    let text = crate::fuzzy::format::read_text(path)?;
    let s: S = serde_json::from_str(&text).map_err(|e| SituationError::Json {
        file: spec.to_string(),
        line: e.line(),
        message: e.to_string(),
    })?;
    check(&s).map_err(|e| SituationError::InFile { file: spec.to_string(), source: Box::new(e) })?;
    Ok(s)
}

/// The random force on the cart, drawn once per control sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Disturbance {
    None,
    /// N(0, σ²).
    Gaussian {
        sigma: f64,
    },
    /// Rayleigh with the given scale (positive, mean `scale·√(π/2)`).
    Rayleigh {
        scale: f64,
    },
    /// Uniform on `[low, high]`.
    Uniform {
        low: f64,
        high: f64,
    },
}

impl Disturbance {
    /// One draw.
    #[inline]
    pub fn sample(&self, rng: &mut impl Rng) -> f64 {
        match *self {
            Disturbance::None => 0.0,
            Disturbance::Gaussian { sigma } => Normal::new(0.0, sigma).map_or(0.0, |n| n.sample(rng)),
            // Inverse CDF: F⁻¹(p) = σ·√(−2 ln(1 − p)).
            Disturbance::Rayleigh { scale } => scale * (-2.0 * (1.0 - rng.random::<f64>()).ln()).sqrt(),
            Disturbance::Uniform { low, high } => low + (high - low) * rng.random::<f64>(),
        }
    }

    pub(crate) fn check(&self) -> Result<(), SituationError> {
        let ok = match *self {
            Disturbance::None => true,
            Disturbance::Gaussian { sigma } => sigma.is_finite() && sigma >= 0.0,
            Disturbance::Rayleigh { scale } => scale.is_finite() && scale >= 0.0,
            Disturbance::Uniform { low, high } => low.is_finite() && high.is_finite() && low <= high,
        };
        if ok { Ok(()) } else { Err(SituationError::Disturbance(*self)) }
    }
}

/// Initial state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Init {
    pub theta0_deg: f64,
    pub dtheta0: f64,
    pub z0: f64,
    pub dz0: f64,
}

/// What a situation is for. Design steps may use `nominal` and `design` situations; a
/// `contingency` is a test situation (S3, S4, R2, the arm's noisy ones) that no design step
/// sees. Any other value in a file is refused when it is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    Nominal,
    Design,
    Contingency,
}

impl Role {
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Nominal => "nominal",
            Role::Design => "design",
            Role::Contingency => "contingency",
        }
    }

    /// A test-only situation.
    pub fn is_test(self) -> bool {
        self == Role::Contingency
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Checks a run's length before it is run: at least one control sample of `ts` in `duration`,
/// and no more samples or integration steps of `dt` than [`crate::limits`] allow.
pub(crate) fn check_length(duration: f64, ts: f64, dt: f64) -> Result<(), SituationError> {
    use crate::limits::{MAX_SAMPLES, MAX_STEPS};
    if ts > duration * (1.0 + 1e-9) {
        return Err(SituationError::Duration(duration));
    }
    let (samples, steps) = ((duration / ts).round(), (duration / dt).round());
    if samples > MAX_SAMPLES as f64 || steps > MAX_STEPS as f64 {
        return Err(SituationError::TooLong { duration, samples, steps });
    }
    Ok(())
}

/// A control situation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BalanceSituation {
    pub name: String,
    /// `nominal`, `design` (may be used to build controllers) or `contingency` (test only).
    pub role: Role,
    #[serde(default)]
    pub description: String,
    pub plant: PlantParams,
    pub init: Init,
    pub disturbance: Disturbance,
    /// Delay of the control error (s): a whole number of control samples.
    pub delay: f64,
    /// Angle-sensor noise: `θ_meas = θ + sensor_noise·n`, `n ~ N(0, 1)`.
    pub sensor_noise: f64,
    /// Run length (s).
    pub duration: f64,
    /// Integration step (s).
    pub dt: f64,
    /// Control sample period (s): a whole number of integration steps.
    pub ts: f64,
    /// The pole has fallen beyond this angle (degrees).
    pub fail_theta_deg: f64,
}

impl BalanceSituation {
    /// The nominal plant with the paper's initial state, no disturbance, delay or noise.
    fn base(name: &str, role: Role, description: &str) -> BalanceSituation {
        BalanceSituation {
            name: name.into(),
            role,
            description: description.into(),
            plant: PlantParams::CartPole(CartPoleParams::default()),
            init: Init { theta0_deg: 10.0, dtheta0: 0.1, z0: 0.0, dz0: 0.0 },
            disturbance: Disturbance::None,
            delay: 0.0,
            sensor_noise: 0.0,
            duration: 20.0,
            dt: 0.001,
            ts: 0.005,
            fail_theta_deg: 45.0,
        }
    }

    /// The built-in situations S0–S4 (DESIGN §4).
    pub fn preset(name: &str) -> Option<BalanceSituation> {
        Some(match name {
            "S0" => BalanceSituation::base("S0", Role::Nominal, "nominal plant, no disturbance, delay or sensor noise"),
            "S1" => BalanceSituation {
                disturbance: Disturbance::Gaussian { sigma: 1.0 },
                ..BalanceSituation::base("S1", Role::Design, "design situation of KB1: Gaussian force, sigma 1 N")
            },
            "S2" => BalanceSituation {
                disturbance: Disturbance::Rayleigh { scale: 1.0 },
                ..BalanceSituation::base(
                    "S2",
                    Role::Design,
                    "design situation of KB2: Rayleigh force, scale 1 N (positive, biased)",
                )
            },
            "S3" => BalanceSituation {
                disturbance: Disturbance::Uniform { low: -2.0, high: 2.0 },
                delay: 0.03,
                sensor_noise: 0.015,
                ..BalanceSituation::base(
                    "S3",
                    Role::Contingency,
                    "test only: uniform force on [-2, 2] N, control-error delay 0.03 s, angle-sensor noise 0.015",
                )
            },
            "S4" => {
                let mut s = BalanceSituation {
                    disturbance: Disturbance::Gaussian { sigma: 1.5 },
                    delay: 0.02,
                    sensor_noise: 0.01,
                    ..BalanceSituation::base(
                        "S4",
                        Role::Contingency,
                        "test only: Gaussian force sigma 1.5 N, delay 0.02 s, sensor noise 0.01, pole m 0.2 kg, l 0.4 m, k 0.8, theta0 12 deg",
                    )
                };
                s.plant = PlantParams::CartPole(CartPoleParams { m: 0.2, l: 0.4, k: 0.8, ..CartPoleParams::default() });
                s.init.theta0_deg = 12.0;
                s
            }
            "R1" => BalanceSituation::robot(
                "R1",
                Role::Design,
                "robot, typical: initial angle 1 deg, the standard control delay 0.015 s, torque noise sigma 0.01 N m",
                1.0,
                0.015,
            ),
            "R2" => BalanceSituation::robot(
                "R2",
                Role::Contingency,
                "robot, test only: an unexpected initial angle of 5 deg (delay 0.015 s, torque noise sigma 0.01 N m)",
                5.0,
                0.015,
            ),
            "R3" => BalanceSituation::robot(
                "R3",
                Role::Contingency,
                "robot, test only: an unpredicted control delay of 0.035 s (initial angle 1 deg, torque noise sigma 0.01 N m)",
                1.0,
                0.035,
            ),
            _ => return None,
        })
    }

    /// The inverted-pendulum robot of Benchmarks 2 and 3 (paper §5 K–L): the paper's initial
    /// angles (1°, 5°) and control delays (0.015 s, 0.035 s), a small random motor torque.
    fn robot(name: &str, role: Role, description: &str, theta0_deg: f64, delay: f64) -> BalanceSituation {
        BalanceSituation {
            name: name.into(),
            role,
            description: description.into(),
            plant: PlantParams::Wip(WipParams::default()),
            init: Init { theta0_deg, dtheta0: 0.0, z0: 0.0, dz0: 0.0 },
            disturbance: Disturbance::Gaussian { sigma: 0.01 },
            delay,
            sensor_noise: 0.0,
            duration: 10.0,
            dt: 0.001,
            ts: 0.005,
            fail_theta_deg: 30.0,
        }
    }

    /// The cart-pole's preset names.
    pub const PRESETS: [&'static str; 5] = ["S0", "S1", "S2", "S3", "S4"];

    /// The robot's preset names.
    pub const ROBOT_PRESETS: [&'static str; 3] = ["R1", "R2", "R3"];

    /// A preset by name, or a JSON file.
    pub fn load(spec: &str) -> Result<BalanceSituation, SituationError> {
        if let Some(s) = BalanceSituation::preset(spec) {
            return Ok(s);
        }
        load_file(spec, "S0, S1, S2, S3, S4, the robot's R1, R2, R3", BalanceSituation::check)
    }

    /// Number of integration steps per control sample.
    pub fn substeps(&self) -> usize {
        (self.ts / self.dt).round() as usize
    }

    /// Number of control samples in the run.
    pub fn samples(&self) -> usize {
        (self.duration / self.ts).round() as usize
    }

    /// The control-error delay in samples.
    pub fn delay_samples(&self) -> usize {
        (self.delay / self.ts).round() as usize
    }

    /// Checks every field once, so the simulation loop never meets a bad value.
    pub fn check(&self) -> Result<(), SituationError> {
        self.plant.check()?;
        self.disturbance.check()?;
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(crate::plant::ParamError::NotPositive { field: name.to_string(), found: v })
            }
        };
        pos("dt", self.dt)?;
        pos("ts", self.ts)?;
        pos("duration", self.duration)?;
        pos("fail_theta_deg", self.fail_theta_deg)?;
        let whole = |v: f64| (v - v.round()).abs() < 1e-9 * v.abs().max(1.0);
        if !whole(self.ts / self.dt) || self.substeps() == 0 {
            return Err(SituationError::Substeps { ts: self.ts, dt: self.dt });
        }
        if !(self.delay.is_finite() && self.delay >= 0.0 && whole(self.delay / self.ts)) {
            return Err(SituationError::Delay { delay: self.delay, ts: self.ts });
        }
        if !(self.sensor_noise.is_finite() && self.sensor_noise >= 0.0) {
            return Err(
                crate::plant::ParamError::Negative { field: "sensor_noise".into(), found: self.sensor_noise }.into()
            );
        }
        check_length(self.duration, self.ts, self.dt)?;
        if self.delay >= self.duration {
            return Err(SituationError::DelayPastEnd { delay: self.delay, duration: self.duration });
        }
        let init = [self.init.theta0_deg, self.init.dtheta0, self.init.z0, self.init.dz0];
        if !init.iter().all(|v| v.is_finite()) {
            return Err(SituationError::NotFinite("init"));
        }
        Ok(())
    }

    /// The number at `KEY` (`delay`, `plant.m`, `init.theta0_deg`, …), as [`set`](Self::set)
    /// names fields; `None` when there is none.
    pub fn get(&self, key: &str) -> Option<f64> {
        get_field(self, key)
    }

    /// Applies `KEY=VALUE` (`plant.m=0.2`, `init.theta0_deg=5`, `delay=0.01`,
    /// `disturbance.sigma=2`, `disturbance.kind=uniform`, …), then checks the result.
    pub fn set(&mut self, assignment: &str) -> Result<(), SetError> {
        *self = set_field(self, assignment, BalanceSituation::check, switch_disturbance_kind)?;
        Ok(())
    }
}

/// After `disturbance.kind=VALUE`: the disturbance keeps the fields that kind needs, with zero
/// defaults (other keys leave `doc` as it is).
pub(crate) fn switch_disturbance_kind(key: &str, value: &str, doc: &mut serde_json::Value) -> Result<(), SetError> {
    if key != "disturbance.kind" {
        return Ok(());
    }
    let Some(d) = doc.get_mut("disturbance").and_then(|d| d.as_object_mut()) else { return Ok(()) };
    let needed: &[&str] = match value {
        "gaussian" => &["sigma"],
        "rayleigh" => &["scale"],
        "uniform" => &["low", "high"],
        "none" => &[],
        other => return Err(SetError::DisturbanceKind(other.to_string())),
    };
    d.retain(|k, _| k == "kind" || needed.contains(&k.as_str()));
    for f in needed {
        d.entry(f.to_string()).or_insert(serde_json::Value::from(0.0));
    }
    Ok(())
}

/// The number at `KEY` in a situation's JSON form: fields by name, joined with `.`; list
/// entries by their number from 1 (`init_q.3`). `None` when there is none.
pub(crate) fn get_field<T: serde::Serialize>(situation: &T, key: &str) -> Option<f64> {
    let doc = serde_json::to_value(situation).ok()?;
    key.split('.').try_fold(&doc, |v, part| step(v, part))?.as_f64()
}

/// Entry `part` of an object (by name) or a list (by its number from 1).
fn step<'v>(v: &'v serde_json::Value, part: &str) -> Option<&'v serde_json::Value> {
    match v {
        serde_json::Value::Array(a) => part.parse::<usize>().ok().filter(|&i| i >= 1).and_then(|i| a.get(i - 1)),
        _ => v.get(part),
    }
}

/// Sets the field at `key` of a situation's JSON form to `value` (a number where a number is,
/// a string where a string is); an unknown key names the keys known where it went astray.
pub(crate) fn assign(doc: &mut serde_json::Value, key: &str, value: &str) -> Result<(), SetError> {
    let mut slot = doc;
    let parts: Vec<&str> = key.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let known: Vec<String> = match &*slot {
            serde_json::Value::Object(o) => o.keys().cloned().collect(),
            serde_json::Value::Array(a) => (1..=a.len()).map(|k| k.to_string()).collect(),
            _ => Vec::new(),
        };
        let next = match slot {
            serde_json::Value::Object(o) => o.get_mut(*part),
            serde_json::Value::Array(a) => {
                part.parse::<usize>().ok().filter(|&k| k >= 1).and_then(move |k| a.get_mut(k - 1))
            }
            _ => None,
        };
        match next {
            Some(v) => slot = v,
            None => {
                let prefix = parts[..i].join(".");
                let list = known
                    .iter()
                    .map(|k| if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") })
                    .collect::<Vec<_>>();
                return Err(SetError::UnknownKey { key: key.to_string(), known: list });
            }
        }
    }
    *slot = match slot {
        serde_json::Value::Number(_) => serde_json::Value::from(
            value
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| SetError::NotNumber { key: key.to_string(), found: value.to_string() })?,
        ),
        serde_json::Value::String(_) => serde_json::Value::from(value),
        serde_json::Value::Object(_) | serde_json::Value::Array(_) => return Err(SetError::Group(key.to_string())),
        _ => return Err(SetError::NotSettable(key.to_string())),
    };
    Ok(())
}

/// `situation` with `KEY=VALUE` applied to its JSON form (fields as [`get_field`] names them;
/// numbers and strings can be set), `adjust` run on the document after the assignment (a kind
/// switch that brings its fields), and the result read back and `check`ed.
pub(crate) fn set_field<T: serde::Serialize + serde::de::DeserializeOwned>(
    situation: &T,
    assignment: &str,
    check: impl Fn(&T) -> Result<(), SituationError>,
    adjust: impl FnOnce(&str, &str, &mut serde_json::Value) -> Result<(), SetError>,
) -> Result<T, SetError> {
    let (key, value) = assignment.split_once('=').ok_or_else(|| SetError::NotAssignment(assignment.to_string()))?;
    let invalid = |e: serde_json::Error| SetError::Invalid { key: key.to_string(), message: e.to_string() };
    let mut doc = serde_json::to_value(situation).map_err(invalid)?;
    assign(&mut doc, key, value)?;
    adjust(key, value, &mut doc)?;
    let updated: T = serde_json::from_value(doc).map_err(invalid)?;
    check(&updated).map_err(|source| SetError::Check { key: key.into(), value: value.into(), source })?;
    Ok(updated)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_as_designed() {
        for name in BalanceSituation::PRESETS {
            let s = BalanceSituation::preset(name).unwrap();
            s.check().unwrap();
            assert_eq!(s.samples(), 4000);
            assert_eq!(s.substeps(), 5);
        }
        let s3 = BalanceSituation::preset("S3").unwrap();
        assert_eq!(s3.delay_samples(), 6);
        assert_eq!(s3.role, Role::Contingency);
        let s4 = BalanceSituation::preset("S4").unwrap();
        let p = s4.plant.cart_pole().unwrap();
        assert_eq!((p.m, p.l, p.k, s4.init.theta0_deg), (0.2, 0.4, 0.8, 12.0));
        for name in BalanceSituation::ROBOT_PRESETS {
            let s = BalanceSituation::preset(name).unwrap();
            s.check().unwrap();
            assert!(matches!(s.plant, crate::plant::PlantParams::Wip(_)));
        }
        let r = |n| BalanceSituation::preset(n).unwrap();
        assert_eq!((r("R1").delay_samples(), r("R2").delay_samples(), r("R3").delay_samples()), (3, 3, 7));
        assert_eq!((r("R1").init.theta0_deg, r("R2").init.theta0_deg, r("R3").init.theta0_deg), (1.0, 5.0, 1.0));
        assert_eq!((r("R1").role, r("R2").role), (Role::Design, Role::Contingency));
    }

    #[test]
    fn set_overrides_and_rejects() {
        let mut s = BalanceSituation::preset("S1").unwrap();
        s.set("plant.m=0.3").unwrap();
        assert_eq!(s.plant.cart_pole().unwrap().m, 0.3);
        s.set("init.theta0_deg=5").unwrap();
        s.set("delay=0.01").unwrap();
        assert_eq!(s.delay_samples(), 2);
        s.set("disturbance.kind=uniform").unwrap();
        s.set("disturbance.high=1").unwrap();
        assert_eq!(s.disturbance, Disturbance::Uniform { low: 0.0, high: 1.0 });
        assert!(s.set("plant.mass=1").unwrap_err().to_string().contains("unknown key `plant.mass`"));
        assert!(s.set("plant.m=heavy").unwrap_err().to_string().contains("expected a number"));
        assert!(s.set("delay=0.0123").unwrap_err().to_string().contains("whole number of control samples"));
        assert!(s.set("plant.m=-1").unwrap_err().to_string().contains("positive"));
        assert!(s.set("nokey").unwrap_err().to_string().contains("KEY=VALUE"));
    }
}
