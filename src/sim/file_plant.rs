//! A plant defined in a file ([`crate::plant::file`]) in its closed loop: its situations, one
//! run of a controller, the metrics and the report's row — a [`Catalogue`] like the built-in
//! plants', so every command serves it (`--plant FILE.json`).
//!
//! The loop is the cart-pole's (DESIGN §4 timing, [`super::rig`]): RK4 at `dt`; the
//! controller samples every `ts`, its command held and limited to `±limit`; the disturbance
//! drawn once per sample from the run's seed; the output measured with Gaussian noise from
//! the sensor stream, `delay` late. The controller regulates `output − set_point` to zero (its
//! error is `set_point − output`). A run fails when the failure condition holds after an
//! integration step, or diverges when the state or the output stops being finite; its metrics
//! then cover what ran. With the same arithmetic in the file, a run is the built-in's bit for
//! bit (`examples/plants/cartpole.json`).
//!
//! Situations are the file's (`situations`, in its order) or situation files of the same
//! fields: `name`, `role`, `description`, `plant` (parameter values by name; the rest keep the
//! file's), `init` (initial states by name), `disturbance`, `delay`, `sensor_noise`,
//! `duration`, `dt`, `ts`.

use std::path::Path;
use std::sync::Arc;

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;
use serde::ser::{SerializeMap, SerializeStruct, Serializer};

use super::plot::PlotError;
use super::record::{Fields, Record};
use super::rig::sensor_seed;
use super::run::{DiagnosticsRecorder, IntegratorKind, RunOutput, Trace, per_second};
use super::scenario::{
    Catalogue, Cell, Design, OneGate, Reporting, RunMetrics, Scenario, SimulateError, SituationKind,
};
use super::situation::{Disturbance, Role, SetError, SituationError};
use super::stats::{Comparison, Z95, mean_ci95, mean_sd, wilson};
use super::table::{ci, num, percent};
use crate::control::{
    Controller, ControllerError, ControllerSpec, Drives, GainSchedule, Gains, PidController, PidCore, SampleProbe,
};
use crate::plant::file::json::{Document, Json, Problems, Reader};
use crate::plant::file::{PlantModel, range_problem};
use crate::plant::{Plant, Rk4, StepOutcome};

/// What the world does in one run of a file plant.
#[derive(Clone)]
pub struct FileSituation {
    pub name: String,
    pub role: Role,
    pub description: String,
    /// The parameters' values, in the file's order.
    pub plant: Vec<f64>,
    /// The initial states, in the file's order.
    pub init: Vec<f64>,
    pub disturbance: Disturbance,
    /// Delay of the measurement (s): a whole number of control samples.
    pub delay: f64,
    /// σ of the Gaussian noise on the measured output.
    pub sensor_noise: f64,
    pub duration: f64,
    pub dt: f64,
    pub ts: f64,
    /// The input limit at these parameters.
    u_max: f64,
    model: Arc<PlantModel>,
}

impl std::fmt::Debug for FileSituation {
    /// Its fields, and its plant by name (the loop's debug form holds the whole model).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FileSituation")
            .field("name", &self.name)
            .field("role", &self.role)
            .field("description", &self.description)
            .field("plant", &self.plant)
            .field("init", &self.init)
            .field("disturbance", &self.disturbance)
            .field("delay", &self.delay)
            .field("sensor_noise", &self.sensor_noise)
            .field("duration", &self.duration)
            .field("dt", &self.dt)
            .field("ts", &self.ts)
            .field("model", &self.model.name)
            .finish()
    }
}

/// An ordered map of names to values, as JSON writes it.
struct Named<'a>(&'a [String], &'a [f64]);

impl Serialize for Named<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in self.0.iter().zip(self.1) {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl Serialize for FileSituation {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let params: Vec<String> = self.model.parameters.iter().map(|p| p.name.clone()).collect();
        let states: Vec<String> = self.model.states.iter().map(|p| p.name.clone()).collect();
        let mut st = s.serialize_struct("FileSituation", 11)?;
        st.serialize_field("name", &self.name)?;
        st.serialize_field("role", &self.role)?;
        st.serialize_field("description", &self.description)?;
        st.serialize_field("plant", &Named(&params, &self.plant))?;
        st.serialize_field("init", &Named(&states, &self.init))?;
        st.serialize_field("disturbance", &self.disturbance)?;
        st.serialize_field("delay", &self.delay)?;
        st.serialize_field("sensor_noise", &self.sensor_noise)?;
        st.serialize_field("duration", &self.duration)?;
        st.serialize_field("dt", &self.dt)?;
        st.serialize_field("ts", &self.ts)?;
        st.end()
    }
}

const SITUATION_FIELDS: [&str; 11] =
    ["name", "role", "description", "plant", "init", "disturbance", "delay", "sensor_noise", "duration", "dt", "ts"];

impl FileSituation {
    pub fn model(&self) -> &PlantModel {
        &self.model
    }

    /// The input limit at this situation's parameters.
    pub fn u_max(&self) -> f64 {
        self.u_max
    }

    fn substeps(&self) -> usize {
        (self.ts / self.step_dt()).round() as usize
    }

    /// The step the plant advances by: `dt`, or `ts` for a Co-Simulation FMU stepped once per
    /// sample.
    fn step_dt(&self) -> f64 {
        match &self.model.fmu {
            Some(f)
                if f.fmu.kind == crate::fmi::import::Kind::CoSimulation
                    && f.step == crate::plant::file::fmu::CsStep::Sample =>
            {
                self.ts
            }
            _ => self.dt,
        }
    }

    fn samples(&self) -> usize {
        (self.duration / self.ts).round() as usize
    }

    fn delay_samples(&self) -> usize {
        (self.delay / self.ts).round() as usize
    }

