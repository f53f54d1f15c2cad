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

/// Why a figure was not drawn.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PlotError {
    #[error("plots need a TrueType font: install fonts-dejavu-core (Debian) or set QFI_FONT=/path/to/font.ttf")]
    NoFont,
    #[error("{}: expected a .svg or .png file", .0.display())]
    Extension(PathBuf),
    #[error("{}: cannot write: {message}", path.display())]
    Write { path: PathBuf, message: String },
    /// The trace lacks the columns the figure draws.
    #[error("{label}: the trace has no joint angles q1…q{joints}")]
    NoJointAngles { label: String, joints: usize },
    /// The drawing backend failed (its own description).
    #[error("plot: {0}")]
    Backend(String),
}

/// Registers a system font with plotters once.
fn ensure_font() -> Result<(), PlotError> {
    static FONT: OnceLock<Result<(), PlotError>> = OnceLock::new();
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
        Err(PlotError::NoFont)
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

/// The mean of a 0/1 signal over the trailing `window` seconds, at every sample.
fn moving_fraction(points: &[(f64, f64)], window: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(points.len());
    let (mut start, mut sum) = (0usize, 0.0);
    for (i, &(t, v)) in points.iter().enumerate() {
        sum += v;
        while points[start].0 < t - window + 1e-12 {
            sum -= points[start].1;
            start += 1;
        }
        out.push((t, sum / (i + 1 - start) as f64));
    }
    out
}

/// One run: θ, z, the command u (in `u_unit`: N for a force, N·m for a torque) and (when the
/// controller records them) its gain signals, stacked.
pub fn plot_run(path: &Path, title: &str, trace: &Trace, u_unit: &str) -> Result<(), PlotError> {
    let u_label = format!("u ({u_unit})");
    let mut panels: Vec<(&str, Curves)> = [("theta", "θ (deg)"), ("z", "z (m)"), ("u", u_label.as_str())]
        .iter()
        .map(|&(c, label)| (label, vec![(c.to_string(), column(trace, c))]))
        .collect();
    let diagnostic = |c: &str| c == "saturated" || c.starts_with("no_rule");
    let gains: Curves =
        trace.columns.iter().skip(6).filter(|c| !diagnostic(c)).map(|g| (g.clone(), column(trace, g))).collect();
    if !gains.is_empty() {
        panels.push(("gains", gains));
    }
    // With FCs, the diagnostics as fractions of the samples in a moving 0.5-s window, so that a
    // controller that stops firing rules or sits on the force limit shows where it does.
    if trace.columns.iter().any(|c| c.starts_with("no_rule")) {
        let flags: Curves = trace
            .columns
            .iter()
            .filter(|c| diagnostic(c))
            .map(|c| (c.clone(), moving_fraction(&column(trace, c), 0.5)))
            .collect();
        panels.push(("fraction over 0.5 s", flags));
    }
    draw_panels(path, title, "t (s)", &panels, false)
}

/// Several runs overlaid, one panel per `(column, axis label)` (e.g. θ, z, kp of FC1, FC2 and
/// QFI in S3: the paper's Fig. 12).
pub fn plot_overlay(
    path: &Path,
    title: &str,
    runs: &[(String, Trace)],
    columns: &[(&str, &str)],
) -> Result<(), PlotError> {
    let panels: Vec<(&str, Curves)> = columns
        .iter()
        .map(|&(c, axis)| (axis, runs.iter().map(|(label, t)| (label.clone(), column(t, c))).collect()))
        .collect();
    draw_panels(path, title, "t (s)", &panels, false)
}

/// Curves of `y` against `x` as lines, in panels.
pub fn plot_lines(path: &Path, title: &str, x_label: &str, panels: &[(&str, Curves)]) -> Result<(), PlotError> {
    draw_panels(path, title, x_label, panels, false)
}

/// Curves of `y` against `x` with their points marked, one per label, in panels (e.g. failure
/// rate and ISE against the control delay).
pub fn plot_curves(path: &Path, title: &str, x_label: &str, panels: &[(&str, Curves)]) -> Result<(), PlotError> {
    draw_panels(path, title, x_label, panels, true)
}

/// Something drawable on any plotters backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, plotters::coord::Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static;
}

