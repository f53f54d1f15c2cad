//! An FMI 2.0 `modelDescription.xml`, read: what qfi needs of it to run an FMU — its
//! interfaces, real variables, continuous states, outputs and default experiment — each
//! problem named with its line.

use std::collections::HashMap;

/// What a variable is to the environment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
}

/// When a variable may change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

impl Causality {
    /// The attribute's value.
    pub fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        }
    }
}

impl Variability {
    /// The attribute's value.
    pub fn name(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// A variable's type and, for a real, its attributes.
#[derive(Debug, Clone, PartialEq)]
pub enum Type {
    Real { start: Option<f64>, unit: Option<String>, min: Option<f64>, max: Option<f64>, derivative: Option<usize> },
    Integer,
    Boolean,
    String,
    Enumeration,
}

/// One `ScalarVariable`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    pub name: String,
    pub value_reference: u32,
    pub description: String,
    pub causality: Causality,
    pub variability: Variability,
    pub kind: Type,
    /// Its line in the file.
    pub line: usize,
}

impl ScalarVariable {
    /// Its start value, if it is a real with one.
    pub fn real_start(&self) -> Option<f64> {
        match &self.kind {
            Type::Real { start, .. } => *start,
            _ => None,
        }
    }

    pub fn is_real(&self) -> bool {
        matches!(self.kind, Type::Real { .. })
    }

    pub fn unit(&self) -> Option<&str> {
        match &self.kind {
            Type::Real { unit, .. } => unit.as_deref(),
            _ => None,
        }
    }
}

/// One interface the FMU offers (`ModelExchange` or `CoSimulation`).
#[derive(Debug, Clone, PartialEq)]
pub struct Interface {
    pub model_identifier: String,
    pub needs_execution_tool: bool,
    pub only_once_per_process: bool,
    pub can_get_and_set_state: bool,
    /// Co-Simulation: steps of any size.
    pub variable_step: bool,
    /// Model Exchange: `fmi2CompletedIntegratorStep` need not be called.
    pub completed_step_not_needed: bool,
}

/// The `DefaultExperiment`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DefaultExperiment {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub tolerance: Option<f64>,
    pub step_size: Option<f64>,
}

/// A model description, read.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    pub fmi_version: String,
    pub model_name: String,
    pub guid: String,
    pub description: String,
    pub generation_tool: String,
    pub model_exchange: Option<Interface>,
    pub co_simulation: Option<Interface>,
    pub event_indicators: usize,
    pub variables: Vec<ScalarVariable>,
    /// The continuous states: per state, the index (0-based) of its variable and of its
    /// derivative's, in `ModelStructure/Derivatives` order.
    pub states: Vec<(usize, usize)>,
    /// The outputs (0-based variable indices), in `ModelStructure/Outputs` order.
    pub outputs: Vec<usize>,
    pub default_experiment: DefaultExperiment,
}

/// The most variables qfi reads from one model description.
pub const MAX_VARIABLES: usize = 1_000_000;

/// Why a model description cannot be used: its line (when it has one) and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("modelDescription.xml{}: {message}", .line.map_or(String::new(), |l| format!(":{l}")))]
pub struct DescriptionError {
    pub line: Option<usize>,
    pub message: String,
}

fn at(doc: &roxmltree::Document, node: roxmltree::Node, message: impl Into<String>) -> DescriptionError {
    DescriptionError { line: Some(doc.text_pos_at(node.range().start).row as usize), message: message.into() }
}

