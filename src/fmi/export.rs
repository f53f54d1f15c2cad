//! qfi's controllers as FMI 2.0 Co-Simulation FMUs: an FC alone ([`Slave::fc`]: its inputs
//! in, its outputs out, a static map), a whole fuzzy PID ([`Slave::fuzzy_pid`]) or the whole
//! QFI controller ([`Slave::qfi`]): the control error in, the command and the gains out,
//! sampled every `ts`, the limit `u_max` a tunable parameter.
//!
//! The FMU's C is the module `kb export-c` or `gate export-c` writes (or the fuzzy PID's, from
//! the same pieces), `qfi_fmu_model.h` binding its values to value references, and
//! `qfi_fmi2_cs.c`, the interface, the same in every FMU. It is compiled by the host's C
//! compiler into `binaries/linux64/ID.so` and shipped in `sources/` as well (FMI 2.0's source
//! FMU: `fmpy compile` or any C99 compiler rebuilds it on another platform).
//!
//! The command is clipped in the interface, not in the module: the module is generated with
//! the largest double as its limit (its clip then only makes a NaN command 0, as qfi does),
//! and the interface clips to the parameter `u_max`. Clipping twice so is clipping once.

use std::fmt::Write;

use crate::pid_core::{AntiWindup, PidCore};

pub use super::description::{Causality, Variability};
use super::{PLATFORM, xml_attr, xml_real};
use crate::codegen::{CModule, ExportError, Real, c_string};
use crate::fuzzy::Engine;
use crate::gate::GateConfig;

/// One real variable of an exported FMU; its value reference is its position.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    pub name: String,
    pub description: String,
    pub causality: Causality,
    pub variability: Variability,
    /// Its start value; `None` for an output the FMU calculates from its inputs.
    pub start: Option<f64>,
    pub unit: Option<String>,
    /// Where the value lives: a C lvalue over the model `m`.
    c: String,
    /// For a parameter, a C condition on the value `v` that must hold, and what it expects.
    check: Option<(String, String)>,
}

impl Variable {
    fn new(name: &str, description: &str, causality: Causality, variability: Variability, c: String) -> Variable {
        Variable {
            name: name.into(),
            description: description.into(),
            causality,
            variability,
            start: Some(0.0),
            unit: None,
            c,
            check: None,
        }
    }

    fn start(mut self, start: Option<f64>) -> Variable {
        self.start = start;
        self
    }

    fn unit(mut self, unit: &str) -> Variable {
        self.unit = Some(unit.into());
        self
    }

    /// The kind the interface checks a `fmi2SetReal` by (`Q_INPUT`, …).
    fn kind(&self) -> &'static str {
        match (self.causality, self.variability) {
            (Causality::Input, _) => "Q_INPUT",
            (Causality::Output, _) => "Q_OUTPUT",
            (Causality::Parameter, Variability::Tunable) => "Q_TUNABLE",
            (Causality::Parameter, _) => "Q_FIXED",
            (Causality::Local, Variability::Constant) => "Q_CONSTANT",
            (Causality::Local | Causality::CalculatedParameter | Causality::Independent, _) => "Q_LOCAL",
        }
    }
}

/// A controller ready to be built as an FMU.
#[derive(Debug, Clone, PartialEq)]
pub struct Slave {
    /// The model identifier: the library's name and the C module's prefix.
    pub identifier: String,
    pub model_name: String,
    pub description: String,
    pub variables: Vec<Variable>,
    /// The sample period of a sampled controller; `None` for a static map.
    pub sample_period: Option<f64>,
    module: CModule,
    /// The fields of `q_model`, and the bodies of `q_model_start` and `q_model_sample`.
    fields: String,
    start: String,
    sample: String,
}

/// The name of a variable of an FC's: its own, or `in.NAME`/`out.NAME` when the KB names an
/// input and an output alike.
fn fc_variable_name(kb: &Engine, name: &str, output: bool) -> String {
    let both = kb.inputs.iter().any(|v| v.name == name) && kb.outputs.iter().any(|v| v.name == name);
    match (both, output) {
        (false, _) => name.to_string(),
        (true, false) => format!("in.{name}"),
        (true, true) => format!("out.{name}"),
    }
}