/// Draws `figure` to `path` (`.svg` or `.png`): in memory, then written whole or not at all
/// ([`crate::fsio::write_atomic`]).
fn save<F: Figure>(path: &Path, size: (u32, u32), figure: &F) -> Result<(), PlotError> {
    ensure_font()?;
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext != "svg" && ext != "png" {
        return Err(PlotError::Extension(path.to_path_buf()));
    }
    let write_error = |message: String| PlotError::Write { path: path.to_path_buf(), message };
    let bytes = if ext == "svg" {
        let mut svg = String::new();
        figure.draw(SVGBackend::with_string(&mut svg, size).into_drawing_area())?;
        svg.into_bytes()
    } else {
        use image::ImageEncoder;
        let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
        figure.draw(BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area())?;
        let mut png = Vec::new();
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(&rgb, size.0, size.1, image::ColorType::Rgb8)
            .map_err(|e| write_error(e.to_string()))?;
        png
    };
    crate::fsio::write_atomic(path, &bytes).map_err(|e| write_error(e.to_string()))
}

struct Panels<'a> {
    title: &'a str,
    x_label: &'a str,
    panels: &'a [(&'a str, Curves)],
    markers: bool,
}

impl Figure for Panels<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, plotters::coord::Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        draw(root, self.title, self.x_label, self.panels, self.markers)
    }
}

/// Draws stacked panels to `path`.
fn draw_panels(
    path: &Path,
    title: &str,
    x_label: &str,
    panels: &[(&str, Curves)],
    markers: bool,
) -> Result<(), PlotError> {
    let size = (1100u32, 260 * panels.len() as u32 + 60);
    save(path, size, &Panels { title, x_label, panels, markers })
}

/// The manipulator's motion, like the paper's Fig. 21: for each run, the arm drawn at a few
/// instants (lighter earlier) with the end effector's path and the target pose; below, every
/// run's end-effector distance to its target against time.
pub fn manipulator_figure(
    path: &Path,
    title: &str,
    params: &crate::plant::manipulator::ManipulatorParams,
    target_q: &[f64],
    runs: &[(String, &Trace)],
) -> Result<(), PlotError> {
    let arm = crate::plant::manipulator::Manipulator::new(params.clone());
    let n = arm.joints();
    let target = arm.joint_positions(target_q);
    let goal = target[n];
    let mut figure = ManipulatorFigure { title, runs: Vec::new(), target: target.iter().map(|p| (p.x, p.y)).collect() };
    for (label, trace) in runs {
        let cols: Option<Vec<usize>> =
            (1..=n).map(|i| trace.columns.iter().position(|c| *c == format!("q{i}"))).collect();
        let (Some(cols), Some(t)) = (cols, trace.columns.iter().position(|c| c == "t")) else {
            return Err(PlotError::NoJointAngles { label: label.clone(), joints: n });
        };
        let q = |r: &Vec<f64>| cols.iter().map(|&c| r[c]).collect::<Vec<f64>>();
        let t_end = trace.rows.last().map_or(0.0, |r| r[t]);
        let mut poses = Vec::new();
        for at in [0.0, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, t_end] {
            if let Some(r) = trace.rows.iter().find(|r| r[t] >= at - 1e-9) {
                poses.push((r[t], arm.joint_positions(&q(r)).iter().map(|p| (p.x, p.y)).collect()));
            }
        }
        let ee: Vec<(f64, f64)> = trace.rows.iter().map(|r| arm.end_effector(&q(r))).map(|p| (p.x, p.y)).collect();
        let dist: Vec<(f64, f64)> =
            trace.rows.iter().map(|r| (r[t], (arm.end_effector(&q(r)) - goal).norm())).collect();
        figure.runs.push(ManipulatorPanel { label: label.clone(), poses, path: ee, distance: dist, t_end });
    }
    let size = (560 * runs.len().max(1) as u32, 900);
    save(path, size, &figure)
}

struct ManipulatorPanel {
    label: String,
    /// (t, joint positions from the base to the end effector).
    poses: Vec<(f64, Vec<(f64, f64)>)>,
    path: Vec<(f64, f64)>,
    distance: Vec<(f64, f64)>,
    t_end: f64,
}

struct ManipulatorFigure<'a> {
    title: &'a str,
    runs: Vec<ManipulatorPanel>,
    target: Vec<(f64, f64)>,
}