impl ModelDescription {
    /// Reads the text of a `modelDescription.xml`.
    pub fn parse(text: &str) -> Result<ModelDescription, DescriptionError> {
        let options = roxmltree::ParsingOptions { allow_dtd: false, nodes_limit: 50_000_000, ..Default::default() };
        let doc = roxmltree::Document::parse_with_options(text, options)
            .map_err(|e| DescriptionError { line: Some(e.pos().row as usize), message: format!("not XML: {e}") })?;
        let root = doc.root_element();
        if root.tag_name().name() != "fmiModelDescription" {
            return Err(at(&doc, root, format!("expected <fmiModelDescription>, found <{}>", root.tag_name().name())));
        }
        let attr = |n: roxmltree::Node, name: &str| n.attribute(name).map(str::to_string);
        let version = attr(root, "fmiVersion").ok_or_else(|| at(&doc, root, "no fmiVersion (expected 2.0)"))?;
        if !(version == "2.0" || version.starts_with("2.0.")) {
            return Err(at(
                &doc,
                root,
                format!(
                    "fmiVersion \"{}\": qfi reads FMI 2.0 FMUs",
                    version.escape_debug().take(40).collect::<String>()
                ),
            ));
        }
        let guid = attr(root, "guid").ok_or_else(|| at(&doc, root, "no guid"))?;
        let model_name = attr(root, "modelName").ok_or_else(|| at(&doc, root, "no modelName"))?;
        let boolean = |n: roxmltree::Node, name: &str| -> Result<bool, DescriptionError> {
            match n.attribute(name) {
                None | Some("false") | Some("0") => Ok(false),
                Some("true") | Some("1") => Ok(true),
                Some(other) => Err(at(&doc, n, format!("{name}=\"{other}\": expected true or false"))),
            }
        };
        let number = |n: roxmltree::Node, name: &str| -> Result<Option<f64>, DescriptionError> {
            match n.attribute(name) {
                None => Ok(None),
                Some(t) => parse_real(t).map(Some).ok_or_else(|| {
                    at(
                        &doc,
                        n,
                        format!("{name}=\"{}\": expected a number", t.escape_debug().take(40).collect::<String>()),
                    )
                }),
            }
        };
        let events = match root.attribute("numberOfEventIndicators") {
            None => 0,
            Some(t) => t
                .parse::<usize>()
                .map_err(|_| at(&doc, root, format!("numberOfEventIndicators=\"{t}\": expected a count")))?,
        };
        let mut md = ModelDescription {
            fmi_version: version,
            model_name,
            guid,
            description: attr(root, "description").unwrap_or_default(),
            generation_tool: attr(root, "generationTool").unwrap_or_default(),
            model_exchange: None,
            co_simulation: None,
            event_indicators: events,
            variables: Vec::new(),
            states: Vec::new(),
            outputs: Vec::new(),
            default_experiment: DefaultExperiment::default(),
        };
        let mut structure = None;
        for child in root.children().filter(roxmltree::Node::is_element) {
            match child.tag_name().name() {
                kind @ ("ModelExchange" | "CoSimulation") => {
                    let id = child
                        .attribute("modelIdentifier")
                        .ok_or_else(|| at(&doc, child, format!("<{kind}> has no modelIdentifier")))?;
                    if !is_model_identifier(id) {
                        return Err(at(
                            &doc,
                            child,
                            format!(
                                "modelIdentifier \"{}\" is no C identifier (it names the library)",
                                id.escape_debug().take(60).collect::<String>()
                            ),
                        ));
                    }
                    let i = Interface {
                        model_identifier: id.to_string(),
                        needs_execution_tool: boolean(child, "needsExecutionTool")?,
                        only_once_per_process: boolean(child, "canBeInstantiatedOnlyOncePerProcess")?,
                        can_get_and_set_state: boolean(child, "canGetAndSetFMUstate")?,
                        variable_step: boolean(child, "canHandleVariableCommunicationStepSize")?,
                        completed_step_not_needed: boolean(child, "completedIntegratorStepNotNeeded")?,
                    };
                    if kind == "ModelExchange" {
                        md.model_exchange = Some(i);
                    } else {
                        md.co_simulation = Some(i);
                    }
                }
                "DefaultExperiment" => {
                    md.default_experiment = DefaultExperiment {
                        start_time: number(child, "startTime")?,
                        stop_time: number(child, "stopTime")?,
                        tolerance: number(child, "tolerance")?,
                        step_size: number(child, "stepSize")?,
                    };
                }
                "ModelVariables" => {
                    for v in child.children().filter(roxmltree::Node::is_element) {
                        if v.tag_name().name() != "ScalarVariable" {
                            continue;
                        }
                        if md.variables.len() >= MAX_VARIABLES {
                            return Err(at(&doc, v, format!("more than {MAX_VARIABLES} variables")));
                        }
                        md.variables.push(read_variable(&doc, v, &number)?);
                    }
                }
                "ModelStructure" => structure = Some(child),
                _ => {}
            }
        }
        if md.model_exchange.is_none() && md.co_simulation.is_none() {
            return Err(at(&doc, root, "neither <ModelExchange> nor <CoSimulation>: the FMU offers no interface"));
        }
        let mut names: HashMap<&str, usize> = HashMap::new();
        for (i, v) in md.variables.iter().enumerate() {
            if let Some(&first) = names.get(v.name.as_str()) {
                return Err(DescriptionError {
                    line: Some(v.line),
                    message: format!(
                        "a second variable named \"{}\" (the first at line {})",
                        v.name, md.variables[first].line
                    ),
                });
            }
            names.insert(&v.name, i);
        }
        let n = md.variables.len();
        if let Some(s) = structure {
            let index = |u: roxmltree::Node| -> Result<usize, DescriptionError> {
                let t = u.attribute("index").ok_or_else(|| at(&doc, u, "an <Unknown> without an index"))?;
                match t.parse::<usize>() {
                    Ok(i) if (1..=n).contains(&i) => Ok(i - 1),
                    _ => Err(at(&doc, u, format!("index=\"{t}\": expected a variable's index, 1 to {n}"))),
                }
            };
            for list in s.children().filter(roxmltree::Node::is_element) {
                let unknowns = list.children().filter(|u| u.is_element() && u.tag_name().name() == "Unknown");
                match list.tag_name().name() {
                    "Outputs" => {
                        for u in unknowns {
                            md.outputs.push(index(u)?);
                        }
                    }
                    "Derivatives" => {
                        for u in unknowns {
                            let d = index(u)?;
                            let state = match &md.variables[d].kind {
                                Type::Real { derivative: Some(s), .. } if (1..=n).contains(s) => s - 1,
                                _ => {
                                    return Err(at(
                                        &doc,
                                        u,
                                        format!(
                                            "derivative \"{}\" has no valid derivative=\"STATE INDEX\" attribute",
                                            md.variables[d].name
                                        ),
                                    ));
                                }
                            };
                            md.states.push((state, d));
                        }
                    }
                    _ => {}
                }
            }
        }
        Ok(md)
    }