    /// Reads a situation of `model` at `path` of `r`'s document (problems recorded there).
    fn read(r: &mut Reader<'_>, j: &Json, path: &str, model: &Arc<PlantModel>) -> Option<FileSituation> {
        let before = r.problems.len();
        let f = r.fields(j, path, &SITUATION_FIELDS);
        if !f.is_object() {
            return None;
        }
        let required = |r: &mut Reader<'_>, key: &str| -> Option<f64> {
            match f.get(key) {
                Some(v) => r.number(v, &f.path(key)),
                None => {
                    r.problem(path, format!("no `{key}`"));
                    None
                }
            }
        };
        let optional = |r: &mut Reader<'_>, key: &str| f.get(key).map_or(Some(0.0), |v| r.number(v, &f.path(key)));
        let name = match f.get("name") {
            Some(v) => r.string(v, &f.path("name")),
            None => {
                r.problem(path, "no `name`");
                None
            }
        };
        let role = match f.get("role") {
            Some(Json::Str(s)) => match s.as_str() {
                "nominal" => Some(Role::Nominal),
                "design" => Some(Role::Design),
                "contingency" => Some(Role::Contingency),
                other => {
                    r.problem(&f.path("role"), format!("expected nominal, design or contingency, found `{other}`"));
                    None
                }
            },
            Some(other) => {
                r.problem(&f.path("role"), format!("expected nominal, design or contingency, found {}", other.kind()));
                None
            }
            None => {
                r.problem(path, "no `role` (nominal, design, or contingency for a test situation)");
                None
            }
        };
        let description = f.get("description").and_then(|v| r.string(v, &f.path("description"))).unwrap_or_default();
        let mut plant = model.defaults();
        if let Some(v) = f.get("plant") {
            let base = f.path("plant");
            for (k, x, p, occurrence) in r.members(v, &base) {
                let Some(x) = r.number(x, &p) else { continue };
                match model.parameter(k) {
                    Some(i) => match range_problem(&model.parameters[i], x) {
                        Some(why) => r.problem_at(&p, occurrence, why),
                        None => plant[i] = x,
                    },
                    None => r.problem_at(
                        &p,
                        occurrence,
                        format!(
                            "`{k}` is no parameter of the plant (its parameters: {})",
                            names(model.parameters.iter().map(|p| &p.name))
                        ),
                    ),
                }
            }
        }
        let mut init = model.initial();
        if let Some(v) = f.get("init") {
            let base = f.path("init");
            for (k, x, p, occurrence) in r.members(v, &base) {
                let Some(x) = r.number(x, &p) else { continue };
                match model.state(k) {
                    Some(i) => init[i] = x,
                    None => r.problem_at(
                        &p,
                        occurrence,
                        format!(
                            "`{k}` is no state of the plant (its states: {})",
                            names(model.states.iter().map(|s| &s.name))
                        ),
                    ),
                }
            }
        }
        let disturbance = match f.get("disturbance") {
            None => Some(Disturbance::None),
            Some(v) => match serde_json::from_value::<Disturbance>(v.to_value()) {
                Ok(d) => Some(d),
                Err(e) => {
                    r.problem(&f.path("disturbance"), e.to_string());
                    None
                }
            },
        };
        let (delay, sensor_noise) = (optional(r, "delay"), optional(r, "sensor_noise"));
        let (duration, dt, ts) = (required(r, "duration"), required(r, "dt"), required(r, "ts"));
        if r.problems.len() > before {
            return None;
        }
        let mut s = FileSituation {
            name: name?,
            role: role?,
            description,
            plant,
            init,
            disturbance: disturbance?,
            delay: delay?,
            sensor_noise: sensor_noise?,
            duration: duration?,
            dt: dt?,
            ts: ts?,
            u_max: f64::NAN,
            model: model.clone(),
        };
        for (field, message) in s.problems() {
            r.problem(&super::super::plant::file::json::join(path, &field), message);
        }
        if r.problems.len() > before {
            return None;
        }
        s.u_max = model.plant(&s.plant).limit();
        Some(s)
    }

    /// What is wrong with the situation's values, by field: the timing, the disturbance, the
    /// sensor noise, and what the model finds at its initial state.
    fn problems(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        let mut no = |field: &str, message: String| out.push((field.to_string(), message));
        for (field, v) in [("dt", self.dt), ("ts", self.ts), ("duration", self.duration)] {
            if !(v.is_finite() && v > 0.0) {
                no(field, format!("expected a positive number, found {v}"));
            }
        }
        if !(self.sensor_noise.is_finite() && self.sensor_noise >= 0.0) {
            no("sensor_noise", format!("expected a non-negative number, found {}", self.sensor_noise));
        }
        if let Err(e) = self.disturbance.check() {
            no("disturbance", e.to_string());
        }
        if self.model.disturbance.is_none() && self.disturbance != Disturbance::None {
            no("disturbance", "the plant has no disturbance input (declare `disturbance` in the plant file)".into());
        }
        if out.is_empty() {
            let whole = |v: f64| (v - v.round()).abs() < 1e-9 * v.abs().max(1.0);
            if !whole(self.ts / self.dt) || self.substeps() == 0 {
                out.push(("ts".into(), SituationError::Substeps { ts: self.ts, dt: self.dt }.to_string()));
            } else if !(self.delay.is_finite() && self.delay >= 0.0 && whole(self.delay / self.ts)) {
                out.push(("delay".into(), SituationError::Delay { delay: self.delay, ts: self.ts }.to_string()));
            } else if let Err(e) = super::situation::check_length(self.duration, self.ts, self.dt) {
                out.push(("duration".into(), e.to_string()));
            } else if self.delay >= self.duration {
                out.push((
                    "delay".into(),
                    SituationError::DelayPastEnd { delay: self.delay, duration: self.duration }.to_string(),
                ));
            }
        }
        for (field, message) in self.model.problems_at(&self.plant, &self.init) {
            out.push((format!("(the plant's {field})"), message));
        }
        out
    }

    /// Reads a situation file for `model`.
    pub fn load_file(path: &str, model: &Arc<PlantModel>) -> Result<FileSituation, SituationError> {
        let text = crate::fuzzy::format::read_text(Path::new(path))?;
        let doc = Document::parse(&text).map_err(|e| SituationError::Json {
            file: path.into(),
            line: e.line,
            message: e.message,
        })?;
        let mut r = Reader::new(&doc);
        let s = FileSituation::read(&mut r, &doc.root, "", model);
        match s {
            Some(s) if r.problems.is_empty() => Ok(s),
            _ => Err(SituationError::Problems(Problems { file: path.into(), list: r.problems }.to_string())),
        }
    }

    /// `KEY=VALUE` on one field (`plant.m=0.2`, `init.theta=0.1`, `delay=0.01`,
    /// `disturbance.sigma=2`, `disturbance.kind=uniform`, …), then checked.
    pub fn set(&mut self, assignment: &str) -> Result<(), SetError> {
        let (key, value) = assignment.split_once('=').ok_or_else(|| SetError::NotAssignment(assignment.to_string()))?;
        let mut doc =
            serde_json::to_value(&*self).map_err(|e| SetError::Invalid { key: key.into(), message: e.to_string() })?;
        super::situation::assign(&mut doc, key, value)?;
        super::situation::switch_disturbance_kind(key, value, &mut doc)?;
        let tree = Json::from_value(&doc);
        let d = Document::from_tree(tree);
        let mut r = Reader::new(&d);
        let back = FileSituation::read(&mut r, &d.root, "", &self.model);
        match back {
            Some(s) if r.problems.is_empty() => {
                *self = s;
                Ok(())
            }
            _ => {
                let message = r
                    .problems
                    .iter()
                    .map(|p| if p.path.is_empty() { p.message.clone() } else { format!("{}: {}", p.path, p.message) })
                    .collect::<Vec<_>>()
                    .join("; ");
                Err(SetError::Check { key: key.into(), value: value.into(), source: SituationError::Problems(message) })
            }
        }
    }
}