/// The sampled controllers' common variables after the command and gains: the chain's
/// derivative and integral, the limit and the period.
fn chain_variables(u_max: f64, ts: f64) -> Vec<Variable> {
    use Causality::*;
    use Variability::*;
    let mut limit = Variable::new(
        "u_max",
        "the command's limit: u is clipped to [-u_max, u_max]",
        Parameter,
        Tunable,
        "m->u_max".into(),
    )
    .start(Some(u_max));
    limit.check = Some(("isfinite(v) && v > 0.0".into(), "expected a positive finite limit".into()));
    vec![
        Variable::new("de", "the filtered derivative of e at the last sample (Tf = 0.05 s)", Local, Discrete, "m->s.de".into()),
        Variable::new("ie", "the integral of e at the last sample (rectangle rule)", Local, Discrete, "m->s.ie".into()),
        limit,
        Variable::new(
            "ts",
            "the sample period the controller was generated for (its filter, integral and gate windows are built on it); the FMU samples at every multiple of it",
            Local,
            Constant,
            "m->ts".into(),
        )
        .start(Some(ts))
        .unit("s"),
    ]
}

/// The checks both sampled controllers share.
fn check_sampling(identifier: &str, ts: f64, u_max: f64) -> Result<(), ExportError> {
    if !crate::codegen::is_c_identifier(identifier) {
        return Err(ExportError::Name(identifier.into()));
    }
    if !(ts.is_finite() && ts > 0.0) {
        return Err(ExportError::Unsupported(format!("ts {ts}: expected a positive sample period")));
    }
    if !(u_max.is_finite() && u_max > 0.0) {
        return Err(ExportError::Unsupported(format!("u_max {u_max}: expected a positive finite limit")));
    }
    Ok(())
}

/// The sample of a controller module `id` with input `e`: its step at the measurement `0 − e`
/// (the module computes `e = 0 − y`), the command clipped to the parameter. With an anti-windup
/// the module's own limit is the parameter too (the anti-windup acts where u is clipped).
fn sampled_step(id: &str, core: &PidCore) -> String {
    let limit = if core.anti_windup != AntiWindup::None { "    m->s.u_max = m->u_max;\n" } else { "" };
    format!(
        "{limit}    double raw = {id}_step(&m->s, 0.0 - m->e);\n    m->u = raw < -m->u_max ? -m->u_max : (raw > m->u_max ? m->u_max : raw);\n"
    )
}

impl Slave {
    /// The FC `kb` alone: its inputs in, its outputs out, computed whenever an input changes.
    pub fn fc(kb: &Engine, identifier: &str, real: Real) -> Result<Slave, ExportError> {
        let module = crate::codegen::kb::export(kb, Some(identifier), real)?;
        let (ni, no) = (kb.inputs.len(), kb.outputs.len());
        let mut variables = Vec::new();
        for (i, v) in kb.inputs.iter().enumerate() {
            let mid: f64 = 0.5 * (v.min + v.max);
            let start = if mid.is_finite() { mid } else { 0.0 };
            variables.push(
                Variable::new(
                    &fc_variable_name(kb, &v.name, false),
                    &format!("input `{}` of the KB (range [{}, {}])", v.name, v.min, v.max),
                    Causality::Input,
                    Variability::Continuous,
                    format!("m->in[{i}]"),
                )
                .start(Some(start)),
            );
        }
        for (j, v) in kb.outputs.iter().enumerate() {
            variables.push(
                Variable::new(
                    &fc_variable_name(kb, &v.name, true),
                    &format!("output `{}` of the KB (range [{}, {}])", v.name, v.min, v.max),
                    Causality::Output,
                    Variability::Continuous,
                    format!("m->out[{j}]"),
                )
                .start(None),
            );
        }
        let mut start = String::new();
        for (i, v) in variables.iter().take(ni).enumerate() {
            let _ = writeln!(start, "    m->in[{i}] = {};", Real::Double.lit(v.start.unwrap_or(0.0)));
        }
        let _ = writeln!(start, "    for (j = 0; j < {no}; j++) m->out[j] = NAN;");
        Ok(Slave {
            identifier: identifier.into(),
            model_name: format!("qfi FC {}", kb.name),
            description: format!(
                "The fuzzy controller `{}` ({ni} inputs, {no} outputs) as qfi evaluates it, generated by qfi {}",
                kb.name,
                env!("CARGO_PKG_VERSION")
            ),
            variables,
            sample_period: None,
            module,
            fields: format!("    double in[{ni}];\n    double out[{no}];\n"),
            start: format!("    int j;\n{start}"),
            sample: format!("    {identifier}_eval(m->in, m->out);\n"),
        })
    }

