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

use super::engine::Engine;

/// A malformed file: where, and what was expected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FormatError {
    pub path: Option<PathBuf>,
    pub line: Option<usize>,
    pub message: String,
}

impl FormatError {
    /// An error at `line` (1-based) of the text being read.
    pub fn at(line: usize, message: impl fmt::Display) -> Self {
        FormatError { path: None, line: Some(line), message: message.to_string() }
    }

    /// An error about the text as a whole.
    pub fn whole(message: impl fmt::Display) -> Self {
        FormatError { path: None, line: None, message: message.to_string() }
    }

    /// The same error, naming the file it came from.
    pub fn in_file(mut self, path: &Path) -> Self {
        self.path = Some(path.to_path_buf());
        self
    }
}

impl fmt::Display for FormatError {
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
        f.write_str(&self.message)
    }
}

impl std::error::Error for FormatError {}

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
            _ => Err(FormatError::whole(format!(
                "{}: unknown knowledge-base format (expected a .json, .fll or .fis file)",
                path.display()
            ))),
        }
    }
}

/// Options that a format cannot store but evaluation needs.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReadOptions {
    /// Resolution of integral defuzzifiers when the file does not give one (`.fis`), or to
    /// override the file's.
    pub resolution: Option<usize>,
}

/// Reads an engine from text in the given format.
pub fn parse_engine(text: &str, format: EngineFormat, opts: ReadOptions) -> Result<Engine, FormatError> {
    let mut engine = match format {
        EngineFormat::Json => json::parse(text)?.engine,
        EngineFormat::Fll => fll::parse(text)?,
        EngineFormat::Fis => fis::parse(text)?,
    };
    if let Some(r) = opts.resolution {
        for out in &mut engine.outputs {
            out.defuzzifier = out.defuzzifier.map(|d| d.with_resolution(r));
        }
    }
    engine.validate().map_err(FormatError::whole)?;
    Ok(engine)
}

/// Reads an engine file, the format chosen by extension.
pub fn read_engine(path: &Path, opts: ReadOptions) -> Result<Engine, FormatError> {
    let format = EngineFormat::from_path(path)?;
    let text = read_text(path)?;
    parse_engine(&text, format, opts).map_err(|e| e.in_file(path))
}

/// Writes an engine in the given format.
pub fn engine_to_string(engine: &Engine, format: EngineFormat) -> String {
    match format {
        EngineFormat::Json => json::to_string(&json::KbDocument::new(engine.clone())),
        EngineFormat::Fll => fll::to_string(engine),
        EngineFormat::Fis => fis::to_string(engine),
    }
}

/// Reads a whole file as UTF-8 text (a shipped `kb/` file not on disk from the built-in copy:
/// [`crate::shipped`]).
pub fn read_text(path: &Path) -> Result<String, FormatError> {
    if let Some(text) = crate::shipped::get(path) {
        return Ok(text.to_string());
    }
    let bytes = std::fs::read(path).map_err(|e| FormatError::whole(format!("{}: cannot read: {e}", path.display())))?;
    String::from_utf8(bytes).map_err(|e| {
        let upto = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = upto.iter().filter(|&&b| b == b'\n').count() + 1;
        FormatError::at(line, "file is not valid UTF-8 text").in_file(path)
    })
}

/// Writes `contents` to `path` through a temporary file in the same directory and a rename,
/// so readers see either the old file or the whole new one.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