fn names<'a>(it: impl Iterator<Item = &'a String>) -> String {
    it.map(String::as_str).collect::<Vec<_>>().join(", ")
}

/// Why a run of a file plant failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    /// The failure condition held.
    Condition,
    /// The state or the output stopped being finite.
    Diverged,
    /// The plant's FMU returned an error (its message is the metrics' `fmu_error`).
    Fmu,
}

/// One run's metrics. The error is `output − set_point`.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct FileMetrics {
    /// ∫e² dt.
    pub ise: f64,
    /// ∫|e| dt.
    pub iae: f64,
    pub max_abs_error: f64,
    pub final_abs_error: f64,
    /// ∫u² dt of the limited command.
    pub control_effort: f64,
    /// The entropy terms' integrals, summed.
    pub entropy_plant: f64,
    /// ∫kd·ė² dt.
    pub entropy_controller: f64,
    pub failed: bool,
    pub failure: Option<Failure>,
    /// Time of failure, or the run's end (s).
    pub t_end: f64,
    /// |e| within the output's settle band over the last 20 % of the run (`None` without a
    /// band).
    pub settled: Option<bool>,
    /// Samples at which the controller gave no finite command (applied as 0).
    pub nan_commands: usize,
    pub no_rule_fraction: Vec<f64>,
    pub saturation_fraction: f64,
    pub gain_mean: Option<Gains>,
    pub gain_sd: Option<Gains>,
    pub gain_tv: Option<Gains>,
    pub qubit_bound_fraction: Option<f64>,
    /// What the plant's FMU said when it ended the run with an error.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fmu_error: Option<String>,
}

impl RunMetrics for FileMetrics {
    const TERMS: &'static [&'static str] = &["ise", "iae", "control_effort", "entropy_plant", "entropy_controller"];

    #[inline]
    fn term(&self, i: usize) -> f64 {
        match i {
            0 => self.ise,
            1 => self.iae,
            2 => self.control_effort,
            3 => self.entropy_plant,
            4 => self.entropy_controller,
            _ => unreachable!("metric {i} is not one of a file plant's {} terms", Self::TERMS.len()),
        }
    }

    fn failed(&self) -> bool {
        self.failed
    }

    fn t_end(&self) -> f64 {
        self.t_end
    }

    fn kp_variation(&self) -> Option<f64> {
        self.gain_tv.map(|g| g.kp)
    }
}

/// How much a run records besides its metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Detail {
    Metrics,
    Diagnostics,
    Trace,
}

/// A file plant in a situation, advanced one control sample at a time (as
/// [`super::rig::Rig`] advances the balancing plants): the measurement with its noise and
/// delay, the limited command, the disturbance drawn once per sample, the integration
/// sub-steps, the metrics and the failure checks. The closed-loop runner drives it from a
/// controller, the robot emulator from commands over the serial link; both see the same plant,
/// bit for bit. Nothing allocates after [`FileRig::new`].
pub struct FileRig<'s> {
    s: &'s FileSituation,
    plant: crate::plant::file::FilePlant<'s>,
    rk4: Rk4,
    dist_rng: StdRng,
    sensor_rng: StdRng,
    /// The last N+1 measured outputs and set-points.
    delay_line: Vec<(f64, f64)>,
    /// The last N+1 states of the model (N+1 rows of its states), delayed as the output is:
    /// what a controller that feeds the state back gets.
    state_line: Vec<f64>,
    x: Vec<f64>,
    input: Vec<f64>,
    obs: crate::plant::file::Observation,
    /// The error at the state, as the last step left it.
    e: f64,
    k: usize,
    t: f64,
    u: f64,
    m: FileMetrics,
    settle_max: f64,
}

impl<'s> FileRig<'s> {
    /// The plant at the situation's initial state; `seed` drives the disturbance and (on its
    /// own stream) the sensor noise.
    pub fn new(s: &'s FileSituation, seed: u64) -> Self {
        let model = s.model();
        let plant = model.plant(&s.plant);
        let mut x = vec![0.0; plant.state_len()];
        x[..model.states.len()].copy_from_slice(&s.init);
        plant.begin(&mut x);
        let obs = plant.observe(0.0, &x);
        let e = obs.output - obs.set_point;
        FileRig {
            s,
            rk4: Rk4::new(x.len()),
            input: vec![0.0; plant.input_len()],
            plant,
            dist_rng: StdRng::seed_from_u64(seed),
            sensor_rng: StdRng::seed_from_u64(sensor_seed(seed)),
            delay_line: vec![(0.0, 0.0); s.delay_samples() + 1],
            state_line: vec![0.0; (s.delay_samples() + 1) * model.states.len()],
            x,
            obs,
            e,
            k: 0,
            t: 0.0,
            u: 0.0,
            m: FileMetrics { max_abs_error: e.abs(), ..FileMetrics::default() },
            settle_max: 0.0,
        }
    }