impl Figure for ManipulatorFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, plotters::coord::Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| PlotError::Backend(e.to_string());
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(self.title, ("sans-serif", 18)).map_err(err)?;
        let (top, bottom) = root.split_vertically(root.dim_in_pixel().1 * 2 / 3);
        let reach: f64 =
            self.target.windows(2).map(|w| ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt()).sum::<f64>();
        let reach = reach.max(1e-6) * 1.05;
        for (area, run) in top.split_evenly((1, self.runs.len().max(1))).iter().zip(&self.runs) {
            let mut chart = ChartBuilder::on(area)
                .caption(&run.label, ("sans-serif", 14))
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(40)
                .build_cartesian_2d(-reach..reach, -reach..reach)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("x (m)")
                .y_desc("y (m)")
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(err)?;
            chart
                .draw_series(LineSeries::new(self.target.clone(), BLACK.stroke_width(2)))
                .map_err(err)?
                .label("target pose")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK));
            let k = run.poses.len().max(2) - 1;
            for (j, (_, pose)) in run.poses.iter().enumerate() {
                let shade = 0.25 + 0.75 * j as f64 / k as f64;
                let color = RGBColor(0, 0, 255).mix(shade);
                chart.draw_series(LineSeries::new(pose.clone(), color.stroke_width(1))).map_err(err)?;
                chart.draw_series(pose.iter().map(|p| Circle::new(*p, 2, color.filled()))).map_err(err)?;
            }
            chart
                .draw_series(LineSeries::new(run.path.clone(), RED.stroke_width(1)))
                .map_err(err)?
                .label("end-effector path")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], RED));
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .draw()
                .map_err(err)?;
        }
        let curves: Curves = self.runs.iter().map(|r| (r.label.clone(), r.distance.clone())).collect();
        let t_end = self.runs.iter().map(|r| r.t_end).fold(1e-9, f64::max);
        let y_max = curves.iter().flat_map(|c| &c.1).map(|p| p.1).filter(|v| v.is_finite()).fold(1e-6, f64::max);
        let mut chart = ChartBuilder::on(&bottom)
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, 0.0..y_max * 1.05)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("end-effector distance to target (m)")
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        for (k, (name, c)) in curves.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(c.iter().copied().filter(|p| p.1.is_finite()), color.stroke_width(1)))
                .map_err(err)?
                .label(name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
        Ok(())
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
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| PlotError::Backend(e.to_string());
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

/// One panel of a heat map: a label and the values on the grid, row-major (`y` outer).
pub type HeatPanel = (String, Vec<f64>);

/// A point marked on every panel of a heat map: a name, its (x, y), and whether it is a design
/// point (a circle) or a test point (a cross).
pub type HeatMark = (String, f64, f64, bool);

/// The axes, scale and marks of [`heat_maps`].
pub struct HeatMaps<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub xs: &'a [f64],
    pub ys: &'a [f64],
    /// What the colour shows, and the value drawn darkest (white is 0).
    pub value_label: &'a str,
    pub max: f64,
    /// Format a cell's value printed in it (cells are labelled when there are at most 400).
    pub cell_text: fn(f64) -> String,
    pub marks: &'a [HeatMark],
}

/// Heat maps side by side, one per panel, on the same grid and colour scale (white at 0 to
/// dark red at `max`; grey where a value is NaN), with the marks on each.
pub fn heat_maps(path: &Path, maps: &HeatMaps<'_>, panels: &[HeatPanel]) -> Result<(), PlotError> {
    let cols = panels.len().clamp(1, 3);
    let rows = panels.len().div_ceil(cols).max(1);
    let size = (420 * cols as u32 + 40, 380 * rows as u32 + 70);
    save(path, size, &Heat { maps, panels, grid: (rows, cols) })
}

struct Heat<'a> {
    maps: &'a HeatMaps<'a>,
    panels: &'a [HeatPanel],
    grid: (usize, usize),
}

fn heat_colour(v: f64, max: f64) -> RGBColor {
    if v.is_nan() {
        return RGBColor(190, 190, 190);
    }
    let t = if max > 0.0 { (v / max).clamp(0.0, 1.0) } else { 0.0 };
    // White → orange → dark red.
    let (r, g, b) = if t < 0.5 {
        let s = t / 0.5;
        (255.0, 255.0 - 120.0 * s, 255.0 - 215.0 * s)
    } else {
        let s = (t - 0.5) / 0.5;
        (255.0 - 125.0 * s, 135.0 - 135.0 * s, 40.0 - 40.0 * s)
    };
    RGBColor(r as u8, g as u8, b as u8)
}

