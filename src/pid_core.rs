//! The PID core's settings (DESIGN §4.2): how the PID inside every controller turns the
//! measured error into a command — the derivative filter's time constant, what the derivative
//! acts on, and the anti-windup. [`PidCore::default`] is the chain every shipped file was made
//! with (a 0.05-s filter on the derivative of the error, no anti-windup); a file that states
//! nothing gets it, so every existing file gives the same numbers.
//!
//! The settings are data, read from a gains file's top level, a KB's or a gate config's `pid`
//! object and the `pid:KP,KD,KI,KEY=VALUE…` spec, and written back only where they differ from
//! the default. The recurrences they select are in `control::pid` (the simulator) and
//! `codegen` (the C and FMU exports).

use std::fmt;

use serde::{Deserialize, Serialize};

/// The derivative filter's time constant when a controller states none (s).
pub const DEFAULT_TF: f64 = 0.05;

/// The largest time constant a setting may state (s): past it the filter or the tracking would
/// take longer than any run qfi makes.
pub const MAX_TIME_CONSTANT_S: f64 = 1e4;

/// How the PID computes its command.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "CoreDoc", into = "CoreDoc")]
pub struct PidCore {
    /// The derivative filter's time constant `Tf` (s); `None`: the loop's default
    /// ([`DEFAULT_TF`]; the manipulator situation's `derivative_filter`). `0` is the plain
    /// backward difference.
    pub tf: Option<f64>,
    pub anti_windup: AntiWindup,
    pub derivative: Derivative,
}

/// What keeps the integral from winding up while the command is at its limit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum AntiWindup {
    /// The integral always integrates (the paper's PID, the default).
    #[default]
    None,
    /// Conditional integration (clamping): at a sample where the unlimited command is past its
    /// limit and the integral's increment pushes it further (`v · ki·e > 0`), the sample's
    /// integration is undone and the command recomputed without it.
    Conditional,
    /// Back-calculation: after each sample the integral is corrected by
    /// `(Ts / Tt) · (u − v) / ki`, `u` the limited and `v` the unlimited command, so that the
    /// integral term tracks the limit with the time constant `Tt`.
    BackCalculation {
        /// The tracking time constant `Tt` (s).
        tt: f64,
    },
}

/// What the derivative acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Derivative {
    /// The error `e = r − y` (the default): a step of the set-point kicks the command.
    #[default]
    Error,
    /// The measurement, negated (`−ẏ`): no kick when the set-point steps. With a constant
    /// set-point the two are the same numbers.
    Measurement,
}

/// A setting that cannot be one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoreError {
    #[error("{key}: expected a number of seconds in [{min}, {MAX_TIME_CONSTANT_S:e}], found `{found}`")]
    TimeConstant { key: &'static str, min: &'static str, found: String },
    #[error("anti_windup: {0}")]
    AntiWindup(crate::choice::UnknownName),
    #[error("derivative: {0}")]
    Derivative(crate::choice::UnknownName),
    #[error(
        "tt: the back-calculation's tracking time constant, but anti_windup is `{0}` (give anti_windup=back-calculation, or leave tt out)"
    )]
    TrackingWithout(&'static str),
    #[error("anti_windup back-calculation needs its tracking time constant tt (s), e.g. tt=0.1")]
    NoTracking,
    #[error("unknown PID setting `{0}` (expected tf, anti_windup, tt or derivative)")]
    UnknownKey(String),
    #[error("`{0}`: expected KEY=VALUE (tf, anti_windup, tt or derivative)")]
    NotAnItem(String),
    #[error("{0} given twice")]
    Twice(&'static str),
}

const ANTI_WINDUP: [(&str, u8); 3] = [("none", 0), ("conditional", 1), ("back-calculation", 2)];
const DERIVATIVE: [(&str, Derivative); 2] = [("error", Derivative::Error), ("measurement", Derivative::Measurement)];

impl AntiWindup {
    /// Its name in files and specs.
    pub fn name(self) -> &'static str {
        match self {
            AntiWindup::None => "none",
            AntiWindup::Conditional => "conditional",
            AntiWindup::BackCalculation { .. } => "back-calculation",
        }
    }
}

impl Derivative {
    /// Its name in files and specs.
    pub fn name(self) -> &'static str {
        match self {
            Derivative::Error => "error",
            Derivative::Measurement => "measurement",
        }
    }
}

impl PidCore {
    /// Whether it is the default core (nothing to write).
    pub fn is_default(&self) -> bool {
        *self == PidCore::default()
    }

