//! Plots of closed-loop runs: θ(t), z(t), u(t) and the controller's gain signals, stacked, with
//! the run's plant, situation, controller and seed in the title. SVG or PNG (plotters); text
//! needs a TrueType font, looked up among the usual system paths or given by `QFI_FONT`.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;

use super::Trace;

const FONT_PATHS: [&str; 5] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/Library/Fonts/Arial Unicode.ttf",
];

/// Registers a system font with plotters once.
fn ensure_font() -> Result<(), String> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let candidates: Vec<PathBuf> = std::env::var_os("QFI_FONT")
            .map(PathBuf::from)
            .into_iter()
            .chain(FONT_PATHS.iter().map(PathBuf::from))
            .collect();
        for p in &candidates {
            if let Ok(bytes) = std::fs::read(p) {
                // plotters keeps a 'static reference; the font lives for the process.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err("plots need a TrueType font: install fonts-dejavu-core (Debian) or set QFI_FONT=/path/to/font.ttf".into())
    })
    .clone()
}

/// Named curves of points.
pub type Curves = Vec<(String, Vec<(f64, f64)>)>;

/// A trace column against time (θ in degrees).
fn column(trace: &Trace, name: &str) -> Vec<(f64, f64)> {
    let (Some(t), Some(c)) =
        (trace.columns.iter().position(|c| c == "t"), trace.columns.iter().position(|c| c == name))
    else {
        return Vec::new();
    };
    let deg = name == "theta";
    trace.rows.iter().map(|r| (r[t], if deg { r[c].to_degrees() } else { r[c] })).collect()
}

fn axis_label(column: &str) -> &str {
    match column {
        "theta" => "θ (deg)",
        "z" => "z (m)",
        "u" => "u (N)",
        other => other,
    }
}

/// One run: θ, z, u and (when the controller records them) its gain signals, stacked.
pub fn plot_run(path: &Path, title: &str, trace: &Trace) -> Result<(), String> {
    let mut panels: Vec<(&str, Curves)> =
        ["theta", "z", "u"].iter().map(|c| (axis_label(c), vec![(c.to_string(), column(trace, c))])).collect();
    let gains: Curves = trace.columns.iter().skip(6).map(|g| (g.clone(), column(trace, g))).collect();
    if !gains.is_empty() {
        panels.push(("gains", gains));
    }
    draw_panels(path, title, "t (s)", &panels, false)
}

/// Several runs overlaid, one panel per column (e.g. θ, z, kp of FC1, FC2 and QFI in S3: the
/// paper's Fig. 12).
pub fn plot_overlay(path: &Path, title: &str, runs: &[(String, Trace)], columns: &[&str]) -> Result<(), String> {
    let panels: Vec<(&str, Curves)> = columns
        .iter()
        .map(|c| (axis_label(c), runs.iter().map(|(label, t)| (label.clone(), column(t, c))).collect()))
        .collect();
    draw_panels(path, title, "t (s)", &panels, false)
}

/// Curves of `y` against `x` with their points marked, one per label, in panels (e.g. failure
/// rate and ISE against the control delay).
pub fn plot_curves(path: &Path, title: &str, x_label: &str, panels: &[(&str, Curves)]) -> Result<(), String> {
    draw_panels(path, title, x_label, panels, true)
}

/// Draws stacked panels to `path` (`.svg` or `.png`) through a temporary file and a rename.
fn draw_panels(
    path: &Path,
    title: &str,
    x_label: &str,
    panels: &[(&str, Curves)],
    markers: bool,
) -> Result<(), String> {
    ensure_font()?;
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext != "svg" && ext != "png" {
        return Err(format!("{}: expected a .svg or .png file", path.display()));
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "plot".into());
    let tmp = dir.join(format!(".{stem}.tmp{}.{ext}", std::process::id()));
    let size = (1100u32, 260 * panels.len() as u32 + 60);
    let drawn = if ext == "svg" {
        draw(SVGBackend::new(&tmp, size).into_drawing_area(), title, x_label, panels, markers)
    } else {
        draw(BitMapBackend::new(&tmp, size).into_drawing_area(), title, x_label, panels, markers)
    };
    match drawn.and_then(|()| std::fs::rename(&tmp, path).map_err(|e| format!("{}: cannot write: {e}", path.display())))
    {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

const PALETTE: [RGBColor; 12] = [
    RGBColor(0, 0, 255),
    RGBColor(255, 0, 0),
    RGBColor(0, 160, 0),
    RGBColor(255, 140, 0),
    RGBColor(128, 0, 128),
    RGBColor(0, 128, 128),
    RGBColor(0, 0, 0),
    RGBColor(139, 69, 19),
    RGBColor(255, 0, 255),
    RGBColor(0, 200, 255),
    RGBColor(128, 128, 0),
    RGBColor(112, 128, 144),
];

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    panels: &[(&str, Curves)],
    markers: bool,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(err)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, (label, curves)) in areas.iter().zip(panels) {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for p in curves.iter().flat_map(|c| &c.1).filter(|p| p.0.is_finite() && p.1.is_finite()) {
            (x0, x1, y0, y1) = (x0.min(p.0), x1.max(p.0), y0.min(p.1), y1.max(p.1));
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let (xp, yp) = (if markers { ((x1 - x0) * 0.03).max(1e-9) } else { 0.0 }, ((y1 - y0) * 0.08).max(1e-6));
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d((x0 - xp)..(x1 + xp).max(x0 + 1e-9), (y0 - yp)..(y1 + yp))
            .map_err(err)?;
        chart.configure_mesh().x_desc(x_label).y_desc(*label).label_style(("sans-serif", 13)).draw().map_err(err)?;
        for (k, (name, c)) in curves.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let line: Vec<(f64, f64)> = c.iter().copied().filter(|p| p.1.is_finite()).collect();
            if markers {
                chart.draw_series(line.iter().map(|p| Circle::new(*p, 3, color.filled()))).map_err(err)?;
            }
            chart
                .draw_series(LineSeries::new(line, color.stroke_width(if markers { 2 } else { 1 })))
                .map_err(err)?
                .label(name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
        }
        if curves.len() > 1 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 12))
                .draw()
                .map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}
