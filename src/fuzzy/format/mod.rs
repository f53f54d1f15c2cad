//! File formats: fuzzylite's `.fll` (engines) and `.fld` (datasets), MATLAB's `.fis`, and the
//! native versioned JSON. Readers never panic: malformed input gives a [`FormatError`] naming
//! the file, the line and what was expected. Writers go through [`write_atomic`], so a failed
//! write never leaves a half-written file.

pub mod dataset;
pub mod fis;
pub mod fll;
pub mod json;

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::SyntaxError;
use super::engine::{Engine, InvalidEngine};
use super::semantics::Semantics;

/// A malformed file: where (file, line) and what is wrong. `P` is what can be wrong: the
/// formats here use [`FormatProblem`]; a layer above that reads its own documents gives its own
/// enum (with a `From<FormatProblem>` variant, so a fuzzy reader's error keeps its place).
#[derive(Debug, Clone, PartialEq)]
pub struct FormatError<P = FormatProblem> {
    pub path: Option<PathBuf>,
    pub line: Option<usize>,
    pub problem: Box<P>,
}

impl<P> FormatError<P> {
    /// An error at `line` (1-based) of the text being read.
    pub fn at(line: usize, problem: impl Into<P>) -> Self {
        FormatError { path: None, line: Some(line), problem: Box::new(problem.into()) }
    }

    /// An error about the text as a whole.
    pub fn whole(problem: impl Into<P>) -> Self {
        FormatError { path: None, line: None, problem: Box::new(problem.into()) }
    }

    /// The same error, naming the file it came from.
    pub fn in_file(mut self, path: &Path) -> Self {
        self.path = Some(path.to_path_buf());
        self
    }

    /// The same place, the problem as a wider type.
    pub fn widen<Q: From<P>>(self) -> FormatError<Q> {
        FormatError { path: self.path, line: self.line, problem: Box::new((*self.problem).into()) }
    }
}

impl<P: fmt::Display> fmt::Display for FormatError<P> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = &self.path {
            write!(f, "{}:", p.display())?;
        }
        if let Some(l) = self.line {
            write!(f, "{l}:")?;
        }
        if self.path.is_some() || self.line.is_some() {
            f.write_str(" ")?;
        }
        self.problem.fmt(f)
    }
}

impl<P: fmt::Debug + fmt::Display> std::error::Error for FormatError<P> {}

/// A library's error under a problem (an I/O, JSON or CSV error), shared so the problem stays
/// `Clone`; two are equal when they say the same.
#[derive(Debug)]
pub struct Cause<E>(pub Arc<E>);

impl<E> Clone for Cause<E> {
    fn clone(&self) -> Self {
        Cause(Arc::clone(&self.0))
    }
}

impl<E> From<E> for Cause<E> {
    fn from(e: E) -> Self {
        Cause(Arc::new(e))
    }
}

impl<E: fmt::Display> fmt::Display for Cause<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl<E: fmt::Display> PartialEq for Cause<E> {
    fn eq(&self, other: &Self) -> bool {
        self.0.to_string() == other.0.to_string()
    }
}