    /// The filter's time constant, the loop's `default` when none is stated.
    pub fn tf_or(&self, default: f64) -> f64 {
        self.tf.unwrap_or(default)
    }

    /// The settings `tf=0.02`, `anti_windup=conditional`, `anti_windup=back-calculation`,
    /// `tt=0.1`, `derivative=measurement` (each at most once), over the default core.
    pub fn from_items<'a>(items: impl IntoIterator<Item = &'a str>) -> Result<Self, CoreError> {
        PidCore::default().with_items(items)
    }

    /// This core with the settings `items` states in place of its own (`anti_windup=none`
    /// takes a back-calculation's `tt` with it).
    pub fn with_items<'a>(&self, items: impl IntoIterator<Item = &'a str>) -> Result<Self, CoreError> {
        let mut doc = CoreDoc::from(*self);
        let mut seen: Vec<&'static str> = Vec::new();
        for item in items {
            let (key, value) = item.split_once('=').ok_or_else(|| CoreError::NotAnItem(item.into()))?;
            let (key, value) = (key.trim(), value.trim());
            let name = match key {
                "tf" => "tf",
                "tt" => "tt",
                "anti_windup" => "anti_windup",
                "derivative" => "derivative",
                other => return Err(CoreError::UnknownKey(other.into())),
            };
            if seen.contains(&name) {
                return Err(CoreError::Twice(name));
            }
            seen.push(name);
            let number = || {
                value.parse::<f64>().map_err(|_| CoreError::TimeConstant {
                    key: name,
                    min: if name == "tf" { "0" } else { "a positive" },
                    found: value.into(),
                })
            };
            match name {
                "tf" => doc.tf = Some(number()?),
                "tt" => doc.tt = Some(number()?),
                "anti_windup" => doc.anti_windup = Some(value.to_string()),
                _ => doc.derivative = Some(value.to_string()),
            }
        }
        if seen.contains(&"anti_windup")
            && !seen.contains(&"tt")
            && doc.anti_windup.as_deref() != Some("back-calculation")
        {
            doc.tt = None;
        }
        PidCore::try_from(doc)
    }

    /// The settings as `from_items` reads them, only those that differ from the default
    /// (empty for the default core).
    pub fn items(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(tf) = self.tf {
            v.push(format!("tf={tf}"));
        }
        match self.anti_windup {
            AntiWindup::None => {}
            AntiWindup::Conditional => v.push("anti_windup=conditional".into()),
            AntiWindup::BackCalculation { tt } => {
                v.push("anti_windup=back-calculation".into());
                v.push(format!("tt={tt}"));
            }
        }
        if self.derivative != Derivative::Error {
            v.push(format!("derivative={}", self.derivative.name()));
        }
        v
    }
}

impl fmt::Display for PidCore {
    /// `Tf 0.05 s, derivative of the error, no anti-windup` (the loop's filter shown as
    /// `Tf the loop's`).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.tf {
            Some(tf) => write!(f, "Tf {tf} s")?,
            None => write!(f, "Tf the loop's")?,
        }
        write!(f, ", derivative of the {}", self.derivative.name())?;
        match self.anti_windup {
            AntiWindup::None => write!(f, ", no anti-windup"),
            AntiWindup::Conditional => write!(f, ", conditional integration"),
            AntiWindup::BackCalculation { tt } => write!(f, ", back-calculation with Tt {tt} s"),
        }
    }
}

/// The settings as a file holds them.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoreDoc {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tf: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub anti_windup: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tt: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub derivative: Option<String>,
}

fn time_constant(key: &'static str, x: f64, zero_allowed: bool) -> Result<f64, CoreError> {
    let ok = x.is_finite() && x <= MAX_TIME_CONSTANT_S && if zero_allowed { x >= 0.0 } else { x > 0.0 };
    if ok {
        Ok(x)
    } else {
        Err(CoreError::TimeConstant { key, min: if zero_allowed { "0" } else { "a positive" }, found: format!("{x}") })
    }
}