    /// The time of the current sample (s).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.s.ts
    }

    /// The index of the current sample.
    pub fn sample(&self) -> usize {
        self.k
    }

    /// The true state (the model's states, then the integrated entropy terms).
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// The situation it runs.
    pub fn situation(&self) -> &FileSituation {
        self.s
    }

    /// The output, set-point and failure at the current sample's time.
    pub fn observation(&self) -> crate::plant::file::Observation {
        self.obs
    }

    /// The measurement the controller gets at this sample: output − set-point with sensor
    /// noise, from N samples ago (the first measurement, before that). Call once per sample
    /// (or [`FileRig::measure_output`] instead).
    pub fn measure(&mut self) -> f64 {
        let (y, r) = self.measure_output();
        y - r
    }

    /// The measured output with sensor noise and the set-point, from N samples ago (the first
    /// measurement, before that): what a controller that knows the set-point gets. Call once
    /// per sample (or [`FileRig::measure`] instead).
    pub fn measure_output(&mut self) -> (f64, f64) {
        let t = self.time();
        // The set-point at the sample's own time (the state is the last step's).
        self.obs = self.plant.observe(t, &self.x);
        let noise: f64 = if self.s.sensor_noise > 0.0 {
            self.s.sensor_noise * Distribution::<f64>::sample(&StandardNormal, &mut self.sensor_rng)
        } else {
            0.0
        };
        let measured = (self.obs.output + noise, self.obs.set_point);
        let (k, n) = (self.k, self.delay_line.len());
        let ns = self.s.model().states.len();
        if k == 0 {
            self.delay_line.iter_mut().for_each(|slot| *slot = measured);
            for row in self.state_line.chunks_exact_mut(ns.max(1)) {
                row.copy_from_slice(&self.x[..ns]);
            }
        }
        self.delay_line[k % n] = measured;
        self.state_line[(k % n) * ns..(k % n + 1) * ns].copy_from_slice(&self.x[..ns]);
        self.delay_line[(k + 1) % n]
    }

    /// The model's states at the sample [`FileRig::measure_output`] last measured (N samples
    /// ago, as the output), without sensor noise (which the situation puts on the output).
    pub fn measured_states(&self) -> &[f64] {
        let (n, ns) = (self.delay_line.len(), self.s.model().states.len());
        let at = (self.k + 1) % n;
        &self.state_line[at * ns..(at + 1) * ns]
    }

    /// The command the actuator applies: a non-finite one counts and becomes 0; then the limit.
    pub fn saturate(&mut self, u: f64) -> f64 {
        let u = if u.is_finite() {
            u
        } else {
            self.m.nan_commands += 1;
            0.0
        };
        u.clamp(-self.s.u_max, self.s.u_max)
    }

    /// Adds the controller's entropy production rate `kd·ė²` over this sample (when finite).
    pub fn add_controller_entropy(&mut self, rate: f64) {
        if rate.is_finite() {
            self.m.entropy_controller += rate * self.s.ts;
        }
    }

    /// Holds the (already limited) command `u` over one sample with this sample's
    /// disturbance; returns the failure if the run ended inside it.
    pub fn step(&mut self, u: f64) -> Option<Failure> {
        if self.m.failed {
            return self.m.failure;
        }
        let (s, dt) = (self.s, self.s.step_dt());
        let settle_from = 0.8 * s.duration;
        self.t = self.k as f64 * s.ts;
        self.u = u;
        self.input[0] = u;
        let d = s.disturbance.sample(&mut self.dist_rng);
        if let Some(slot) = self.input.get_mut(1) {
            *slot = d;
        }
        let m = &mut self.m;
        for j in 0..s.substeps() {
            let t0 = self.t + j as f64 * dt;
            let outcome = self.plant.advance(&mut self.rk4, t0, &mut self.x, &self.input, dt);
            let t1 = t0 + dt;
            if outcome != StepOutcome::Ok {
                let error = self.plant.fmu_error();
                let failure = if error.is_some() { Failure::Fmu } else { Failure::Diverged };
                (m.failed, m.failure, m.t_end, m.fmu_error) = (true, Some(failure), t0, error);
                return m.failure;
            }
            self.obs = self.plant.observe(t1, &self.x);
            let (e0, e1) = (self.e, self.obs.output - self.obs.set_point);
            if !e1.is_finite() {
                (m.failed, m.failure, m.t_end) = (true, Some(Failure::Diverged), t1);
                return m.failure;
            }
            m.ise += 0.5 * dt * (e0 * e0 + e1 * e1);
            m.iae += 0.5 * dt * (e0.abs() + e1.abs());
            m.control_effort += dt * u * u;
            m.max_abs_error = m.max_abs_error.max(e1.abs());
            if t1 >= settle_from - 1e-12 {
                self.settle_max = self.settle_max.max(e1.abs());
            }
            self.e = e1;
            if self.obs.failed {
                (m.failed, m.failure, m.t_end) = (true, Some(Failure::Condition), t1);
                return m.failure;
            }
        }
        self.t += s.ts;
        self.k += 1;
        None
    }

    /// The metrics so far (as the run's end would report them now) and the last applied
    /// command.
    pub fn finish(&self) -> (FileMetrics, f64) {
        let mut m = self.m.clone();
        if !m.failed {
            m.t_end = self.t;
        }
        let ns = self.s.model().states.len();
        m.final_abs_error = self.e.abs();
        m.entropy_plant = self.x[ns..].iter().sum();
        m.settled = self.s.model().output.settle_band.map(|band| !m.failed && self.settle_max <= band);
        (m, self.u)
    }
}

/// One run of `controller` (reset first) in `s`.
fn run(s: &FileSituation, controller: &mut dyn Controller, seed: u64, detail: Detail) -> RunOutput<FileMetrics> {
    let model = s.model();
    let ns = model.states.len();
    let mut rig = FileRig::new(s, seed);
    let u_max = s.u_max;
    controller.reset();
    let mut trace = (detail == Detail::Trace).then(|| {
        let mut columns = vec!["t".to_string()];
        columns.extend(model.states.iter().map(|st| st.name.clone()));
        columns.extend(["output".to_string(), "set_point".to_string(), model.input.name.clone()]);
        columns.extend(controller.signal_names());
        columns.push("saturated".into());
        let mut probe = SampleProbe::default();
        controller.probe(&mut probe);
        columns.extend((1..=probe.fired.len()).map(|i| format!("no_rule{i}")));
        Trace { columns, rows: Vec::with_capacity(s.samples() + 1) }
    });
    let row = |t: f64, x: &[f64], obs: &crate::plant::file::Observation, u: f64, signals: &[f64], fired: &[bool]| {
        let mut row = Vec::with_capacity(ns + 6 + signals.len() + fired.len());
        row.push(t);
        row.extend_from_slice(&x[..ns]);
        row.extend([obs.output, obs.set_point, u]);
        row.extend_from_slice(signals);
        row.push(f64::from(u8::from(u.abs() >= u_max)));
        row.extend(fired.iter().map(|&f| f64::from(u8::from(!f))));
        row
    };
    let mut signals = Vec::new();
    let mut u = [0.0f64];
    let mut diagnostics = (detail != Detail::Metrics).then(DiagnosticsRecorder::default);
    for _ in 0..s.samples() {
        let t = rig.time();
        // The PID's error is set-point − output: the same number as 0 − (output − set-point).
        let (y, r) = rig.measure_output();
        controller.set_reference(&[r]);
        controller.observe_state(rig.measured_states());
        controller.control(t, &[y], &mut u);
        let applied = rig.saturate(u[0]);
        if let Some(d) = diagnostics.as_mut() {
            d.record(controller, controller.pid_state().map(|(g, _)| g), &[applied], &[u_max]);
        }
        if let Some((kd, de)) = controller.kd_and_de() {
            rig.add_controller_entropy(kd * de * de);
        }
        if let Some(tr) = trace.as_mut() {
            controller.signals(&mut signals);
            let fired = diagnostics.as_ref().map_or(&[][..], |d| &d.probe().fired[..]);
            tr.rows.push(row(t, rig.state(), &rig.observation(), applied, &signals, fired));
        }
        if rig.step(applied).is_some() {
            break;
        }
    }
    let (mut m, last_u) = rig.finish();
    if let Some(d) = &diagnostics {
        let d = d.finish();
        m.no_rule_fraction = d.no_rule_fraction;
        m.saturation_fraction = d.saturation_fraction;
        m.gain_mean = d.gain_mean.first().copied();
        m.gain_sd = d.gain_sd.first().copied();
        m.gain_tv = d.gain_variation.first().map(|v| per_second(*v, m.t_end));
        m.qubit_bound_fraction = d.qubit_bound_fraction;
    }
    if let Some(tr) = trace.as_mut()
        && !m.failed
    {
        controller.signals(&mut signals);
        let fired = diagnostics.as_ref().map_or(&[][..], |d| &d.probe().fired[..]);
        tr.rows.push(row(m.t_end, rig.state(), &rig.observation(), last_u, &signals, fired));
    }
    RunOutput { metrics: m, trace }
}

