//! Datasets of input (and output) values: fuzzylite's `.fld` (space-separated, header line)
//! and CSV with a header. Also the input grid fuzzylite's `FldExporter` writes.

use std::fmt::Write as _;
use std::path::Path;

use super::{FormatError, FormatProblem};
use crate::fuzzy::engine::Engine;
use crate::fuzzy::op::{fmt_fixed, parse_scalar};

/// Named columns of numbers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Dataset {
    /// Column names (empty when the file had no header).
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Dataset {
    /// Number of values per row (from the header, else the first row).
    pub fn width(&self) -> usize {
        if self.columns.is_empty() { self.rows.first().map_or(0, Vec::len) } else { self.columns.len() }
    }

    /// For each engine input, the column that holds it: by name when the file has a header
    /// (the identifier, or the name the KB's source file gave it: `far left` for `far_left`),
    /// else the first columns in input order.
    pub fn input_columns(&self, engine: &Engine) -> Result<Vec<usize>, FormatError> {
        self.columns_for(engine.inputs.iter().map(|v| (v.name.as_str(), v.original.as_deref())), 0, "input")
    }

    /// For each engine output, the column that holds its expected value: by name (as for
    /// inputs), else the columns after the inputs.
    pub fn output_columns(&self, engine: &Engine) -> Result<Vec<usize>, FormatError> {
        let names = engine.outputs.iter().map(|v| (v.name.as_str(), v.original.as_deref()));
        self.columns_for(names, engine.inputs.len(), "output")
    }

    fn columns_for<'a>(
        &self,
        names: impl Iterator<Item = (&'a str, Option<&'a str>)>,
        offset: usize,
        what: &'static str,
    ) -> Result<Vec<usize>, FormatError> {
        let width = self.width();
        names
            .enumerate()
            .map(|(k, (name, original))| {
                if self.columns.is_empty() {
                    if offset + k < width {
                        Ok(offset + k)
                    } else {
                        Err(FormatError::whole(FormatProblem::TooFewColumns { width, what, name: name.to_string() }))
                    }
                } else {
                    let by = |n: &str| self.columns.iter().position(|c| c == n);
                    by(name).or_else(|| original.and_then(by)).ok_or_else(|| {
                        FormatError::at(
                            1,
                            FormatProblem::NoColumnFor { what, name: name.to_string(), columns: self.columns.clone() },
                        )
                    })
                }
            })
            .collect()
    }
}

/// Parses `.fld` text: lines of space-separated numbers, an optional header of names first,
/// `#` comments.
pub fn parse_fld(text: &str) -> Result<Dataset, FormatError> {
    let mut ds = Dataset::default();
    for (idx, raw) in text.lines().enumerate() {
        let ln = idx + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        let numbers: Option<Vec<f64>> = fields.iter().map(|f| parse_scalar(f)).collect();
        match numbers {
            Some(row) => push_row(&mut ds, row, ln)?,
            None if ds.rows.is_empty() && ds.columns.is_empty() => {
                ds.columns = fields.iter().map(|s| s.to_string()).collect();
            }
            None => {
                let bad = fields.iter().find(|f| parse_scalar(f).is_none()).unwrap_or(&"");
                return Err(FormatError::at(ln, FormatProblem::NotANumber(bad.to_string())));
            }
        }
    }
    Ok(ds)
}

/// Parses CSV text with a header row.
pub fn parse_csv(text: &str) -> Result<Dataset, FormatError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let headers = reader.headers().map_err(|e| FormatError::at(1, FormatProblem::CsvHeader(e.into())))?.clone();
    let mut ds = Dataset { columns: headers.iter().map(str::to_string).collect(), rows: Vec::new() };
    if ds.columns.iter().all(|c| parse_scalar(c).is_some()) && !ds.columns.is_empty() {
        return Err(FormatError::at(1, FormatProblem::NumericHeader));
    }
    for rec in reader.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line() as usize);
            FormatError::at(line, FormatProblem::CsvRow(e.into()))
        })?;
        let ln = rec.position().map_or(0, |p| p.line() as usize);
        let mut row = Vec::with_capacity(rec.len());
        for f in rec.iter() {
            row.push(parse_scalar(f).ok_or_else(|| FormatError::at(ln, FormatProblem::NotANumber(f.to_string())))?);
        }
        push_row(&mut ds, row, ln)?;
    }
    Ok(ds)
}

fn push_row(ds: &mut Dataset, row: Vec<f64>, ln: usize) -> Result<(), FormatError> {
    let width = ds.width();
    if (!ds.columns.is_empty() || !ds.rows.is_empty()) && row.len() != width {
        return Err(FormatError::at(ln, FormatProblem::RowWidth { expected: width, found: row.len() }));
    }
    ds.rows.push(row);
    Ok(())
}

/// Reads a dataset: CSV for `.csv`, else `.fld`; UTF-8, else Windows-1252 (as a spreadsheet on
/// Windows saves CSV: [`decode`](super::decode)).
pub fn read_dataset(path: &Path) -> Result<Dataset, FormatError> {
    parse_dataset(&super::read_text_decoded(path, crate::limits::MAX_DATA_BYTES)?.0, path)
}

/// Parses a dataset's text as [`read_dataset`] reads its file: CSV when `path` ends in `.csv`,
/// else `.fld`; errors name `path`.
pub fn parse_dataset(text: &str, path: &Path) -> Result<Dataset, FormatError> {
    let is_csv = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    if is_csv { parse_csv(text) } else { parse_fld(text) }.map_err(|e| e.in_file(path))
}

/// Writes `.fld` text: a header, then rows with `decimals` places.
pub fn to_fld(columns: &[String], rows: &[Vec<f64>], decimals: usize) -> String {
    let mut s = columns.join(" ");
    s.push('\n');
    for row in rows {
        for (k, v) in row.iter().enumerate() {
            if k > 0 {
                s.push(' ');
            }
            s.push_str(&fmt_fixed(*v, decimals));
        }
        s.push('\n');
    }
    s
}

/// The input grid of fuzzylite's `FldExporter` (scope `AllVariables`): with n inputs,
/// `r = ⌊values^(1/n)⌋ − 1` steps per input, `x_k = min + k·(max − min)/r`, the last input
/// changing fastest.
pub fn input_grid(engine: &Engine, values: usize) -> Vec<Vec<f64>> {
    let n = engine.inputs.len();
    if n == 0 {
        return Vec::new();
    }
    let r = ((values.max(1) as f64).powf(1.0 / n as f64) as usize).max(1) - 1;
    let steps = r.max(1) as f64;
    let mut rows = Vec::new();
    let mut counters = vec![0usize; n];
    loop {
        rows.push(
            engine.inputs.iter().zip(&counters).map(|(v, &k)| v.min + k as f64 * (v.max - v.min) / steps).collect(),
        );
        let mut i = n;
        loop {
            if i == 0 {
                return rows;
            }
            i -= 1;
            counters[i] += 1;
            if counters[i] <= r {
                break;
            }
            counters[i] = 0;
        }
    }
}

/// Writes inputs and outputs as CSV (header, then rows with full precision).
pub fn to_csv(columns: &[String], rows: &[Vec<f64>]) -> String {
    let mut s = columns.join(",");
    s.push('\n');
    for row in rows {
        for (k, v) in row.iter().enumerate() {
            if k > 0 {
                s.push(',');
            }
            let _ = write!(s, "{}", crate::fuzzy::op::fmt_scalar(*v));
        }
        s.push('\n');
    }
    s
}
