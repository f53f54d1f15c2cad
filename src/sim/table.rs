//! The cells of a report's Markdown tables, as every plant family's rows write them: a mean
//! with its interval, a number, a percentage, a p-value; `—` for what was not measured (NaN).

/// A mean with its interval, `d` decimals; `—` for NaN.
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