    /// The whole fuzzy PID over the FC `kb`, sampled every `ts` (s), its command limited to
    /// `±u_max` (the parameter's start).
    pub fn fuzzy_pid(
        kb: &Engine,
        identifier: &str,
        ts: f64,
        u_max: f64,
        core: &PidCore,
        real: Real,
    ) -> Result<Slave, ExportError> {
        check_sampling(identifier, ts, u_max)?;
        let module = crate::codegen::fuzzy_pid::export(kb, identifier, ts, f64::MAX, core, real)?;
        let mut variables = command_variables();
        variables.extend(chain_variables(u_max, ts));
        Ok(Slave {
            identifier: identifier.into(),
            model_name: format!("qfi fuzzy PID {}", kb.name),
            description: format!(
                "The fuzzy PID over the FC `{}`, sampled every {ts} s, generated by qfi {}",
                kb.name,
                env!("CARGO_PKG_VERSION")
            ),
            variables,
            sample_period: Some(ts),
            module,
            fields: sampled_fields(identifier),
            start: sampled_start(identifier, u_max, ts),
            sample: sampled_step(identifier, core),
        })
    }

    /// The whole QFI controller over the FCs `kbs` fused by `config`, sampled every `ts` (s),
    /// its command limited to `±u_max` (the parameter's start).
    pub fn qfi(
        config: &GateConfig,
        kbs: &[&Engine],
        identifier: &str,
        ts: f64,
        u_max: f64,
        core: &PidCore,
        real: Real,
    ) -> Result<Slave, ExportError> {
        check_sampling(identifier, ts, u_max)?;
        let module = crate::codegen::gate::export(config, kbs, identifier, ts, f64::MAX, core, real)?;
        let mut variables = command_variables();
        for (k, kb) in kbs.iter().enumerate() {
            for (g, gain) in ["kp", "kd", "ki"].iter().enumerate() {
                variables.push(Variable::new(
                    &format!("fc{}_{gain}", k + 1),
                    &format!("FC {} (`{}`)'s {gain} at the last sample, before the gate", k + 1, kb.name),
                    Causality::Output,
                    Variability::Discrete,
                    format!("m->s.fc[{k}][{g}]"),
                ));
            }
        }
        variables.extend(chain_variables(u_max, ts));
        let names: Vec<&str> = kbs.iter().map(|k| k.name.as_str()).collect();
        Ok(Slave {
            identifier: identifier.into(),
            model_name: format!("qfi QFI controller {}", names.join(" + ")),
            description: format!(
                "The QFI controller over {} FCs ({}), {:?} correlation, sampled every {ts} s, generated by qfi {}",
                kbs.len(),
                names.join(", "),
                config.correlation,
                env!("CARGO_PKG_VERSION")
            ),
            variables,
            sample_period: Some(ts),
            module,
            fields: sampled_fields(identifier),
            start: sampled_start(identifier, u_max, ts),
            sample: sampled_step(identifier, core),
        })
    }

