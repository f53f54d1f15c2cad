//! The cells of a report's Markdown tables, as every plant family's rows write them: a mean
//! with its interval, a number, a percentage, a p-value; `—` for what was not measured (NaN).

/// A mean with its interval, `d` decimals; `—` for NaN.
/// Text for a Markdown table cell: `|` escaped and control characters (a newline, a tab)
/// shown as `\n`, `\t`, so that a name from a file or a path cannot break the table.
pub fn cell(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '|' => out.push_str("\\|"),
            c if c.is_control() => out.extend(c.escape_default()),
            c => out.push(c),
        }
    }
    out
}

pub fn ci(mean: f64, ci: [f64; 2], d: usize) -> String {
    if mean.is_nan() {
        "—".into()
    } else if ci[0].is_nan() {
        format!("{mean:.d$}")
    } else {
        format!("{mean:.d$} [{:.d$}, {:.d$}]", ci[0], ci[1])
    }
}

pub fn num(x: f64, decimals: usize) -> String {
    if x.is_nan() { "—".into() } else { format!("{x:.decimals$}") }
}

pub fn percent(x: f64) -> String {
    if x.is_nan() { "—".into() } else { format!("{:.1} %", 100.0 * x) }
}

pub fn p_value(p: f64) -> String {
    if p < 0.001 { "p < 0.001".into() } else { format!("p = {p:.3}") }
}

/// A comparison with the reference as a cell: each test's verdict with its p-value, the
/// compared metric (`metric`, as the table heads it) with the number of seeds both kept up.
pub fn versus(c: &super::stats::Comparison, metric: &str) -> String {
    let mut s = format!("failures: {} ({})", c.failures.verdict.as_str(), p_value(c.failures.p));
    match &c.on_metric {
        Some(t) => s.push_str(&format!("; {metric}: {} ({}, {} runs)", t.verdict.as_str(), p_value(t.p), t.runs)),
        None => s.push_str(&format!("; {metric}: no seed both kept up")),
    }
    s
}
