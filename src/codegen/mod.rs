//! C code generation for the robot's microcontroller: a knowledge base as a portable C99
//! module ([`kb`]), and the whole QFI controller — its FCs, the gate and the PID chain — as
//! one ([`gate`]).
//!
//! The generated code has no heap, no mutable globals and no library but `<math.h>`; it
//! computes what [`Evaluator`](crate::fuzzy::Evaluator) computes, with the same operations in
//! the same order, so that in `double` it gives the engine's numbers (the tests check 1e-12 on
//! every shipped KB and fuzzylite's examples). In `float` the same code runs in single
//! precision.

pub mod fuzzy_pid;
pub mod gate;
pub mod kb;

use std::fmt;

use crate::pid_core::{AntiWindup, PidCore};

/// The PID chain's fields of a controller's state struct (in its header); with an anti-windup,
/// the limit it acts at (set by `_init` to the generated limit, by an FMU to its parameter).
pub(crate) fn chain_fields(h: &mut String, core: &PidCore) {
    h.push_str("    int started;           /* a first error has been seen */\n");
    h.push_str("    double prev_e, de, ie; /* the chain: last error, filtered derivative, integral */\n");
    if core.anti_windup != AntiWindup::None {
        h.push_str("    double u_max;          /* the command's limit, at which the anti-windup acts */\n");
    }
}

/// The chain's part of `_init` (after `s->ie = 0.0;`): with an anti-windup, the limit.
pub(crate) fn chain_init(c: &mut String, core: &PidCore, u_max: f64) {
    if core.anti_windup != AntiWindup::None {
        c.push_str(&format!("    s->u_max = {};\n", Real::Double.lit(u_max)));
    }
}

/// The locals the chain's sample declares beyond `prev, de, ie, raw, u` (`, ie0`: the integral
/// before this sample, for conditional integration).
pub(crate) fn chain_locals(core: &PidCore) -> &'static str {
    if core.anti_windup == AntiWindup::Conditional { ", ie0" } else { "" }
}

/// The derivative filter's time constant a generated controller with `core` runs with.
pub(crate) fn chain_tf(core: &PidCore) -> f64 {
    core.tf_or(crate::control::pid::DERIVATIVE_FILTER_TF)
}

/// The PID chain's sample (what `control::pid::ErrorSignals::update` computes): from `e`, `ts`
/// and `tf` in scope, `de` and `ie`, and the state `s` updated. The derivative acts on the
/// error: the generated controllers regulate their input to 0 (`e = 0 − y`), where the
/// derivative of the measurement is the same number (DESIGN §4.2).
pub(crate) fn chain_step(c: &mut String, core: &PidCore) {
    c.push_str("    /* The PID chain: backward-Euler derivative filter, rectangle-rule integral. */\n");
    c.push_str("    prev = s->started ? (q_real)s->prev_e : e;\n");
    c.push_str("    de = (tf * (q_real)s->de + (e - prev)) / (tf + ts);\n");
    if core.anti_windup == AntiWindup::Conditional {
        c.push_str("    ie0 = (q_real)s->ie;\n");
    }
    c.push_str("    ie = (q_real)s->ie + ts * e;\n");
    c.push_str("    s->de = (double)de;\n    s->ie = (double)ie;\n    s->prev_e = (double)e;\n    s->started = 1;\n");
}

/// The PID's command (what `control::pid::ErrorSignals::command` computes): `raw` from the
/// expression `raw` (the gains `ki` among it), the core's anti-windup on the integral, and `u`
/// of `raw` clipped to `±u_max` (to the state's limit with an anti-windup), a NaN applying no
/// force.
pub(crate) fn command(c: &mut String, real: Real, u_max: f64, core: &PidCore, raw: &str, ki: &str) {
    c.push_str(&format!("    raw = {raw};\n"));
    match core.anti_windup {
        AntiWindup::None => return clip(c, real, u_max),
        AntiWindup::Conditional => {
            c.push_str("    /* Conditional integration: no integration that pushes the command past its limit. */\n");
            c.push_str(&format!(
                "    if (fabs((double)raw) > s->u_max && raw * ({ki} * e) > Q_C(0.0)) {{\n        ie = ie0;\n        s->ie = (double)ie;\n        raw = {raw};\n    }}\n"
            ));
        }
        AntiWindup::BackCalculation { .. } => {}
    }
    c.push_str("    {\n        const q_real lim = (q_real)s->u_max;\n");
    c.push_str("        u = isnan(raw) ? Q_C(0.0) : (raw < -lim ? -lim : (raw > lim ? lim : raw));\n    }\n");
    if let AntiWindup::BackCalculation { tt } = core.anti_windup {
        c.push_str("    /* Back-calculation: the integral tracks the limit with the time constant tt. */\n");
        c.push_str(&format!(
            "    if ({ki} != Q_C(0.0) && isfinite({ki}) && isfinite(raw)) {{\n        const q_real corrected = ie + (ts / {}) * (u - raw) / {ki};\n        if (isfinite(corrected)) s->ie = (double)corrected;\n    }}\n",
            real.lit(tt)
        ));
    }
}

