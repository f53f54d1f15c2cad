//! A plant file whose equations are an FMU's (`"fmu": {"file": "plant.fmu", …}`): the FMU's
//! continuous states (Model Exchange) or real outputs (Co-Simulation) are the plant's states,
//! its real parameters are the plant's parameters (a situation sets them: `plant.NAME=`), the
//! file's `input` and `disturbance` name two of its real inputs, and the rest of the file —
//! its own parameters, definitions, output, failure, entropy and situations — is a plant
//! file's.
//!
//! Model Exchange: qfi's RK4 integrates the FMU's derivatives, the FMU told of every completed
//! step (an event it asks for there is handled at that step's end: qfi locates no event
//! inside a step). Co-Simulation: the FMU integrates itself, stepped at the integrator's `dt`
//! (`"step": "dt"`, the default) or once per control sample (`"step": "sample"`); the
//! command and the disturbance are held over each step.

use std::path::Path;
use std::sync::Arc;

use super::json::{Json, Reader};
use super::{Parameter, State};
use crate::fmi::description::{Causality, Type, Variability};
use crate::fmi::import::{Fmu, FmuError, Instance, Kind};

/// How a Co-Simulation FMU is stepped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CsStep {
    /// At the situation's integration step `dt`.
    Dt,
    /// Once per control sample `ts`, with its own solver inside.
    Sample,
}

/// An FMU opened for a mapping of its own (its `resources/qfi-plant.json`, or the one qfi
/// makes for it): the interface and the step `--plant NAME.fmu:me|cs|cs-sample` chose, which
/// override the mapping's.
#[derive(Debug, Clone)]
pub struct Embedded {
    pub fmu: Arc<Fmu>,
    /// The interface was chosen (else the mapping's `interface`, if any, applies).
    pub chosen: bool,
    pub step: Option<CsStep>,
}

/// What a plant file takes from its FMU.
#[derive(Debug)]
pub struct Plan {
    pub fmu: Arc<Fmu>,
    pub step: CsStep,
    /// The FMU's real parameters as the plant's, each with its value reference.
    pub parameters: Vec<(Parameter, u32)>,
    /// Its continuous states (Model Exchange) or real outputs (Co-Simulation) as the plant's
    /// states, each with its value reference.
    pub states: Vec<(State, u32)>,
}

/// The FMU a plant runs, and how its variables map.
#[derive(Debug)]
pub struct FmuSource {
    pub fmu: Arc<Fmu>,
    pub step: CsStep,
    /// Per plant parameter, the FMU's value reference it sets (`None`: a parameter of the
    /// file's own).
    pub parameter_vr: Vec<Option<u32>>,
    /// Co-Simulation: the outputs that are the plant's states.
    pub state_vr: Vec<u32>,
    pub input_vr: u32,
    pub disturbance_vr: Option<u32>,
    /// Model Exchange: call `fmi2CompletedIntegratorStep` after each step.
    pub completed_step: bool,
}

/// An FMU variable's name as a plant file's name: letters, digits and `_` (`der(x)` →
/// `der_x_`, `body.v` → `body_v`), and `fmu_` before a name the grammar reserves (`t`, `e`,
/// `pi`, a function's: `fmu_t`).
pub fn symbol(name: &str) -> String {
    let mut s: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' }).collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    if super::reserved(&s).is_some() {
        s.insert_str(0, "fmu_");
    }
    s
}