    /// The index of the variable `name`.
    pub fn variable(&self, name: &str) -> Option<usize> {
        self.variables.iter().position(|v| v.name == name)
    }
}

/// FMI's `xs:double`: a decimal number, `INF`, `-INF` or `NaN`.
fn parse_real(t: &str) -> Option<f64> {
    match t.trim() {
        "INF" => Some(f64::INFINITY),
        "-INF" => Some(f64::NEG_INFINITY),
        "NaN" => Some(f64::NAN),
        s if s.chars().all(|c| c.is_ascii_digit() || matches!(c, '+' | '-' | '.' | 'e' | 'E')) && !s.is_empty() => {
            s.parse().ok()
        }
        _ => None,
    }
}

/// A model identifier names a library file: a C identifier, so no path.
fn is_model_identifier(id: &str) -> bool {
    let mut c = id.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic() || ch == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
        && id.len() <= 200
}

/// An attribute read as a number, if given.
type NumberOf<'a> = dyn Fn(roxmltree::Node, &str) -> Result<Option<f64>, DescriptionError> + 'a;

fn read_variable(
    doc: &roxmltree::Document,
    v: roxmltree::Node,
    number: &NumberOf<'_>,
) -> Result<ScalarVariable, DescriptionError> {
    let name = v.attribute("name").ok_or_else(|| at(doc, v, "a variable without a name"))?.to_string();
    let vr_text =
        v.attribute("valueReference").ok_or_else(|| at(doc, v, format!("\"{name}\" has no valueReference")))?;
    let value_reference = vr_text.parse::<u32>().map_err(|_| {
        at(doc, v, format!("\"{name}\": valueReference=\"{vr_text}\": expected an unsigned 32-bit number"))
    })?;
    let causality = match v.attribute("causality").unwrap_or("local") {
        "parameter" => Causality::Parameter,
        "calculatedParameter" => Causality::CalculatedParameter,
        "input" => Causality::Input,
        "output" => Causality::Output,
        "local" => Causality::Local,
        "independent" => Causality::Independent,
        other => return Err(at(doc, v, format!("\"{name}\": causality=\"{other}\" is none of FMI 2.0's"))),
    };
    let variability = match v.attribute("variability").unwrap_or("continuous") {
        "constant" => Variability::Constant,
        "fixed" => Variability::Fixed,
        "tunable" => Variability::Tunable,
        "discrete" => Variability::Discrete,
        "continuous" => Variability::Continuous,
        other => return Err(at(doc, v, format!("\"{name}\": variability=\"{other}\" is none of FMI 2.0's"))),
    };
    let t = v
        .children()
        .find(roxmltree::Node::is_element)
        .ok_or_else(|| at(doc, v, format!("\"{name}\" has no type (<Real>, <Integer>, …)")))?;
    let kind = match t.tag_name().name() {
        "Real" => {
            let derivative = match t.attribute("derivative") {
                None => None,
                Some(d) => Some(
                    d.parse::<usize>()
                        .map_err(|_| at(doc, t, format!("\"{name}\": derivative=\"{d}\": expected an index")))?,
                ),
            };
            Type::Real {
                start: number(t, "start")?,
                unit: t.attribute("unit").map(str::to_string),
                min: number(t, "min")?,
                max: number(t, "max")?,
                derivative,
            }
        }
        "Integer" => Type::Integer,
        "Boolean" => Type::Boolean,
        "String" => Type::String,
        "Enumeration" => Type::Enumeration,
        other => return Err(at(doc, t, format!("\"{name}\": <{other}> is no FMI 2.0 type"))),
    };
    Ok(ScalarVariable {
        name,
        value_reference,
        description: v.attribute("description").unwrap_or_default().to_string(),
        causality,
        variability,
        kind,
        line: doc.text_pos_at(v.range().start).row as usize,
    })
}