impl TryFrom<CoreDoc> for PidCore {
    type Error = CoreError;
    fn try_from(d: CoreDoc) -> Result<Self, CoreError> {
        let tf = d.tf.map(|x| time_constant("tf", x, true)).transpose()?;
        let kind = match &d.anti_windup {
            None => 0,
            Some(name) => crate::choice::pick(name, &ANTI_WINDUP).map_err(CoreError::AntiWindup)?,
        };
        let anti_windup = match (kind, d.tt) {
            (2, Some(tt)) => AntiWindup::BackCalculation { tt: time_constant("tt", tt, false)? },
            (2, None) => return Err(CoreError::NoTracking),
            (_, Some(_)) => return Err(CoreError::TrackingWithout(ANTI_WINDUP[kind as usize].0)),
            (1, None) => AntiWindup::Conditional,
            _ => AntiWindup::None,
        };
        let derivative = match &d.derivative {
            None => Derivative::Error,
            Some(name) => crate::choice::pick(name, &DERIVATIVE).map_err(CoreError::Derivative)?,
        };
        Ok(PidCore { tf, anti_windup, derivative })
    }
}

impl From<PidCore> for CoreDoc {
    fn from(c: PidCore) -> CoreDoc {
        let (anti_windup, tt) = match c.anti_windup {
            AntiWindup::None => (None, None),
            AntiWindup::Conditional => (Some("conditional".to_string()), None),
            AntiWindup::BackCalculation { tt } => (Some("back-calculation".to_string()), Some(tt)),
        };
        let derivative = (c.derivative != Derivative::Error).then(|| c.derivative.name().to_string());
        CoreDoc { tf: c.tf, anti_windup, tt, derivative }
    }
}

/// For `#[serde(skip_serializing_if = "pid_core::is_default")]`.
pub fn is_default(core: &PidCore) -> bool {
    core.is_default()
}

/// For `#[serde(skip_serializing_if = "pid_core::is_unstated")]` on an optional core.
pub fn is_unstated(core: &Option<PidCore>) -> bool {
    core.is_none()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn items_read_back_what_they_write_and_refuse_by_name() {
        let c = PidCore::from_items(["tf=0.02", "anti_windup=back-calculation", "tt=0.1", "derivative=measurement"])
            .unwrap();
        assert_eq!(
            c,
            PidCore {
                tf: Some(0.02),
                anti_windup: AntiWindup::BackCalculation { tt: 0.1 },
                derivative: Derivative::Measurement
            }
        );
        let again = c.items();
        assert_eq!(PidCore::from_items(again.iter().map(String::as_str)).unwrap(), c);
        assert!(PidCore::default().items().is_empty());
        let err = |items: &[&str]| PidCore::from_items(items.iter().copied()).unwrap_err().to_string();
        assert_eq!(err(&["Tf=1"]), "unknown PID setting `Tf` (expected tf, anti_windup, tt or derivative)");
        assert!(err(&["tf=-1"]).starts_with("tf: expected a number of seconds in [0,"), "{}", err(&["tf=-1"]));
        assert!(err(&["tf=nan"]).contains("found `NaN`"), "{}", err(&["tf=nan"]));
        assert_eq!(
            err(&["anti_windup=clamp"]),
            "anti_windup: expected none, conditional or back-calculation, found `clamp`"
        );
        assert!(err(&["anti_windup=back-calculation"]).contains("needs its tracking time constant tt"));
        assert!(err(&["tt=0.1"]).contains("but anti_windup is `none`"));
        assert!(err(&["anti_windup=conditional", "tt=0.1"]).contains("but anti_windup is `conditional`"));
        assert!(
            err(&["anti_windup=back-calculation", "tt=0"])
                .starts_with("tt: expected a number of seconds in [a positive")
        );
        assert_eq!(err(&["tf=1", "tf=2"]), "tf given twice");
        assert_eq!(err(&["derivative"]), "`derivative`: expected KEY=VALUE (tf, anti_windup, tt or derivative)");
        // Items over a stated core replace what they name.
        let over = c.with_items(["anti_windup=none", "tf=0.01"]).unwrap();
        assert_eq!(over, PidCore { tf: Some(0.01), derivative: Derivative::Measurement, ..PidCore::default() });
    }

    #[test]
    fn json_holds_only_what_differs_and_denies_unknown_keys() {
        assert_eq!(serde_json::to_string(&PidCore::default()).unwrap(), "{}");
        let c = PidCore { anti_windup: AntiWindup::Conditional, ..PidCore::default() };
        assert_eq!(serde_json::to_string(&c).unwrap(), r#"{"anti_windup":"conditional"}"#);
        let back: PidCore = serde_json::from_str(r#"{"tf": 0.01, "derivative": "measurement"}"#).unwrap();
        assert_eq!(back, PidCore { tf: Some(0.01), derivative: Derivative::Measurement, ..PidCore::default() });
        let e = serde_json::from_str::<PidCore>(r#"{"Tf": 0.01}"#).unwrap_err().to_string();
        assert!(e.contains("unknown field `Tf`"), "{e}");
    }
}
