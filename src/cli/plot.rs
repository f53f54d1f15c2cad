//! Plots of runs (plotters): SVG, or PNG with a system TrueType font.

use std::path::Path;

use super::CliError;

pub fn check_extension(path: &Path) -> Result<(), CliError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("svg") | Some("png") => Ok(()),
        _ => Err(CliError::bad(format!("--plot {}: expected a .svg or .png file", path.display()))),
    }
}