/// Runs the controller `spec` describes in `s`; `mean-gains:SPEC` first runs SPEC with the
/// same seed, then a fixed PID at the time means of the gains SPEC applied.
pub fn simulate_spec(
    s: &FileSituation,
    spec: &ControllerSpec,
    seed: u64,
    record: bool,
) -> Result<RunOutput<FileMetrics>, ControllerError> {
    if let ControllerSpec::MeanGains { inner } = spec {
        let first = simulate_spec(s, inner, seed, false)?;
        let pid = spec.at_mean_gains(inner, first.metrics.gain_mean.into_iter().collect(), Drives::Loop)?;
        return simulate_spec(s, &pid, seed, record);
    }
    let detail = if record { Detail::Trace } else { Detail::Diagnostics };
    if let ControllerSpec::Lqr { weights, .. } = spec {
        let (design, linear) = file_lqr(s, weights)?;
        let r0 = design_set_point(&linear, s);
        let (x_eq, u_eq) = (design.x_eq.clone(), design.u_eq);
        let mut c = crate::control::lqr::LqrController::new(design, r0, s.u_max)
            .following(|r| crate::control::lqr::equilibrium(&linear, r, &x_eq, u_eq));
        return Ok(run(s, &mut c, seed, detail));
    }
    let mut c = spec.instantiate(s.ts, s.u_max)?;
    Ok(run(s, c.as_mut(), seed, detail))
}

/// A plant file's model as the LQR linearises it (DESIGN §3.5): its states (the entropy
/// integrals left at 0), its input with no disturbance, at `t = 0`, and its output.
pub struct FileLinear<'m> {
    plant: crate::plant::file::FilePlant<'m>,
    states: usize,
    entropy: usize,
    inputs: usize,
}

impl crate::control::lqr::Linearisable for FileLinear<'_> {
    fn states(&self) -> usize {
        self.states
    }

    fn f(&self, x: &[f64], u: f64, dx: &mut [f64]) {
        use crate::plant::Plant;
        let mut full = x.to_vec();
        full.resize(self.states + self.entropy, 0.0);
        let mut input = vec![0.0; self.inputs];
        input[0] = u;
        let mut d = vec![0.0; full.len()];
        self.plant.derivative(0.0, &full, &input, &mut d);
        dx.copy_from_slice(&d[..self.states]);
    }

    fn output(&self, x: &[f64]) -> f64 {
        let mut full = x.to_vec();
        full.resize(self.states + self.entropy, 0.0);
        self.plant.observe(0.0, &full).output
    }
}

/// The set-point a plant file's LQR is designed at: its value at `t = 0` on the nominal
/// parameters at the situation's initial state.
fn design_set_point(linear: &FileLinear<'_>, s: &FileSituation) -> f64 {
    let mut full = s.init.clone();
    full.resize(linear.states + linear.entropy, 0.0);
    linear.plant.observe(0.0, &full).set_point
}

/// A plant file's LQR for `s`: its model at the file's own parameter values (the nominal
/// plant, not the situation's), linearised at the equilibrium whose output is the set-point
/// at `t = 0` (searched from the situation's initial state), sampled every `s.ts`. A
/// Co-Simulation FMU has no derivatives to linearise.
pub fn file_lqr<'m>(
    s: &'m FileSituation,
    weights: &crate::control::lqr::LqrWeights,
) -> Result<(crate::control::lqr::LqrDesign, FileLinear<'m>), ControllerError> {
    let model = s.model();
    if model.fmu.as_ref().is_some_and(|f| f.fmu.kind == crate::fmi::import::Kind::CoSimulation) {
        return Err(ControllerError::NoLinearisation(format!("lqr:… on {} (a Co-Simulation FMU)", model.name)));
    }
    let names: Vec<&str> = model.states.iter().map(|st| st.name.as_str()).collect();
    crate::sim::run::check_weights(weights, &names)?;
    let plant = model.plant(&model.defaults());
    use crate::plant::Plant;
    let linear =
        FileLinear { inputs: plant.input_len(), plant, states: model.states.len(), entropy: model.entropy.len() };
    let r0 = design_set_point(&linear, s);
    let design = crate::control::lqr::LqrDesign::new(&linear, r0, &s.init, s.ts, weights)?;
    Ok((design, linear))
}

/// A file plant and its situations, under one PID.
#[derive(Debug, Clone)]
pub struct FileLoop {
    model: Arc<PlantModel>,
    situations: Vec<FileSituation>,
}

impl FileLoop {
    /// Reads a plant file and its situations; every problem of the file at once.
    pub fn read(path: &Path) -> Result<FileLoop, Problems> {
        let model = PlantModel::read(path)?;
        FileLoop::new(model)
    }

    /// An FMU as a plant (`--plant NAME.fmu[:me|:cs|:cs-sample]`): its interface (`kind`;
    /// `None`, Model Exchange when it has it) with the mapping it carries
    /// (`resources/qfi-plant.json`), else the one [`default_mapping`] makes.
    ///
    /// [`default_mapping`]: crate::plant::file::fmu::default_mapping
    pub fn from_fmu(
        path: &Path,
        kind: Option<crate::fmi::import::Kind>,
        step: Option<crate::plant::file::fmu::CsStep>,
    ) -> Result<FileLoop, Problems> {
        let file = path.display().to_string();
        let whole = |file: &str, message: String| Problems {
            file: file.to_string(),
            list: vec![crate::plant::file::json::Problem { line: None, path: String::new(), message }],
        };
        let fmu = crate::fmi::import::Fmu::open(path, kind).map_err(|e| {
            let m = e.to_string();
            whole(&file, m.strip_prefix(&format!("{file}: ")).unwrap_or(&m).to_string())
        })?;
        let (text, label) = match &fmu.qfi_plant {
            Some(t) => (t.clone(), format!("{file}/resources/qfi-plant.json")),
            None => (
                crate::plant::file::fmu::default_mapping(&fmu).map_err(|m| whole(&file, m))?,
                format!("{file} (qfi's mapping)"),
            ),
        };
        let embedded = crate::plant::file::fmu::Embedded { fmu, chosen: kind.is_some(), step };
        FileLoop::new(PlantModel::for_fmu(&text, &label, &embedded)?)
    }