    /// A sampled controller's variables with units: the error's `e` (e.g. `rad`) and the
    /// command's `u` (e.g. `N`); the gains, the derivative and the integral get theirs from
    /// them (`N/rad`, `N.s/rad`, `N/(rad.s)`, `rad/s`, `rad.s`).
    pub fn with_units(mut self, e: &str, u: &str) -> Slave {
        for v in &mut self.variables {
            let name = v.name.as_str();
            let gain = name.rsplit('_').next().unwrap_or(name);
            v.unit = match (name, gain) {
                ("e", _) => Some(e.to_string()),
                ("u" | "u_max", _) => Some(u.to_string()),
                ("de", _) => Some(format!("{e}/s")),
                ("ie", _) => Some(format!("{e}.s")),
                (_, "kp") => Some(format!("{u}/{e}")),
                (_, "kd") => Some(format!("{u}.s/{e}")),
                (_, "ki") => Some(format!("{u}/({e}.s)")),
                _ => v.unit.take(),
            };
        }
        self
    }

    /// `qfi_fmu_model.h`: the model the interface runs, with `guid`.
    fn model_header(&self, guid: &str) -> String {
        let id = &self.identifier;
        let mut h = String::new();
        let _ = writeln!(
            h,
            "/* qfi_fmu_model.h: the model of the FMU `{id}` for qfi_fmi2_cs.c, generated by qfi {}; do not edit. */",
            env!("CARGO_PKG_VERSION")
        );
        let _ = writeln!(h, "#ifndef QFI_FMU_MODEL_H\n#define QFI_FMU_MODEL_H\n");
        let _ = writeln!(h, "#include <math.h>\n#include \"{id}.h\"\n");
        let _ = writeln!(h, "#define Q_GUID {}", c_string(guid));
        match self.sample_period {
            Some(ts) => {
                let _ = writeln!(h, "#define Q_SAMPLED 1\n#define Q_TS {}", Real::Double.lit(ts));
                let _ = writeln!(
                    h,
                    "/* The module `{id}` is generated with the largest double as its limit: u is clipped\n * to the parameter u_max here. */"
                );
            }
            None => {
                let _ = writeln!(h, "#define Q_SAMPLED 0");
            }
        }
        let _ = writeln!(h, "#define Q_REALS {}\n", self.variables.len());
        let _ = writeln!(h, "enum {{ Q_INPUT, Q_OUTPUT, Q_FIXED, Q_TUNABLE, Q_LOCAL, Q_CONSTANT }};\n");
        let _ = writeln!(h, "typedef struct {{\n{}}} q_model;\n", self.fields);
        let kinds: Vec<&str> = self.variables.iter().map(Variable::kind).collect();
        let _ = writeln!(h, "static const unsigned char q_kind[Q_REALS] = {{{}}};", kinds.join(", "));
        let names: Vec<String> = self.variables.iter().map(|v| c_string(&v.name)).collect();
        let _ = writeln!(h, "static const char *const q_names[Q_REALS] = {{{}}};\n", names.join(", "));
        let _ = writeln!(h, "static void q_model_start(q_model *m) {{\n{}}}\n", self.start);
        let _ = writeln!(h, "static void q_model_sample(q_model *m) {{\n{}}}\n", self.sample);
        let _ = writeln!(h, "static double *q_model_real(q_model *m, unsigned int vr) {{\n    switch (vr) {{");
        for (vr, v) in self.variables.iter().enumerate() {
            let _ = writeln!(h, "    case {vr}: return &{};", v.c);
        }
        let _ = writeln!(h, "    default: return NULL;\n    }}\n}}\n");
        let _ = writeln!(h, "static const char *q_model_check(unsigned int vr, double v) {{");
        let _ = writeln!(h, "    switch (vr) {{");
        for (vr, v) in self.variables.iter().enumerate() {
            if let Some((cond, why)) = &v.check {
                let _ = writeln!(h, "    case {vr}:\n        if (!({cond})) return {};\n        break;", c_string(why));
            }
        }
        let _ = writeln!(h, "    default: break;\n    }}\n    (void)v;\n    return NULL;\n}}\n");
        let _ = writeln!(h, "#endif");
        h
    }

    /// The files of `sources/`, in the archive's order: the module, the model, the interface.
    fn sources(&self, guid: &str) -> Vec<(String, String)> {
        let id = &self.identifier;
        vec![
            (format!("{id}.c"), self.module.source.clone()),
            (format!("{id}.h"), self.module.header.clone()),
            ("qfi_fmu_model.h".into(), self.model_header(guid)),
            ("qfi_fmi2_cs.c".into(), super::FMI2_CS_SOURCE.into()),
            ("qfi_fmi2.h".into(), super::FMI2_HEADER.into()),
        ]
    }

