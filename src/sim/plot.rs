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

/// One stacked panel: its axis label, its lines and their names.
type Panel<'a> = (&'a str, Vec<Vec<(f64, f64)>>, Vec<String>);

/// Columns of the trace by name.
fn column(trace: &Trace, name: &str) -> Option<Vec<(f64, f64)>> {
    let t = trace.columns.iter().position(|c| c == "t")?;
    let c = trace.columns.iter().position(|c| c == name)?;
    Some(trace.rows.iter().map(|r| (r[t], r[c])).collect())
}

/// Draws the run to `path` (`.svg` or `.png`), through a temporary file and a rename.
pub fn plot_run(path: &Path, title: &str, trace: &Trace) -> Result<(), String> {
    ensure_font()?;
    write_through_temp(path, |p, ext| {
        let size = (1100u32, 1000u32);
        match ext {
            "svg" => draw(SVGBackend::new(p, size).into_drawing_area(), title, trace),
            _ => draw(BitMapBackend::new(p, size).into_drawing_area(), title, trace),
        }
    })
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    trace: &Trace,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(err)?;
    let gains: Vec<String> = trace.columns.iter().skip(6).cloned().collect();
    let panels = if gains.is_empty() { 3 } else { 4 };
    let areas = root.split_evenly((panels, 1));
    let t_max = trace.rows.last().map_or(1.0, |r| r[0]).max(1e-9);
    let theta: Vec<(f64, f64)> =
        column(trace, "theta").unwrap_or_default().into_iter().map(|(t, v)| (t, v.to_degrees())).collect();
    let series: Vec<Panel> = {
        let mut v = vec![
            ("θ (deg)", vec![theta], vec!["theta".to_string()]),
            ("z (m)", vec![column(trace, "z").unwrap_or_default()], vec!["z".to_string()]),
            ("u (N)", vec![column(trace, "u").unwrap_or_default()], vec!["u".to_string()]),
        ];
        if !gains.is_empty() {
            v.push(("gains", gains.iter().map(|g| column(trace, g).unwrap_or_default()).collect(), gains.clone()));
        }
        v
    };
    let palette = [
        BLUE,
        RED,
        GREEN,
        MAGENTA,
        CYAN,
        BLACK,
        RGBColor(255, 140, 0),
        RGBColor(128, 0, 128),
        RGBColor(0, 128, 128),
        RGBColor(128, 128, 0),
        RGBColor(139, 69, 19),
        RGBColor(112, 128, 144),
    ];
    for (area, (label, lines, names)) in areas.iter().zip(&series) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in lines.iter().flatten() {
            if p.1.is_finite() {
                lo = lo.min(p.1);
                hi = hi.max(p.1);
            }
        }
        if !lo.is_finite() {
            (lo, hi) = (-1.0, 1.0);
        }
        let pad = ((hi - lo) * 0.08).max(1e-6);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_max, (lo - pad)..(hi + pad))
            .map_err(err)?;
        chart.configure_mesh().x_desc("t (s)").y_desc(*label).label_style(("sans-serif", 13)).draw().map_err(err)?;
        for (k, (line, name)) in lines.iter().zip(names).enumerate() {
            let color = palette[k % palette.len()];
            chart
                .draw_series(LineSeries::new(line.iter().copied().filter(|p| p.1.is_finite()), color.stroke_width(1)))
                .map_err(err)?
                .label(name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
        }
        if lines.len() > 1 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Several runs overlaid, one panel per column (e.g. θ, z, kp of FC1, FC2 and QFI in S3: the
/// paper's Fig. 12).
pub fn plot_overlay(path: &Path, title: &str, runs: &[(String, Trace)], columns: &[&str]) -> Result<(), String> {
    ensure_font()?;
    write_through_temp(path, |p, ext| {
        let size = (1100u32, 300 * columns.len() as u32 + 60);
        match ext {
            "svg" => draw_overlay(SVGBackend::new(p, size).into_drawing_area(), title, runs, columns),
            _ => draw_overlay(BitMapBackend::new(p, size).into_drawing_area(), title, runs, columns),
        }
    })
}

/// Curves of `y` against `x`, one per label, in panels (e.g. failure rate and ISE against the
/// control delay).
pub fn plot_curves(path: &Path, title: &str, x_label: &str, panels: &[(&str, Curves)]) -> Result<(), String> {
    ensure_font()?;
    write_through_temp(path, |p, ext| {
        let size = (1000u32, 380 * panels.len() as u32 + 60);
        match ext {
            "svg" => draw_curves(SVGBackend::new(p, size).into_drawing_area(), title, x_label, panels),
            _ => draw_curves(BitMapBackend::new(p, size).into_drawing_area(), title, x_label, panels),
        }
    })
}

fn write_through_temp(path: &Path, draw: impl FnOnce(&Path, &str) -> Result<(), String>) -> Result<(), String> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext != "svg" && ext != "png" {
        return Err(format!("{}: expected a .svg or .png file", path.display()));
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "plot".into());
    let tmp = dir.join(format!(".{stem}.tmp{}.{ext}", std::process::id()));
    match draw(&tmp, &ext)
        .and_then(|()| std::fs::rename(&tmp, path).map_err(|e| format!("{}: cannot write: {e}", path.display())))
    {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 0, 255),
    RGBColor(255, 0, 0),
    RGBColor(0, 160, 0),
    RGBColor(255, 140, 0),
    RGBColor(128, 0, 128),
    RGBColor(0, 128, 128),
    RGBColor(0, 0, 0),
    RGBColor(139, 69, 19),
];

fn draw_overlay<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    runs: &[(String, Trace)],
    columns: &[&str],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(err)?;
    let areas = root.split_evenly((columns.len(), 1));
    let t_max = runs.iter().filter_map(|(_, t)| t.rows.last().map(|r| r[0])).fold(1e-9, f64::max);
    for (area, col) in areas.iter().zip(columns) {
        let lines: Vec<(String, Vec<(f64, f64)>)> = runs
            .iter()
            .map(|(label, t)| {
                let mut pts = column(t, col).unwrap_or_default();
                if *col == "theta" {
                    pts.iter_mut().for_each(|p| p.1 = p.1.to_degrees());
                }
                (label.clone(), pts)
            })
            .collect();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in lines.iter().flat_map(|l| &l.1) {
            if p.1.is_finite() {
                lo = lo.min(p.1);
                hi = hi.max(p.1);
            }
        }
        if !lo.is_finite() {
            (lo, hi) = (-1.0, 1.0);
        }
        let pad = ((hi - lo) * 0.08).max(1e-6);
        let unit = match *col {
            "theta" => "θ (deg)",
            "z" => "z (m)",
            "u" => "u (N)",
            other => other,
        };
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_max, (lo - pad)..(hi + pad))
            .map_err(err)?;
        chart.configure_mesh().x_desc("t (s)").y_desc(unit).label_style(("sans-serif", 13)).draw().map_err(err)?;
        for (k, (label, pts)) in lines.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(pts.iter().copied().filter(|p| p.1.is_finite()), color.stroke_width(1)))
                .map_err(err)?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Named curves of points.
pub type Curves = Vec<(String, Vec<(f64, f64)>)>;

fn draw_curves<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    panels: &[(&str, Curves)],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(err)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, (label, curves)) in areas.iter().zip(panels) {
        let pts = curves.iter().flat_map(|c| &c.1).filter(|p| p.0.is_finite() && p.1.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for p in pts {
            x0 = x0.min(p.0);
            x1 = x1.max(p.0);
            y0 = y0.min(p.1);
            y1 = y1.max(p.1);
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let (xp, yp) = (((x1 - x0) * 0.03).max(1e-9), ((y1 - y0) * 0.08).max(1e-9));
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d((x0 - xp)..(x1 + xp), (y0 - yp)..(y1 + yp))
            .map_err(err)?;
        chart.configure_mesh().x_desc(x_label).y_desc(*label).label_style(("sans-serif", 13)).draw().map_err(err)?;
        for (k, (name, c)) in curves.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let line: Vec<(f64, f64)> = c.iter().copied().filter(|p| p.1.is_finite()).collect();
            chart
                .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))
                .map_err(err)?
                .label(name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
            chart.draw_series(line.iter().map(|p| Circle::new(*p, 3, color.filled()))).map_err(err)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}