    /// The loop of a model read from its file, its situations read and checked.
    pub fn new(model: PlantModel) -> Result<FileLoop, Problems> {
        let model = Arc::new(model);
        let doc = model.document();
        let mut r = Reader::new(doc);
        let mut situations: Vec<FileSituation> = Vec::new();
        for (j, path) in &model.situations {
            if let Some(s) = FileSituation::read(&mut r, j, path, &model) {
                if situations.iter().any(|o| o.name == s.name) {
                    r.problem(&format!("{path}.name"), format!("a second situation named `{}`", s.name));
                } else if s.name.ends_with(".json") || s.name.is_empty() {
                    r.problem(&format!("{path}.name"), "a situation's name may not be empty or end in .json");
                } else {
                    situations.push(s);
                }
            }
        }
        if !r.problems.is_empty() {
            return Err(Problems { file: model.file.clone(), list: r.problems });
        }
        Ok(FileLoop { model, situations })
    }

    pub fn model(&self) -> &PlantModel {
        &self.model
    }

    /// The file's situations, in its order.
    pub fn situations(&self) -> &[FileSituation] {
        &self.situations
    }
}

impl Scenario for FileLoop {
    type Situation = FileSituation;
    type Spec = ControllerSpec;
    type Metrics = FileMetrics;

    fn situation_name(s: &FileSituation) -> &str {
        &s.name
    }

    fn label(spec: &ControllerSpec) -> String {
        spec.label()
    }

    fn run(&self, s: &FileSituation, spec: &ControllerSpec, seed: u64) -> Result<FileMetrics, ControllerError> {
        Ok(simulate_spec(s, spec, seed, false)?.metrics)
    }

    fn duration(s: &FileSituation) -> f64 {
        s.duration
    }
}

impl Design for FileLoop {
    fn joints(_: &FileSituation) -> usize {
        1
    }

    fn sample_period(s: &FileSituation) -> f64 {
        s.ts
    }

    fn run_controller(&self, s: &FileSituation, controller: &mut dyn Controller, seed: u64) -> FileMetrics {
        run(s, controller, seed, Detail::Metrics).metrics
    }

    fn run_recorded(&self, s: &FileSituation, controller: &mut dyn Controller, seed: u64) -> RunOutput<FileMetrics> {
        run(s, controller, seed, Detail::Trace)
    }

    fn pid<'c, G: GainSchedule + 'c>(s: &FileSituation, schedules: Vec<G>, core: &PidCore) -> Box<dyn Controller + 'c> {
        let Some(g) = schedules.into_iter().next() else { unreachable!("a file plant has one PID") };
        Box::new(PidController::with_core(g, s.ts, s.u_max, core))
    }
}

/// Its QFI: one gate over every FC.
impl OneGate for FileLoop {}

/// One (situation, controller[, sweep value]) row of a file plant's report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FileRow {
    pub situation: String,
    pub controller: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<(String, f64)>,
    pub seeds: usize,
    pub failures: usize,
    pub failure_ci95: [f64; 2],
    /// Runs that settled (`None` without a settle band).
    pub settled: Option<usize>,
    /// Over the runs that did not fail (NaN when all failed), with the mean's 95 % interval.
    pub ise_mean: f64,
    pub ise_ci95: [f64; 2],
    pub iae_mean: f64,
    pub iae_ci95: [f64; 2],
    pub max_abs_error_mean: f64,
    pub entropy_plant_mean: f64,
    pub entropy_controller_mean: f64,
    pub control_effort_mean: f64,
    /// Means over all runs.
    pub no_rule_fraction_mean: Vec<f64>,
    pub saturation_fraction_mean: f64,
    pub gain_mean: Option<Gains>,
    pub gain_tv_mean: Option<Gains>,
    pub qubit_bound_fraction_mean: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<Comparison>,
    /// The units of the output and the input, for the table.
    #[serde(skip)]
    units: (String, String),
}

impl Reporting for FileLoop {
    type Row = FileRow;
    const COMPARED: &'static str = "ise";

    fn compared(m: &FileMetrics) -> f64 {
        m.ise
    }

    fn summarise(cell: Cell<'_, Self>, runs: &[FileMetrics], reference: Option<Comparison>) -> FileRow {
        let ok: Vec<&FileMetrics> = runs.iter().filter(|m| !m.failed).collect();
        let col = |f: fn(&FileMetrics) -> f64| -> Vec<f64> { ok.iter().map(|m| f(m)).collect() };
        let all = |f: &dyn Fn(&FileMetrics) -> f64| -> f64 { mean_sd(&runs.iter().map(f).collect::<Vec<_>>()).0 };
        let (ise, iae) = (col(|m| m.ise), col(|m| m.iae));
        let failures = runs.len() - ok.len();
        let pair = |(a, b): (f64, f64)| [a, b];
        let fcs = runs.iter().map(|m| m.no_rule_fraction.len()).max().unwrap_or(0);
        let gains = |f: fn(&FileMetrics) -> Option<Gains>| -> Option<Gains> {
            let v: Vec<Gains> = runs.iter().filter_map(f).collect();
            (!v.is_empty()).then(|| {
                let m = |g: fn(&Gains) -> f64| mean_sd(&v.iter().map(g).collect::<Vec<_>>()).0;
                Gains { kp: m(|g| g.kp), kd: m(|g| g.kd), ki: m(|g| g.ki) }
            })
        };
        let qubits: Vec<f64> = runs.iter().filter_map(|m| m.qubit_bound_fraction).collect();
        let model = cell.situation.model();
        FileRow {
            situation: cell.situation.name.clone(),
            controller: cell.spec.label(),
            sweep: cell.sweep.cloned(),
            seeds: runs.len(),
            failures,
            failure_ci95: pair(wilson(failures, runs.len(), Z95)),
            settled: model.output.settle_band.map(|_| runs.iter().filter(|m| m.settled == Some(true)).count()),
            ise_mean: mean_sd(&ise).0,
            ise_ci95: pair(mean_ci95(&ise)),
            iae_mean: mean_sd(&iae).0,
            iae_ci95: pair(mean_ci95(&iae)),
            max_abs_error_mean: mean_sd(&col(|m| m.max_abs_error)).0,
            entropy_plant_mean: mean_sd(&col(|m| m.entropy_plant)).0,
            entropy_controller_mean: mean_sd(&col(|m| m.entropy_controller)).0,
            control_effort_mean: mean_sd(&col(|m| m.control_effort)).0,
            no_rule_fraction_mean: (0..fcs)
                .map(|i| all(&|m: &FileMetrics| m.no_rule_fraction.get(i).copied().unwrap_or(f64::NAN)))
                .collect(),
            saturation_fraction_mean: all(&|m: &FileMetrics| m.saturation_fraction),
            gain_mean: gains(|m| m.gain_mean),
            gain_tv_mean: gains(|m| m.gain_tv),
            qubit_bound_fraction_mean: (!qubits.is_empty()).then(|| mean_sd(&qubits).0),
            reference,
            units: (model.output.unit.clone(), model.input.unit.clone()),
        }
    }