/// The command `u` of `raw` clipped to `±u_max`, a NaN applying no force (as the PID does).
fn clip(c: &mut String, real: Real, u_max: f64) {
    let (neg, pos) = (real.lit(-u_max), real.lit(u_max));
    c.push_str(&format!("    u = isnan(raw) ? Q_C(0.0) : (raw < {neg} ? {neg} : (raw > {pos} ? {pos} : raw));\n"));
}

/// The host's C compiler: `$CC` when set (and not blank), else `cc`.
pub fn c_compiler() -> String {
    std::env::var("CC").ok().filter(|c| !c.trim().is_empty()).unwrap_or_else(|| "cc".into())
}

/// The floating-point type of the generated arithmetic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Real {
    #[default]
    Double,
    Float,
}

impl Real {
    pub fn name(self) -> &'static str {
        match self {
            Real::Double => "double",
            Real::Float => "float",
        }
    }

    /// A C literal of this type for `x` (parenthesised when negative; `NAN`, `INFINITY`).
    pub fn lit(self, x: f64) -> String {
        let (text, negative) = match self {
            Real::Double => (c_number(x, format!("{x:?}")), x.is_sign_negative()),
            Real::Float => {
                let f = x as f32;
                let t = c_number(f as f64, format!("{f:?}"));
                (if f.is_finite() { format!("{t}f") } else { t }, f.is_sign_negative())
            }
        };
        if negative && !x.is_nan() { format!("({text})") } else { text }
    }
}

/// `debug` (Rust's shortest round-trip form, which C reads back to the same value) with the
/// non-finite values spelled as `<math.h>` does.
fn c_number(x: f64, debug: String) -> String {
    if x.is_nan() {
        "NAN".into()
    } else if x == f64::INFINITY {
        "INFINITY".into()
    } else if x == f64::NEG_INFINITY {
        "-INFINITY".into()
    } else {
        debug
    }
}

impl std::str::FromStr for Real {
    type Err = UnknownReal;
    fn from_str(s: &str) -> Result<Self, UnknownReal> {
        match s {
            "double" => Ok(Real::Double),
            "float" => Ok(Real::Float),
            _ => Err(UnknownReal(s.to_string())),
        }
    }
}

/// A `--real` that is neither `double` nor `float`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected double or float, found `{0}`")]
pub struct UnknownReal(pub String);

impl fmt::Display for Real {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A generated module: `NAME.h` and `NAME.c`.
#[derive(Debug, Clone, PartialEq)]
pub struct CModule {
    pub name: String,
    pub header: String,
    pub source: String,
}

impl CModule {
    /// Writes `DIR/NAME.h` and `DIR/NAME.c` (the directory made if need be, each file whole or
    /// not at all); returns their paths. An error names the path it failed on.
    pub fn write(&self, dir: &std::path::Path) -> Result<[std::path::PathBuf; 2], WriteError> {
        let fail = |path: &std::path::Path| {
            let path = path.to_path_buf();
            move |source| WriteError { path, source }
        };
        std::fs::create_dir_all(dir).map_err(fail(dir))?;
        let paths = [dir.join(format!("{}.h", self.name)), dir.join(format!("{}.c", self.name))];
        for (path, text) in paths.iter().zip([&self.header, &self.source]) {
            crate::fuzzy::format::write_atomic(path, text.as_bytes()).map_err(fail(path))?;
        }
        Ok(paths)
    }
}

/// A module's file (or its directory) that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", .path.display())]
pub struct WriteError {
    pub path: std::path::PathBuf,
    pub source: std::io::Error,
}

/// Why a module could not be generated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExportError {
    #[error(
        "`{}` is not a name the module can take: expected a C identifier of at most 31 characters (a letter, then letters, digits and `_`; no C keyword; not starting with `_`, which C reserves): give one with --name",
        .0.escape_debug().take(64).collect::<String>()
    )]
    Name(String),
    /// A feature of the engine the generator does not express, named.
    #[error("cannot export to C: {0}")]
    Unsupported(String),
}

const C_KEYWORDS: &[&str] = &[
    "auto",
    "break",
    "case",
    "char",
    "const",
    "continue",
    "default",
    "do",
    "double",
    "else",
    "enum",
    "extern",
    "float",
    "for",
    "goto",
    "if",
    "inline",
    "int",
    "long",
    "register",
    "restrict",
    "return",
    "short",
    "signed",
    "sizeof",
    "static",
    "struct",
    "switch",
    "typedef",
    "union",
    "unsigned",
    "void",
    "volatile",
    "while",
    "_Bool",
    "_Complex",
    "_Imaginary",
];

/// Whether `name` can prefix the module's identifiers (`NAME_eval`, `NAME_INPUTS`): a C
/// identifier of at most 31 characters (C99's guaranteed significant length of an external
/// name), no keyword, and not starting with `_` (identifiers of file scope that do are
/// reserved to the implementation: `_math` would be glibc's).
pub fn is_c_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    let first_ok = chars.next().is_some_and(|c| c.is_ascii_alphabetic());
    first_ok && chars.all(|c| c.is_ascii_alphanumeric() || c == '_') && !C_KEYWORDS.contains(&name) && name.len() <= 31
}