    /// `modelDescription.xml`, with `guid`.
    pub fn model_description(&self, guid: &str) -> String {
        let id = &self.identifier;
        let mut x = String::new();
        let _ = writeln!(x, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>");
        let _ = writeln!(x, "<fmiModelDescription");
        let _ = writeln!(x, "  fmiVersion=\"2.0\"");
        let _ = writeln!(x, "  modelName=\"{}\"", xml_attr(&self.model_name));
        let _ = writeln!(x, "  guid=\"{}\"", xml_attr(guid));
        let _ = writeln!(x, "  description=\"{}\"", xml_attr(&self.description));
        let _ = writeln!(x, "  generationTool=\"qfi {}\"", env!("CARGO_PKG_VERSION"));
        let _ = writeln!(x, "  variableNamingConvention=\"flat\"");
        let _ = writeln!(x, "  numberOfEventIndicators=\"0\">");
        let _ = writeln!(x, "  <CoSimulation");
        let _ = writeln!(x, "    modelIdentifier=\"{}\"", xml_attr(id));
        for (attribute, value) in [
            ("canHandleVariableCommunicationStepSize", "true"),
            ("canInterpolateInputs", "false"),
            ("maxOutputDerivativeOrder", "0"),
            ("canRunAsynchronuously", "false"),
            ("canBeInstantiatedOnlyOncePerProcess", "false"),
            ("canNotUseMemoryManagementFunctions", "true"),
            ("canGetAndSetFMUstate", "true"),
            ("canSerializeFMUstate", "true"),
            ("providesDirectionalDerivative", "false"),
        ] {
            let _ = writeln!(x, "    {attribute}=\"{value}\"");
        }
        let _ = writeln!(x, "    needsExecutionTool=\"false\">");
        let _ = writeln!(x, "    <SourceFiles>");
        let _ = writeln!(x, "      <File name=\"{}.c\"/>", xml_attr(id));
        let _ = writeln!(x, "      <File name=\"qfi_fmi2_cs.c\"/>");
        let _ = writeln!(x, "    </SourceFiles>");
        let _ = writeln!(x, "  </CoSimulation>");
        let mut units: Vec<&str> = self.variables.iter().filter_map(|v| v.unit.as_deref()).collect();
        units.sort_unstable();
        units.dedup();
        if !units.is_empty() {
            let _ = writeln!(x, "  <UnitDefinitions>");
            for u in units {
                match base_unit(u) {
                    Some(base) => {
                        let _ =
                            writeln!(x, "    <Unit name=\"{}\">\n      <BaseUnit {base}/>\n    </Unit>", xml_attr(u));
                    }
                    None => {
                        let _ = writeln!(x, "    <Unit name=\"{}\"/>", xml_attr(u));
                    }
                }
            }
            let _ = writeln!(x, "  </UnitDefinitions>");
        }
        let _ = writeln!(x, "  <LogCategories>");
        let _ = writeln!(x, "    <Category name=\"logStatusError\" description=\"errors (always logged)\"/>");
        let _ = writeln!(x, "    <Category name=\"logAll\" description=\"everything\"/>");
        let _ = writeln!(x, "  </LogCategories>");
        match self.sample_period {
            Some(ts) => {
                let _ = writeln!(x, "  <DefaultExperiment startTime=\"0.0\" stepSize=\"{}\"/>", xml_real(ts));
            }
            None => {
                let _ = writeln!(x, "  <DefaultExperiment startTime=\"0.0\"/>");
            }
        }
        let _ = writeln!(x, "  <ModelVariables>");
        for (vr, v) in self.variables.iter().enumerate() {
            let _ = writeln!(x, "    <!-- index {} -->", vr + 1);
            let _ = write!(
                x,
                "    <ScalarVariable name=\"{}\" valueReference=\"{vr}\" description=\"{}\" causality=\"{}\" variability=\"{}\"",
                xml_attr(&v.name),
                xml_attr(&v.description),
                v.causality.name(),
                v.variability.name()
            );
            if v.causality != Causality::Input {
                let _ = write!(x, " initial=\"{}\"", if v.start.is_some() { "exact" } else { "calculated" });
            }
            let _ = writeln!(x, ">");
            let _ = write!(x, "      <Real");
            if let Some(u) = &v.unit {
                let _ = write!(x, " unit=\"{}\"", xml_attr(u));
            }
            if let Some(s) = v.start {
                let _ = write!(x, " start=\"{}\"", xml_real(s));
            }
            let _ = writeln!(x, "/>\n    </ScalarVariable>");
        }
        let _ = writeln!(x, "  </ModelVariables>");
        let index = |c: Causality| -> Vec<usize> {
            self.variables.iter().enumerate().filter(|(_, v)| v.causality == c).map(|(i, _)| i + 1).collect()
        };
        let inputs = index(Causality::Input);
        // A static map's outputs follow its inputs at once; a sampled controller's only
        // through a step.
        let depends = match self.sample_period {
            Some(_) => String::new(),
            None => inputs.iter().map(usize::to_string).collect::<Vec<_>>().join(" "),
        };
        let _ = writeln!(x, "  <ModelStructure>");
        let _ = writeln!(x, "    <Outputs>");
        for i in index(Causality::Output) {
            let _ = writeln!(x, "      <Unknown index=\"{i}\" dependencies=\"{depends}\"/>");
        }
        let _ = writeln!(x, "    </Outputs>");
        let calculated: Vec<usize> = self
            .variables
            .iter()
            .enumerate()
            .filter(|(_, v)| v.causality == Causality::Output && v.start.is_none())
            .map(|(i, _)| i + 1)
            .collect();
        if !calculated.is_empty() {
            let _ = writeln!(x, "    <InitialUnknowns>");
            for i in calculated {
                let _ = writeln!(x, "      <Unknown index=\"{i}\" dependencies=\"{depends}\"/>");
            }
            let _ = writeln!(x, "    </InitialUnknowns>");
        }
        let _ = writeln!(x, "  </ModelStructure>");
        let _ = writeln!(x, "</fmiModelDescription>");
        x
    }

    /// The GUID: a hash of the model description (without it) and every source file, so that
    /// another controller gets another and the same controller the same.
    pub fn guid(&self) -> String {
        let mut a = crate::hash::Fnv1a64::default();
        let mut b = crate::hash::Fnv1a64::default();
        b.write(b"qfi-fmu-guid");
        let mut feed = |bytes: &[u8]| {
            a.write(bytes);
            b.write(bytes);
            a.write(&[0]);
            b.write(&[1]);
        };
        feed(self.model_description("").as_bytes());
        for (name, text) in self.sources("") {
            feed(name.as_bytes());
            feed(text.as_bytes());
        }
        let (x, y) = (a.finish(), crate::hash::splitmix64(b.finish()));
        format!(
            "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
            x >> 32,
            (x >> 16) & 0xffff,
            x & 0xffff,
            y >> 48,
            y & 0xffff_ffff_ffff
        )
    }

    /// The FMU's bytes: the model description, the library built by the host's C compiler
    /// and the sources, zipped.
    pub fn build(&self) -> Result<Vec<u8>, BuildError> {
        if !super::host_is_linux64() {
            return Err(BuildError::Platform);
        }
        let guid = self.guid();
        let sources = self.sources(&guid);
        let dir =
            crate::fsio::PrivateDir::new("fmu").map_err(|e| BuildError::Io(format!("no private directory: {e}")))?;
        for (name, text) in &sources {
            let mut f = std::fs::File::create_new(dir.path().join(name)).map_err(|e| BuildError::Io(e.to_string()))?;
            std::io::Write::write_all(&mut f, text.as_bytes()).map_err(|e| BuildError::Io(e.to_string()))?;
        }
        let c_files = [format!("{}.c", self.identifier), "qfi_fmi2_cs.c".to_string()];
        let binary = compile(dir.path(), &self.identifier, &c_files)?;
        let library = format!("{}.so", self.identifier);
        let mut entries = vec![
            super::archive::Entry {
                path: "modelDescription.xml".into(),
                bytes: self.model_description(&guid).into_bytes(),
                executable: false,
            },
            super::archive::Entry { path: format!("binaries/{PLATFORM}/{library}"), bytes: binary, executable: true },
        ];
        for (name, text) in sources {
            entries.push(super::archive::Entry {
                path: format!("sources/{name}"),
                bytes: text.into_bytes(),
                executable: false,
            });
        }
        super::archive::write(&entries).map_err(|e| BuildError::Io(e.to_string()))
    }
}

/// Compiles the C files `c_files` in `dir` (relative names: the library records no path of
/// the directory) into the library `ID.so`, and returns its bytes.
pub fn compile(dir: &std::path::Path, identifier: &str, c_files: &[String]) -> Result<Vec<u8>, BuildError> {
    let library = format!("{identifier}.so");
    let cc = crate::codegen::c_compiler();
    let out = std::process::Command::new(&cc)
        .current_dir(dir)
        .args(["-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-fvisibility=hidden", "-o"])
        .arg(&library)
        .args(c_files)
        .arg("-lm")
        .stdin(std::process::Stdio::null())
        .output()
        .map_err(|e| BuildError::Compiler(format!("{cc}: {e}")))?;
    if !out.status.success() {
        let why = String::from_utf8_lossy(&out.stderr);
        let first = why.lines().find(|l| l.contains("error")).or_else(|| why.lines().next()).unwrap_or("");
        return Err(BuildError::Compiler(format!("{cc} failed: {first}")));
    }
    std::fs::read(dir.join(&library)).map_err(|e| BuildError::Io(e.to_string()))
}

/// The command and the gains: the sampled controllers' first variables.
fn command_variables() -> Vec<Variable> {
    use Causality::*;
    use Variability::*;
    vec![
        Variable::new(
            "e",
            "the control error r - y, sampled at every multiple of ts",
            Input,
            Continuous,
            "m->e".into(),
        ),
        Variable::new(
            "u",
            "the command of the last sample, clipped to [-u_max, u_max] (0 before the first)",
            Output,
            Discrete,
            "m->u".into(),
        ),
        Variable::new("kp", "the proportional gain of the last sample", Output, Discrete, "m->s.kp".into()),
        Variable::new("kd", "the derivative gain of the last sample", Output, Discrete, "m->s.kd".into()),
        Variable::new("ki", "the integral gain of the last sample", Output, Discrete, "m->s.ki".into()),
    ]
}

fn sampled_fields(id: &str) -> String {
    format!("    {id}_state s;\n    double e, u, u_max, ts;\n")
}

fn sampled_start(id: &str, u_max: f64, ts: f64) -> String {
    format!(
        "    {id}_init(&m->s);\n    m->e = 0.0;\n    m->u = 0.0;\n    m->u_max = {};\n    m->ts = {};\n",
        Real::Double.lit(u_max),
        Real::Double.lit(ts)
    )
}

/// The SI base units of a unit qfi writes, as FMI's `BaseUnit` attributes.
fn base_unit(unit: &str) -> Option<&'static str> {
    Some(match unit {
        "s" => "s=\"1\"",
        "m" => "m=\"1\"",
        "kg" => "kg=\"1\"",
        "rad" => "rad=\"1\"",
        "N" => "kg=\"1\" m=\"1\" s=\"-2\"",
        "m/s" => "m=\"1\" s=\"-1\"",
        "rad/s" => "rad=\"1\" s=\"-1\"",
        "m/s2" => "m=\"1\" s=\"-2\"",
        "N.m" => "kg=\"1\" m=\"2\" s=\"-2\"",
        _ => return None,
    })
}

/// Why an FMU could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildError {
    #[error("qfi builds FMU binaries for {PLATFORM} (x86-64 Linux) only, and this host is not one")]
    Platform,
    #[error("cannot build the FMU's library: {0}")]
    Compiler(String),
    #[error("cannot build the FMU: {0}")]
    Io(String),
}