/// Reads the `fmu` member at `path` of a plant file named `file`: opens the FMU (`embedded`:
/// the one whose `resources/qfi-plant.json` this file is), and takes its parameters and states
/// (their values from an instance initialised at the FMU's defaults). `None` with the
/// problems recorded.
pub fn read_block(r: &mut Reader<'_>, j: &Json, file: &str, embedded: Option<&Embedded>) -> Option<Plan> {
    let g = r.fields(j, "fmu", &["file", "interface", "step"]);
    if !g.is_object() {
        return None;
    }
    let kind = match g.get("interface") {
        None => None,
        Some(Json::Str(s)) if s == "model-exchange" => Some(Kind::ModelExchange),
        Some(Json::Str(s)) if s == "co-simulation" => Some(Kind::CoSimulation),
        Some(other) => {
            r.problem(
                "fmu.interface",
                format!("expected \"model-exchange\" or \"co-simulation\", found {}", super::show(other)),
            );
            return None;
        }
    };
    let step = match g.get("step") {
        _ if embedded.is_some_and(|e| e.step.is_some()) => embedded.and_then(|e| e.step).unwrap_or(CsStep::Dt),
        None => CsStep::Dt,
        Some(Json::Str(s)) if s == "dt" => CsStep::Dt,
        Some(Json::Str(s)) if s == "sample" => CsStep::Sample,
        Some(other) => {
            r.problem("fmu.step", format!("expected \"dt\" or \"sample\", found {}", super::show(other)));
            return None;
        }
    };
    let fmu = match (embedded, g.get("file")) {
        (Some(e), None) => match kind {
            Some(k) if !e.chosen && k != e.fmu.kind => match Fmu::open(Path::new(&e.fmu.file), Some(k)) {
                Ok(f) => f,
                Err(e) => {
                    r.problem("fmu", e.to_string());
                    return None;
                }
            },
            _ => e.fmu.clone(),
        },
        (Some(_), Some(_)) => {
            r.problem("fmu.file", "the FMU's own mapping names no other FMU (leave `file` out)");
            return None;
        }
        (None, Some(f)) => {
            let name = r.string(f, "fmu.file")?;
            let base = Path::new(file).parent().unwrap_or(Path::new(""));
            let path = base.join(&name);
            match Fmu::open(&path, kind) {
                Ok(f) => f,
                Err(e) => {
                    r.problem("fmu.file", e.to_string());
                    return None;
                }
            }
        }
        (None, None) => {
            r.problem("fmu", "no `file` (the FMU, relative to this file)");
            return None;
        }
    };
    let md = &fmu.description;
    let mut parameters = Vec::new();
    for v in &md.variables {
        if let (
            Causality::Parameter,
            Variability::Fixed | Variability::Tunable,
            Type::Real { start, unit, min, max, .. },
        ) = (v.causality, v.variability, &v.kind)
        {
            let p = Parameter {
                name: symbol(&v.name),
                value: start.unwrap_or(f64::NAN),
                unit: unit.clone().unwrap_or_default(),
                description: v.description.clone(),
                min: *min,
                max: *max,
            };
            parameters.push((p, v.value_reference));
        }
    }
    let states: Vec<(State, u32)> = match fmu.kind {
        Kind::ModelExchange => md.states.iter().map(|&(x, _)| declared_state(&md.variables[x])).collect(),
        Kind::CoSimulation => {
            md.outputs.iter().map(|&o| &md.variables[o]).filter(|v| v.is_real()).map(declared_state).collect()
        }
    };
    if states.is_empty() {
        r.problem(
            "fmu",
            match fmu.kind {
                Kind::ModelExchange => {
                    "the FMU has no continuous state (Model Exchange needs one; try \"interface\": \"co-simulation\")"
                }
                Kind::CoSimulation => "the FMU has no real output (Co-Simulation's states are its outputs)",
            },
        );
        return None;
    }
    initial_values(r, Plan { fmu, step, parameters, states })
}

fn declared_state(v: &crate::fmi::description::ScalarVariable) -> (State, u32) {
    let s = State {
        name: symbol(&v.name),
        initial: v.real_start().unwrap_or(f64::NAN),
        unit: v.unit().unwrap_or_default().to_string(),
        description: v.description.clone(),
    };
    (s, v.value_reference)
}

/// The states' and parameters' values after an initialisation at the FMU's defaults.
fn initial_values(r: &mut Reader<'_>, mut plan: Plan) -> Option<Plan> {
    let run = || -> Result<(Vec<f64>, Vec<f64>), FmuError> {
        let mut inst = Instance::new(&plan.fmu, "qfi-probe")?;
        inst.initialize(0.0, &[], &[])?;
        let mut x = vec![0.0; plan.states.len()];
        match plan.fmu.kind {
            Kind::ModelExchange => inst.continuous_states(&mut x)?,
            Kind::CoSimulation => {
                let vr: Vec<u32> = plan.states.iter().map(|(_, vr)| *vr).collect();
                inst.get_real(&vr, &mut x)?;
            }
        }
        let vr: Vec<u32> = plan.parameters.iter().map(|(_, vr)| *vr).collect();
        let mut p = vec![0.0; vr.len()];
        inst.get_real(&vr, &mut p)?;
        Ok((x, p))
    };
    match run() {
        Ok((x, p)) => {
            for ((s, _), v) in plan.states.iter_mut().zip(x) {
                s.initial = v;
            }
            for ((d, _), v) in plan.parameters.iter_mut().zip(p) {
                d.value = v;
            }
            Some(plan)
        }
        Err(e) => {
            r.problem("fmu", format!("{}: {e}", plan.fmu.file));
            None
        }
    }
}