/// The header guard of module `name`: `QFI_` and the name as it is (C is case-sensitive, so
/// `ctl` and `CTL` get guards of their own), outside the names C reserves.
pub(crate) fn header_guard(name: &str) -> String {
    format!("QFI_{name}_H")
}

/// The longest engine, variable or term name a generated module holds (a string literal of it,
/// escaped, stays within C99's 4,095 characters of a literal and of a source line).
pub const MAX_C_NAME_BYTES: usize = 512;

/// Refuses a name longer than [`MAX_C_NAME_BYTES`] (`what` says whose).
pub(crate) fn check_name_length(what: &str, name: &str) -> Result<(), ExportError> {
    if name.len() > MAX_C_NAME_BYTES {
        return Err(ExportError::Unsupported(format!(
            "{what} `{}…`: a name of {} bytes (a generated module holds names up to {MAX_C_NAME_BYTES} bytes)",
            comment(name),
            name.len()
        )));
    }
    Ok(())
}

/// A C string literal of `s` (names are identifiers, but escape anyway).
pub(crate) fn c_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_ascii_graphic() || c == ' ' => out.push(c),
            c => {
                let mut buf = [0u8; 4];
                for b in c.encode_utf8(&mut buf).bytes() {
                    out.push_str(&format!("\\{b:03o}"));
                }
            }
        }
    }
    out.push('"');
    out
}

/// Text for a C comment: printable ASCII only (any other character, bidirectional controls
/// among them, written as `<U+202E>`, so that no comment hides code: Trojan Source), no `/*` or
/// `*/` inside, one line, at most 80 characters of the name (then `…`).
pub(crate) fn comment(s: &str) -> String {
    let mut out = String::new();
    let mut prev = ' ';
    for (k, c) in s.chars().enumerate() {
        if k == 80 {
            out.push_str("...");
            break;
        }
        match c {
            '/' if prev == '*' => out.push_str(" /"),
            '*' if prev == '/' => out.push_str(" *"),
            c if c.is_ascii_graphic() || c == ' ' => out.push(c),
            c => out.push_str(&format!("<U+{:04X}>", c as u32)),
        }
        prev = c;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The C runtimes (`runtime.c`, `gate_runtime.c`) are C99 on their own after the prelude
    /// of either arithmetic: every helper, called or not, under strict warnings but for the
    /// unused ones.
    #[test]
    fn the_c_runtimes_compile_on_their_own_in_both_arithmetics() {
        assert!(gate::gate_helpers().starts_with("\n/* A history"), "{}", gate::gate_helpers());
        let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
        let dir = std::env::temp_dir().join(format!("qfi-runtimes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (name, runtime) in [("runtime", kb::RUNTIME), ("gate_runtime", gate::GATE_RUNTIME)] {
            for real in [Real::Double, Real::Float] {
                let file = dir.join(format!("{name}-{real:?}.c"));
                std::fs::write(&file, format!("#include <math.h>\n{}{runtime}", kb::prelude(real))).unwrap();
                let o = std::process::Command::new(&cc)
                    .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wno-unused-function", "-c", "-o"])
                    .arg(dir.join(format!("{name}-{real:?}.o")))
                    .arg(&file)
                    .output()
                    .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}`: {e}"));
                assert!(o.status.success(), "{name}.c ({real:?}):\n{}", String::from_utf8_lossy(&o.stderr));
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn literals_read_back_to_the_same_value() {
        assert_eq!(Real::Double.lit(0.1), "0.1");
        assert_eq!(Real::Double.lit(-0.5), "(-0.5)");
        assert_eq!(Real::Double.lit(1e-6), "1e-6");
        assert_eq!(Real::Double.lit(f64::NEG_INFINITY), "(-INFINITY)");
        assert_eq!(Real::Double.lit(f64::NAN), "NAN");
        assert_eq!(Real::Float.lit(0.1), "0.1f");
        assert_eq!(Real::Float.lit(1e300), "INFINITY");
        for x in [std::f64::consts::PI, -1076.860621759053, 5e-324, 1.7976931348623157e308, 123456789.0] {
            let t = Real::Double.lit(x);
            assert_eq!(t.trim_matches(['(', ')']).parse::<f64>().unwrap(), x, "{t}");
        }
    }

    #[test]
    fn c_identifiers() {
        assert!(is_c_identifier("kb2"));
        assert!(is_c_identifier("x_9"));
        assert!(is_c_identifier(&"n".repeat(31)));
        // `_x9` and `_math` are reserved at file scope; 32 characters are past C99's guarantee.
        for bad in ["", "9kb", "kb.2", "double", "a-b", "kb é", "_x9", "_math", &"n".repeat(32)] {
            assert!(!is_c_identifier(bad), "{bad}");
        }
        assert_eq!(c_string("a\"b"), "\"a\\\"b\"");
        assert_eq!(comment("a/*b*/c\u{202e}"), "a/ *b* /c<U+202E>");
        assert_eq!(header_guard("ctl"), "QFI_ctl_H");
    }
}