/// What is wrong with a file in one of the formats here, carrying what was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FormatProblem {
    #[error("cannot read: {0}")]
    Unreadable(Cause<std::io::Error>),
    #[error("file is not valid UTF-8 text")]
    NotUtf8,
    #[error("unknown knowledge-base format (expected a .json, .fll or .fis file)")]
    UnknownFormat,
    /// A PID core's settings that are not one (DESIGN §4.2).
    #[error("{0}")]
    PidCore(#[from] crate::pid_core::CoreError),
    /// Text that is not JSON.
    #[error("invalid JSON: {0}")]
    Json(Cause<serde_json::Error>),
    /// JSON of the wrong shape (serde names the field and what it expected).
    #[error("{0}")]
    Shape(Cause<serde_json::Error>),
    /// JSON of the wrong shape for a document described as `expected`.
    #[error("expected {expected}: {cause}")]
    ShapeOf { expected: &'static str, cause: Cause<serde_json::Error> },
    /// A versioned document's `format` tag names another format.
    #[error("format: expected \"{expected}\", found \"{found}\"")]
    WrongFormat { expected: &'static str, found: String },
    #[error("format: missing (expected \"format\": \"{expected}\")")]
    NoFormat { expected: &'static str },
    #[error("version: this qfi reads version {reads}, found {found}")]
    WrongVersion { reads: u64, found: u64 },
    #[error("version: missing or not a whole number (expected {reads})")]
    NoVersion { reads: u64 },
    /// `.fis`: a key before `[System]`.
    #[error("`{key}` before the first section (expected [System])")]
    BeforeSystem { key: String },
    /// `.fll`: a key before any section.
    #[error("`{key}:` outside a section (expected Engine:, InputVariable:, OutputVariable: or RuleBlock: first)")]
    OutsideSection { key: String },
    /// `.fis`: `[InputN]`/`[OutputN]` out of order.
    #[error("expected [{expected}], found [{found}]")]
    SectionOrder { expected: String, found: String },
    #[error("unknown section [{0}] (expected [System], [InputN], [OutputN] or [Rules])")]
    UnknownSection(String),
    /// `.fis`: a variable without `Range`.
    #[error("{what} `{variable}` has no Range")]
    NoRange { what: &'static str, variable: String },
    /// `.fis`: membership functions not numbered 1, 2, …
    #[error("{what} `{variable}`: expected MF{expected}, found MF{found}")]
    MfOrder { what: &'static str, variable: String, expected: usize, found: usize },
    /// `.fis`: a count `[System]` (or a variable) declares that its sections do not have.
    #[error("{key}={declared}, but the file has {found} {what}")]
    Count { key: &'static str, declared: usize, found: usize, what: &'static str },
    /// A dataset without a header and too narrow for the engine.
    #[error("dataset has {width} columns, too few for {what} `{name}`")]
    TooFewColumns { width: usize, what: &'static str, name: String },
    #[error("header has no column for {what} variable `{name}` (columns: {})", columns.join(" "))]
    NoColumnFor { what: &'static str, name: String, columns: Vec<String> },
    /// A dataset without a column a reader needs.
    #[error("expected a column `{name}` (header: {})", columns.join(","))]
    NoColumn { name: &'static str, columns: Vec<String> },
    #[error("expected a number, found `{0}`")]
    NotANumber(String),
    #[error("bad CSV header: {0}")]
    CsvHeader(Cause<csv::Error>),
    #[error("bad CSV row: {0}")]
    CsvRow(Cause<csv::Error>),
    #[error("expected a header row of column names, found numbers")]
    NumericHeader,
    #[error("expected {expected} values, found {found}")]
    RowWidth { expected: usize, found: usize },
    /// A piece of KB text (a name, a rule, parameters) that did not parse.
    #[error(transparent)]
    Syntax(#[from] SyntaxError),
    /// An engine that read but does not hold together.
    #[error(transparent)]
    Engine(#[from] InvalidEngine),
}

/// The engine file formats, chosen by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EngineFormat {
    Json,
    Fll,
    Fis,
}

impl EngineFormat {
    /// The format a path's extension names.
    pub fn from_path(path: &Path) -> Result<Self, FormatError> {
        match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
            Some("json") => Ok(EngineFormat::Json),
            Some("fll") => Ok(EngineFormat::Fll),
            Some("fis") => Ok(EngineFormat::Fis),
            _ => Err(FormatError::whole(FormatProblem::UnknownFormat).in_file(path)),
        }
    }
}

/// Options that a format cannot store but evaluation needs.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReadOptions {
    /// Resolution of integral defuzzifiers when the file does not give one (`.fis`), or to
    /// override the file's: cells under fuzzylite's semantics, points under MATLAB's.
    pub resolution: Option<usize>,
    /// Evaluate under these semantics instead of the file's: a `.fis` is read as that tool
    /// reads it; another engine is converted ([`Engine::with_semantics`]).
    pub semantics: Option<Semantics>,
}

/// Reads an engine from text in the given format.
pub fn parse_engine(text: &str, format: EngineFormat, opts: ReadOptions) -> Result<Engine, FormatError> {
    parse_engine_with_core(text, format, opts).map(|(engine, _)| engine)
}

/// [`parse_engine`], with the PID core a native KB states (`.fll` and `.fis` have no place
/// for one).
fn parse_engine_with_core(
    text: &str,
    format: EngineFormat,
    opts: ReadOptions,
) -> Result<(Engine, Option<crate::pid_core::PidCore>), FormatError> {
    let (mut engine, core) = match format {
        EngineFormat::Json => {
            let doc = json::parse(text)?;
            (doc.engine, doc.pid)
        }
        EngineFormat::Fll => (fll::parse(text)?, None),
        EngineFormat::Fis => (fis::parse_as(text, opts.semantics)?, None),
    };
    if let Some(s) = opts.semantics {
        engine = engine.with_semantics(s);
    }
    if let Some(r) = opts.resolution {
        for out in &mut engine.outputs {
            out.defuzzifier = out.defuzzifier.map(|d| d.with_resolution(r));
        }
    }
    engine.validate().map_err(FormatError::whole)?;
    Ok((engine, core))
}

/// Reads an engine file, the format chosen by extension.
pub fn read_engine(path: &Path, opts: ReadOptions) -> Result<Engine, FormatError> {
    read_engine_decoded(path, opts).map(|(engine, _)| engine)
}

/// [`read_engine`], with the encoding its text was read in: a `.fis` or `.fll` by
/// [`decode`]'s rule (MATLAB on Windows and fuzzylite 5 wrote Windows-1252), a `.json` as
/// UTF-8 only (as JSON is).
pub fn read_engine_decoded(path: &Path, opts: ReadOptions) -> Result<(Engine, Encoding), FormatError> {
    read_engine_full(path, opts).map(|(engine, encoding, _)| (engine, encoding))
}

/// [`read_engine`], with the PID core the file states (a native KB's `pid`; `None` when it
/// states none, and for `.fll` and `.fis`).
pub fn read_engine_with_core(
    path: &Path,
    opts: ReadOptions,
) -> Result<(Engine, Option<crate::pid_core::PidCore>), FormatError> {
    read_engine_full(path, opts).map(|(engine, _, core)| (engine, core))
}

fn read_engine_full(
    path: &Path,
    opts: ReadOptions,
) -> Result<(Engine, Encoding, Option<crate::pid_core::PidCore>), FormatError> {
    let format = EngineFormat::from_path(path)?;
    let (text, encoding) = match format {
        EngineFormat::Json => (read_text(path)?, Encoding::Utf8),
        EngineFormat::Fll | EngineFormat::Fis => read_text_decoded(path, crate::limits::MAX_DOCUMENT_BYTES)?,
    };
    let (engine, core) = parse_engine_with_core(&text, format, opts).map_err(|e| e.in_file(path))?;
    Ok((engine, encoding, core))
}

/// The character encoding a text file was read in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    Utf8,
    Windows1252,
}

impl std::fmt::Display for Encoding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Encoding::Utf8 => "UTF-8",
            Encoding::Windows1252 => "Windows-1252",
        })
    }
}

/// Text from bytes by one rule: valid UTF-8 (a byte-order mark dropped) is UTF-8; anything
/// else is Windows-1252, which gives every byte a character (Latin-1's, and in 0x80–0x9F the
/// typographic ones: `€`, `–`, `’`, …; the five it leaves undefined become the C1 controls of
/// the same number, as browsers read them). A Latin-1 or Windows-1252 file is almost never
/// valid UTF-8 (an accented letter is one byte with the top bit set, which UTF-8 only allows
/// within a multi-byte sequence), so the rule decides right in practice.
pub fn decode(bytes: Vec<u8>) -> (String, Encoding) {
    match String::from_utf8(without_bom(bytes)) {
        Ok(text) => (text, Encoding::Utf8),
        Err(e) => (e.as_bytes().iter().map(|&b| windows_1252(b)).collect(), Encoding::Windows1252),
    }
}

/// The bytes without a UTF-8 byte-order mark (as some editors and spreadsheets write), which is
/// not text.
fn without_bom(mut bytes: Vec<u8>) -> Vec<u8> {
    if bytes.starts_with(b"\xef\xbb\xbf") {
        bytes.drain(..3);
    }
    bytes
}

/// The character of a Windows-1252 byte.
fn windows_1252(b: u8) -> char {
    const HIGH: [char; 32] = [
        '\u{20AC}', '\u{81}', '\u{201A}', '\u{192}', '\u{201E}', '\u{2026}', '\u{2020}', '\u{2021}', '\u{2C6}',
        '\u{2030}', '\u{160}', '\u{2039}', '\u{152}', '\u{8D}', '\u{17D}', '\u{8F}', '\u{90}', '\u{2018}', '\u{2019}',
        '\u{201C}', '\u{201D}', '\u{2022}', '\u{2013}', '\u{2014}', '\u{2DC}', '\u{2122}', '\u{161}', '\u{203A}',
        '\u{153}', '\u{9D}', '\u{17E}', '\u{178}',
    ];
    match b {
        0x80..=0x9F => HIGH[usize::from(b - 0x80)],
        _ => char::from(b),
    }
}

/// A text file read by [`decode`]'s rule, at most `cap` bytes (a shipped `kb/` file from the
/// built-in copy, as [`read_text`]).
pub fn read_text_decoded(path: &Path, cap: u64) -> Result<(String, Encoding), FormatError> {
    if let Some(text) = crate::shipped::get(path) {
        return Ok((text.to_string(), Encoding::Utf8));
    }
    let bytes = crate::fsio::read_bytes(path, cap)
        .map_err(|e| FormatError::whole(FormatProblem::Unreadable(e.into())).in_file(path))?;
    Ok(decode(bytes))
}

/// Writes an engine in the given format.
pub fn engine_to_string(engine: &Engine, format: EngineFormat) -> String {
    match format {
        EngineFormat::Json => json::to_string(&json::KbDocument::new(engine.clone())),
        EngineFormat::Fll => fll::to_string(engine),
        EngineFormat::Fis => fis::to_string(engine),
    }
}

/// Reads a whole file as UTF-8 text, without a byte-order mark (a shipped `kb/` file not on
/// disk from the built-in copy: [`crate::shipped`]), at most
/// [`MAX_DOCUMENT_BYTES`](crate::limits::MAX_DOCUMENT_BYTES).
pub fn read_text(path: &Path) -> Result<String, FormatError> {
    read_text_capped(path, crate::limits::MAX_DOCUMENT_BYTES)
}

/// [`read_text`] of a file that may be as large as `cap` bytes (and is refused past it).
pub fn read_text_capped(path: &Path, cap: u64) -> Result<String, FormatError> {
    if let Some(text) = crate::shipped::get(path) {
        return Ok(text.to_string());
    }
    let bytes = crate::fsio::read_bytes(path, cap)
        .map_err(|e| FormatError::whole(FormatProblem::Unreadable(e.into())).in_file(path))?;
    String::from_utf8(without_bom(bytes)).map_err(|e| {
        let upto = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = upto.iter().filter(|&&b| b == b'\n').count() + 1;
        FormatError::at(line, FormatProblem::NotUtf8).in_file(path)
    })
}

pub use crate::fsio::{AtomicFile, write_atomic};