/// One run's instance of a plant's FMU, its parameters set.
pub struct Run {
    inst: Instance,
    inputs: Vec<u32>,
    values: Vec<f64>,
    state_vr: Vec<u32>,
}

impl std::fmt::Debug for Run {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Run({:?})", self.inst)
    }
}

impl Run {
    /// An instance of `src`'s FMU with the plant's `params` set, initialised at time 0; for
    /// Co-Simulation, the states' start values set to `init` where it differs from
    /// `defaults` (the FMU's own).
    pub fn new(
        src: &FmuSource,
        params: &[f64],
        with_disturbance: bool,
        init: Option<(&[f64], &[f64])>,
    ) -> Result<Run, FmuError> {
        let mut inst = Instance::new(&src.fmu, "qfi")?;
        let mut vr = Vec::new();
        let mut values = Vec::new();
        for (p, v) in src.parameter_vr.iter().zip(params) {
            if let Some(p) = p {
                vr.push(*p);
                values.push(*v);
            }
        }
        if let Some((init, defaults)) = init {
            for ((&x, &d), &r) in init.iter().zip(defaults).zip(&src.state_vr) {
                if x.to_bits() != d.to_bits() {
                    vr.push(r);
                    values.push(x);
                }
            }
        }
        let mut inputs = vec![src.input_vr];
        if let (Some(d), true) = (src.disturbance_vr, with_disturbance) {
            inputs.push(d);
        }
        vr.extend(&inputs);
        values.extend(inputs.iter().map(|_| 0.0));
        inst.initialize(0.0, &vr, &values)?;
        let n = inputs.len();
        Ok(Run { inst, inputs, values: vec![0.0; n], state_vr: src.state_vr.clone() })
    }