    fn markdown(rows: &[FileRow]) -> String {
        let sweep = rows.iter().find_map(|r| r.sweep.as_ref().map(|(k, _)| k.clone()));
        let reference = rows.iter().find_map(|r| r.reference.as_ref().map(|c| c.controller.clone()));
        let (y, u) = rows.first().map_or((String::new(), String::new()), |r| r.units.clone());
        let unit = |u: &str, power: &str| if u.is_empty() { String::new() } else { format!(" ({u}{power}·s)") };
        let mut s = String::new();
        if let Some(k) = &sweep {
            s.push_str(&format!("| {k} "));
        }
        s.push_str(&format!(
            "| situation | controller | failures | failure rate [95 % CI] | settled | ISE{} [95 % CI] | IAE{} [95 % CI] | max \\|e\\| | entropy plant | entropy controller | effort{} | no rule fired | saturated | kp TV (1/s) | qubits at 0 or 1 |",
            unit(&y, "²"),
            unit(&y, ""),
            unit(&u, "²")
        ));
        if let Some(r) = &reference {
            s.push_str(&format!(" vs {} |", super::table::cell(r)));
        }
        s.push('\n');
        if sweep.is_some() {
            s.push_str("|---");
        }
        s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        s.push_str(if reference.is_some() { "---|\n" } else { "\n" });
        for r in rows {
            if let Some((_, v)) = &r.sweep {
                s.push_str(&format!("| {v} "));
            }
            let no_rule = if r.no_rule_fraction_mean.is_empty() {
                "—".to_string()
            } else {
                r.no_rule_fraction_mean.iter().map(|&f| percent(f)).collect::<Vec<_>>().join(", ")
            };
            s.push_str(&format!(
                "| {} | {} | {}/{} | {}–{} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                super::table::cell(&r.situation),
                super::table::cell(&r.controller),
                r.failures,
                r.seeds,
                percent(r.failure_ci95[0]),
                percent(r.failure_ci95[1]),
                r.settled.map_or("—".into(), |n| format!("{n}/{}", r.seeds)),
                ci(r.ise_mean, r.ise_ci95, 5),
                ci(r.iae_mean, r.iae_ci95, 5),
                num(r.max_abs_error_mean, 4),
                num(r.entropy_plant_mean, 4),
                num(r.entropy_controller_mean, 4),
                num(r.control_effort_mean, 3),
                no_rule,
                percent(r.saturation_fraction_mean),
                r.gain_tv_mean.map_or("—".into(), |g| num(g.kp, 1)),
                r.qubit_bound_fraction_mean.map_or("—".into(), percent),
            ));
            match (&reference, &r.reference) {
                (None, _) => {}
                (Some(_), None) => s.push_str(" reference |"),
                (Some(_), Some(c)) => s.push_str(&format!(" {} |", super::table::versus(c, "ISE"))),
            }
            s.push('\n');
        }
        s.push_str("\ne is the output minus its set-point. ISE and IAE: means over the runs that did not fail, with the mean's 95 % interval (Student's t); failure rate: the 95 % Wilson interval; settled: |e| within the output's settle band over the last 20 % of the run. Diagnostics (means over all runs): the fraction of samples at which each FC fired no rule, the fraction with |u| at its limit, the applied kp's total variation per second, and the QFI gate's qubits with probability 0 or 1.");
        if reference.is_some() {
            s.push_str(" Against the reference, on the same seeds: Fisher's exact test on failures, Mann–Whitney U on the ISE of the seeds both kept up, two-sided; `better` or `worse` only where p < 0.05.");
        }
        s.push('\n');
        s
    }
}

impl Catalogue for FileLoop {
    const COMPARED_HEADING: (&'static str, &'static str) = ("ISE", "output²·s");

    fn compared_unit(&self) -> String {
        let y = &self.model.output.unit;
        if y.is_empty() { "output²·s".into() } else { format!("{y}²·s") }
    }

    fn situation(&self, name: &str) -> Result<FileSituation, SituationError> {
        if let Some(s) = self.situations.iter().find(|s| s.name == name) {
            return Ok(s.clone());
        }
        if !name.ends_with(".json") {
            return Err(SituationError::UnknownOf {
                name: name.to_string(),
                presets: self.situations.iter().map(|s| s.name.clone()).collect::<Vec<_>>().join(", "),
            });
        }
        FileSituation::load_file(name, &self.model)
    }

    fn situation_kind(_: &FileSituation) -> SituationKind {
        SituationKind::File
    }

    fn description(s: &FileSituation) -> &str {
        &s.description
    }

    fn role(s: &FileSituation) -> Role {
        s.role
    }

    fn set(s: &mut FileSituation, assignment: &str) -> Result<(), SetError> {
        s.set(assignment)
    }

    fn get(s: &FileSituation, key: &str) -> Option<f64> {
        super::situation::get_field(s, key)
    }

    fn drives(_: &FileSituation) -> Drives {
        Drives::Loop
    }

    fn simulate(
        &self,
        s: &FileSituation,
        spec: &ControllerSpec,
        seed: u64,
        record: bool,
        integrator: IntegratorKind,
    ) -> Result<RunOutput<FileMetrics>, SimulateError> {
        if integrator != IntegratorKind::Rk4 {
            return Err(SimulateError::OnlyRk4("file plant"));
        }
        Ok(simulate_spec(s, spec, seed, record)?)
    }