impl Figure for Heat<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, plotters::coord::Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| PlotError::Backend(e.to_string());
        let m = self.maps;
        root.fill(&WHITE).map_err(err)?;
        let title = format!("{}  ·  colour: {} (white 0, dark red ≥ {})", m.title, m.value_label, m.max);
        let root = root.titled(&title, ("sans-serif", 16)).map_err(err)?;
        let half = |v: &[f64]| if v.len() > 1 { (v[1] - v[0]).abs() / 2.0 } else { 0.5 };
        let (hx, hy) = (half(m.xs), half(m.ys));
        let (x0, x1) = (m.xs[0] - hx, m.xs[m.xs.len() - 1] + hx);
        let (y0, y1) = (m.ys[0] - hy, m.ys[m.ys.len() - 1] + hy);
        let label_cells = m.xs.len() * m.ys.len() <= 400;
        for (area, (label, values)) in root.split_evenly(self.grid).iter().zip(self.panels) {
            let mut chart = ChartBuilder::on(area)
                .caption(label, ("sans-serif", 13))
                .margin(8)
                .x_label_area_size(34)
                .y_label_area_size(56)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(m.x_label)
                .y_desc(m.y_label)
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(err)?;
            let cells =
                m.ys.iter().enumerate().flat_map(|(j, y)| m.xs.iter().enumerate().map(move |(i, x)| (i, j, *x, *y)));
            chart
                .draw_series(cells.clone().map(|(i, j, x, y)| {
                    let v = values.get(j * m.xs.len() + i).copied().unwrap_or(f64::NAN);
                    Rectangle::new([(x - hx, y - hy), (x + hx, y + hy)], heat_colour(v, m.max).filled())
                }))
                .map_err(err)?;
            if label_cells {
                chart
                    .draw_series(cells.map(|(i, j, x, y)| {
                        let v = values.get(j * m.xs.len() + i).copied().unwrap_or(f64::NAN);
                        let style =
                            ("sans-serif", 10).into_font().color(&BLACK).pos(plotters::style::text_anchor::Pos::new(
                                plotters::style::text_anchor::HPos::Center,
                                plotters::style::text_anchor::VPos::Center,
                            ));
                        Text::new((m.cell_text)(v), (x, y), style)
                    }))
                    .map_err(err)?;
            }
            for (name, x, y, design) in m.marks {
                let p = (*x, *y);
                if *design {
                    chart.draw_series(std::iter::once(Circle::new(p, 7, BLUE.stroke_width(2)))).map_err(err)?;
                } else {
                    chart.draw_series(std::iter::once(Cross::new(p, 7, BLUE.stroke_width(2)))).map_err(err)?;
                }
                chart
                    .draw_series(std::iter::once(Text::new(
                        name.clone(),
                        (*x + hx * 0.25, *y + hy * 0.35),
                        ("sans-serif", 12).into_font().color(&BLUE),
                    )))
                    .map_err(err)?;
            }
        }
        root.present().map_err(err)?;
        Ok(())
    }
}

/// One panel of a bar chart: its axis label and one bar per series (`None`: no bar, e.g. a
/// controller that fails at the situation itself; drawn as a cross at 0).
pub type Bars = (String, Vec<Option<f64>>);

/// Bars side by side, one panel per entry of `panels` (each with its own scale), the series
/// (e.g. controllers) in the same colours in every panel (`qfi margins --plot`).
pub fn plot_bars(path: &Path, title: &str, series: &[String], panels: &[Bars]) -> Result<(), PlotError> {
    let size = (900u32, 220 * panels.len().max(1) as u32 + 60 + 18 * series.len() as u32);
    save(path, size, &BarFigure { title, series, panels })
}

struct BarFigure<'a> {
    title: &'a str,
    series: &'a [String],
    panels: &'a [Bars],
}

impl Figure for BarFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, plotters::coord::Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| PlotError::Backend(e.to_string());
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(self.title, ("sans-serif", 18)).map_err(err)?;
        let legend_height = 18 * self.series.len() as u32 + 10;
        let (chart_area, legend) = root.split_vertically(root.dim_in_pixel().1.saturating_sub(legend_height));
        let n = self.series.len().max(1);
        for (area, (label, bars)) in chart_area.split_evenly((self.panels.len().max(1), 1)).iter().zip(self.panels) {
            let top = bars.iter().flatten().copied().filter(|v| v.is_finite()).fold(1e-12, f64::max) * 1.1;
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(10)
                .y_label_area_size(70)
                .build_cartesian_2d(-0.5..(n as f64 - 0.5), 0.0..top)
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .y_desc(label.as_str())
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(err)?;
            for (i, bar) in bars.iter().enumerate() {
                let color = PALETTE[i % PALETTE.len()];
                let x = i as f64;
                match bar {
                    Some(v) if v.is_finite() => {
                        chart
                            .draw_series(std::iter::once(Rectangle::new(
                                [(x - 0.35, 0.0), (x + 0.35, *v)],
                                color.filled(),
                            )))
                            .map_err(err)?;
                    }
                    _ => {
                        chart
                            .draw_series(std::iter::once(Cross::new((x, 0.0), 6, color.stroke_width(2))))
                            .map_err(err)?;
                    }
                }
            }
        }
        for (i, name) in self.series.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let y = 5 + 18 * i as i32;
            legend.draw(&Rectangle::new([(20, y), (34, y + 12)], color.filled())).map_err(err)?;
            legend.draw(&Text::new(name.clone(), (42, y), ("sans-serif", 12))).map_err(err)?;
        }
        root.present().map_err(err)?;
        Ok(())
    }
}