    /// Model Exchange: the derivatives at (`t`, `x`) with the inputs `u`.
    #[inline]
    pub fn derivatives(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<(), FmuError> {
        let n = self.inputs.len();
        self.values[..n].copy_from_slice(&u[..n]);
        self.inst.derivatives(t, x, &self.inputs, &self.values, dx)
    }

    /// Model Exchange: a step completed at (`t`, `x`).
    pub fn completed(&mut self, t: f64, x: &mut [f64]) -> Result<(), FmuError> {
        self.inst.completed_step(t, x)
    }

    /// Co-Simulation: the outputs that are the states, into `x`.
    pub fn outputs(&mut self, x: &mut [f64]) -> Result<(), FmuError> {
        let vr = std::mem::take(&mut self.state_vr);
        let r = self.inst.get_real(&vr, x);
        self.state_vr = vr;
        r
    }

    /// Co-Simulation: one step of `h` from `t` with the inputs `u`, the outputs into `x`.
    #[inline]
    pub fn step(&mut self, t: f64, h: f64, u: &[f64], x: &mut [f64]) -> Result<(), FmuError> {
        let n = self.inputs.len();
        self.values[..n].copy_from_slice(&u[..n]);
        let (inputs, values) = (std::mem::take(&mut self.inputs), std::mem::take(&mut self.values));
        let r = self.inst.set_real(&inputs, &values);
        self.inputs = inputs;
        self.values = values;
        r?;
        self.inst.do_step(t, h)?;
        self.outputs(x)
    }
}

/// Whether the FMU runs at `params` from the state `init`: an instance initialised there,
/// then one derivative (Model Exchange) or one step of its default size (Co-Simulation).
pub fn probe(
    src: &FmuSource,
    params: &[f64],
    init: &[f64],
    defaults: &[f64],
    with_disturbance: bool,
) -> Result<(), FmuError> {
    let mut run = Run::new(src, params, with_disturbance, Some((init, defaults)))?;
    let u = [0.0, 0.0];
    match src.fmu.kind {
        Kind::ModelExchange => {
            let mut dx = vec![0.0; init.len()];
            run.derivatives(0.0, init, &u, &mut dx)?;
            if let Some(i) = dx.iter().position(|v| !v.is_finite()) {
                return Err(FmuError(format!(
                    "the derivative of its state {} is {} at the initial state",
                    i + 1,
                    dx[i]
                )));
            }
            Ok(())
        }
        Kind::CoSimulation => {
            let h = src.fmu.description.default_experiment.step_size.filter(|h| *h > 0.0).unwrap_or(1e-3);
            let mut x = vec![0.0; src.state_vr.len()];
            run.step(0.0, h, &u, &mut x)
        }
    }
}

/// The mapping qfi makes for an FMU that carries none: the control input is its real input
/// named `u`, else its first; the disturbance its one other real input, if it has exactly
/// one; the output its first real output that is a state (else its first state); the limit
/// the input's `max` (or `-min`), else a parameter `u_max`; one nominal situation over the
/// default experiment (its stop time, else 10 s; its step, else 1 ms; a 5-ms sample). Why
/// not, when the FMU does not say enough.
pub fn default_mapping(fmu: &Fmu) -> Result<String, String> {
    use serde_json::json;
    let md = &fmu.description;
    let inputs: Vec<&crate::fmi::description::ScalarVariable> =
        md.variables.iter().filter(|v| v.causality == Causality::Input && v.is_real()).collect();
    let input =
        inputs.iter().find(|v| v.name == "u").or_else(|| inputs.first()).ok_or("the FMU has no real input to drive")?;
    let others: Vec<_> = inputs.iter().filter(|v| v.name != input.name).collect();
    let disturbance = (others.len() == 1).then(|| others[0]);
    let states: Vec<&crate::fmi::description::ScalarVariable> = match fmu.kind {
        Kind::ModelExchange => md.states.iter().map(|&(x, _)| &md.variables[x]).collect(),
        Kind::CoSimulation => md.outputs.iter().map(|&o| &md.variables[o]).filter(|v| v.is_real()).collect(),
    };
    let output = md
        .outputs
        .iter()
        .map(|&o| &md.variables[o])
        .find(|v| states.iter().any(|s| s.name == v.name))
        .or_else(|| states.first().copied())
        .ok_or("the FMU has no state or real output to regulate")?;
    let limit = match &input.kind {
        Type::Real { max: Some(hi), min, .. } if *hi > 0.0 && hi.is_finite() => {
            json!(min.map_or(*hi, |lo| hi.max(-lo)))
        }
        _ => match md.variables.iter().find(|v| v.name == "u_max" && v.causality == Causality::Parameter) {
            Some(_) => json!("u_max"),
            None => {
                return Err(format!(
                    "the input `{}` has no limit (no max attribute, no parameter u_max): name the FMU in a plant file with the limit, {{\"format\": \"qfi-plant\", \"version\": 1, \"fmu\": {{\"file\": …}}, \"input\": {{\"name\": \"{}\", \"limit\": …}}, …}} (README, FMI)",
                    input.name, input.name
                ));
            }
        },
    };
    let e = md.default_experiment;
    let start = e.start_time.unwrap_or(0.0);
    let duration = e.stop_time.map(|t| t - start).filter(|d| *d > 0.0).unwrap_or(10.0);
    let dt = e.step_size.filter(|h| *h > 0.0 && *h <= 0.005).unwrap_or(0.001);
    let ts = dt * (0.005 / dt).round().max(1.0);
    let mut doc = json!({
        "format": "qfi-plant",
        "version": 1,
        "name": md.model_name,
        "description": format!("{} (the mapping qfi makes for an FMU that carries none)", md.description),
        "fmu": {},
        "input": {"name": input.name, "limit": limit, "unit": input.unit().unwrap_or_default()},
        "output": {"signal": symbol(&output.name), "set_point": 0, "unit": output.unit().unwrap_or_default()},
        "situations": [{
            "name": "nominal",
            "role": "nominal",
            "description": "the FMU's default experiment, no disturbance, delay or sensor noise",
            "duration": duration,
            "dt": dt,
            "ts": ts
        }]
    });
    if let Some(d) = disturbance {
        doc["disturbance"] = json!({"name": d.name, "unit": d.unit().unwrap_or_default()});
    }
    Ok(serde_json::to_string_pretty(&doc).unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::symbol;

    #[test]
    fn fmu_names_become_plant_file_names() {
        assert_eq!(symbol("theta"), "theta");
        assert_eq!(symbol("der(theta)"), "der_theta_");
        assert_eq!(symbol("body.frame_a.r_0[1]"), "body_frame_a_r_0_1_");
        assert_eq!(symbol("2x"), "_2x");
        assert_eq!(symbol("t"), "fmu_t");
        assert_eq!(symbol("e"), "fmu_e");
        assert_eq!(symbol("sin"), "fmu_sin");
    }
}