    fn lqr(
        &self,
        s: &FileSituation,
        weights: &crate::control::lqr::LqrWeights,
    ) -> Result<(crate::control::lqr::LqrDesign, Vec<String>), ControllerError> {
        let (design, _) = file_lqr(s, weights)?;
        Ok((design, s.model().states.iter().map(|st| st.name.clone()).collect()))
    }

    fn to_record(m: &FileMetrics) -> Vec<f64> {
        let failure = match m.failure {
            None => 0.0,
            Some(Failure::Condition) => 1.0,
            Some(Failure::Diverged) => 2.0,
            Some(Failure::Fmu) => 3.0,
        };
        Record::new()
            .nums(&[
                m.ise,
                m.iae,
                m.max_abs_error,
                m.final_abs_error,
                m.control_effort,
                m.entropy_plant,
                m.entropy_controller,
            ])
            .flag(m.failed)
            .num(failure)
            .num(m.t_end)
            .opt_num(m.settled.map(|b| f64::from(u8::from(b))))
            .count(m.nan_commands)
            .list(&m.no_rule_fraction)
            .num(m.saturation_fraction)
            .opt_gains(m.gain_mean)
            .opt_gains(m.gain_sd)
            .opt_gains(m.gain_tv)
            .opt_num(m.qubit_bound_fraction)
            .into_vec()
    }

    fn from_record(r: &[f64]) -> Option<FileMetrics> {
        let mut f = Fields::new(r);
        let m = FileMetrics {
            ise: f.num()?,
            iae: f.num()?,
            max_abs_error: f.num()?,
            final_abs_error: f.num()?,
            control_effort: f.num()?,
            entropy_plant: f.num()?,
            entropy_controller: f.num()?,
            failed: f.flag()?,
            failure: match f.num()? {
                0.0 => None,
                1.0 => Some(Failure::Condition),
                2.0 => Some(Failure::Diverged),
                3.0 => Some(Failure::Fmu),
                _ => return None,
            },
            t_end: f.num()?,
            settled: match f.opt_num()? {
                None => None,
                Some(0.0) => Some(false),
                Some(1.0) => Some(true),
                Some(_) => return None,
            },
            nan_commands: f.count()?,
            no_rule_fraction: f.list()?,
            saturation_fraction: f.num()?,
            gain_mean: f.opt_gains()?,
            gain_sd: f.opt_gains()?,
            gain_tv: f.opt_gains()?,
            qubit_bound_fraction: f.opt_num()?,
            // A record keeps the failure, not the FMU's words.
            fmu_error: None,
        };
        f.end(m)
    }

    fn record_problem(m: &FileMetrics, spec: &ControllerSpec) -> Option<String> {
        let mut c = super::record::Checks::new()
            .nonneg("ise", m.ise)
            .nonneg("iae", m.iae)
            .nonneg("max_abs_error", m.max_abs_error)
            .nonneg("final_abs_error", m.final_abs_error)
            .nonneg("control_effort", m.control_effort)
            .finite("entropy_plant", m.entropy_plant)
            .finite("entropy_controller", m.entropy_controller)
            .nonneg("t_end", m.t_end)
            .fraction("saturation_fraction", m.saturation_fraction)
            .holds(m.failed == m.failure.is_some(), || "a failure flag without its kind (or a kind without it)".into())
            .holds(!(m.failed && m.settled == Some(true)), || "a run both failed and settled".into())
            .holds(m.gain_sd.is_some() == m.gain_mean.is_some() && m.gain_tv.is_some() == m.gain_mean.is_some(), || {
                "gain means without their spreads or variations".into()
            })
            .controller(spec, &m.no_rule_fraction, m.qubit_bound_fraction, m.gain_mean.is_some());
        if let Some(g) = &m.gain_mean {
            c = c.gains("gain_mean", g, false);
        }
        for g in m.gain_sd.iter().chain(&m.gain_tv) {
            c = c.gains("gain_sd/gain_tv", g, true);
        }
        c.problem()
    }

    fn gains_document(gains: &[Gains], core: &PidCore, provenance: serde_json::Value) -> serde_json::Value {
        let Some(g) = gains.first() else { unreachable!("a file plant has one PID") };
        serde_json::to_value(crate::control::GainsFile::new(*g, core, provenance)).unwrap_or_default()
    }

    fn summary(title: &str, s: &FileSituation, m: &FileMetrics) -> String {
        let model = s.model();
        let status = match m.failure {
            Some(Failure::Condition) => {
                format!("FAILED (the failure condition held) at t = {:.3} s; metrics cover the run up to then", m.t_end)
            }
            Some(Failure::Diverged) => {
                format!("FAILED (diverged) at t = {:.3} s; metrics cover the run up to then", m.t_end)
            }
            Some(Failure::Fmu) => format!(
                "FAILED (the plant's FMU: {}) at t = {:.3} s; metrics cover the run up to then",
                m.fmu_error.as_deref().unwrap_or("an error"),
                m.t_end
            ),
            None => format!(
                "ran {:.3} s{}",
                m.t_end,
                match m.settled {
                    Some(true) => ", settled",
                    Some(false) => ", not settled",
                    None => "",
                }
            ),
        };
        let (y, u) = (&model.output.unit, &model.input.unit);
        format!(
            "{title}: {status}\n  ISE {:.6} {y}²·s  IAE {:.6} {y}·s  max |e| {:.6} {y}  final |e| {:.6} {y}\n  effort {:.4} {u}²·s  entropy plant {:.6}  controller {:.6}\n",
            m.ise, m.iae, m.max_abs_error, m.final_abs_error, m.control_effort, m.entropy_plant, m.entropy_controller
        )
    }

    fn figure_note(m: &FileMetrics) -> String {
        match m.failure {
            Some(_) => format!(" (failed at {:.1} s)", m.t_end),
            None => String::new(),
        }
    }

    fn plot_run(path: &Path, title: &str, s: &FileSituation, label: &str, trace: &Trace) -> Result<(), PlotError> {
        FileLoop::figure(path, title, s, &[(label.to_string(), trace.clone())])
    }

    /// The output, the command and kp of every run.
    fn figure(path: &Path, title: &str, s: &FileSituation, runs: &[(String, Trace)]) -> Result<(), PlotError> {
        let model = s.model();
        let with = |what: &str, unit: &str| if unit.is_empty() { what.to_string() } else { format!("{what} ({unit})") };
        let y = with("output", &model.output.unit);
        let u = with(&model.input.name, &model.input.unit);
        let mut panels = vec![("output", y.as_str()), (model.input.name.as_str(), u.as_str())];
        if runs.iter().any(|(_, t)| t.columns.iter().any(|c| c == "kp")) {
            panels.push(("kp", "kp"));
        }
        super::plot::plot_overlay(path, title, runs, &panels)
    }
}
