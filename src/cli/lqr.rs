//! `qfi lqr show`: the linear-quadratic regulator `lqr:Q1,…,Qn/R` designs for a plant — the
//! linearisation, its sampled form, the gains and the poles (DESIGN §3.5).

use clap::{Args, Subcommand};
use serde_json::json;

use super::plant::PlantCommand;
use super::{CliError, emit};
use qfi::control::lqr::{LqrDesign, LqrWeights};
use qfi::sim::plant_name::PlantId;
use qfi::sim::scenario::Catalogue;

#[derive(Debug, Subcommand)]
pub enum LqrCommand {
    /// The LQR's design on the plant's nominal parameters: the equilibrium, A and B, their
    /// zero-order-hold form at the situation's sample period, the gains K (u = u* − K·(x − x*))
    /// and the open- and closed-loop poles.
    Show(ShowArgs),
}

#[derive(Debug, Args)]
pub struct ShowArgs {
    /// The weights: `lqr:Q1,…,Qn/R` (Q's diagonal, one per state; R the input's), or `Q1,…/R`.
    pub spec: String,
    /// Plant: cartpole (default), cartpole-physical, wip, or a plant file (FILE.json, or an FMU
    /// with Model Exchange).
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
    /// The situation whose sample period the design is for [default: the plant's first design
    /// situation]; the plant's parameters are its nominal ones whatever the situation's.
    #[arg(long)]
    pub situation: Option<String>,
    /// Override situation fields (repeatable; ts changes the design, plant parameters do not).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: LqrCommand) -> Result<(), CliError> {
    match cmd {
        LqrCommand::Show(a) => {
            let plant = a.plant.clone();
            super::plant::dispatch(&plant, None, a)
        }
    }
}

impl PlantCommand for ShowArgs {
    fn run<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Result<(), CliError> {
        let text = self.spec.strip_prefix("lqr:").unwrap_or(&self.spec);
        let weights = LqrWeights::parse(text).map_err(CliError::bad)?;
        let default = plant.design_situation();
        let name = self.situation.as_deref().unwrap_or(&default);
        let situation = super::plant::load_situation(plant, &scenario, "--situation", name, &self.set, None)?;
        let (design, states) = scenario.lqr(&situation, &weights).map_err(CliError::bad)?;
        let poles = |z: Vec<nalgebra::Complex<f64>>| -> Vec<serde_json::Value> {
            z.iter()
                .map(|z| {
                    let s = z.ln() / design.ts;
                    json!({"z": [z.re, z.im], "abs": z.norm(), "s": [s.re, s.im]})
                })
                .collect()
        };
        let v = json!({
            "plant": plant.to_string(),
            "situation": S::situation_name(&situation),
            "ts": design.ts,
            "states": states,
            "q": weights.q,
            "r": weights.r,
            "x_eq": design.x_eq,
            "u_eq": design.u_eq,
            "a": rows(&design.a),
            "b": design.b.as_slice(),
            "ad": rows(&design.ad),
            "bd": design.bd.as_slice(),
            "p": rows(&design.p),
            "k": design.k,
            "open_loop_poles": poles(design.open_loop_poles()),
            "closed_loop_poles": poles(design.closed_loop_poles()),
        });
        if self.json {
            return emit(None, &format!("{v}\n"));
        }
        emit(None, &summary(&design, &states, plant, S::situation_name(&situation), &weights))
    }
}

/// A matrix as a list of its rows.
fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// The design as text.
fn summary(d: &LqrDesign, states: &[String], plant: &PlantId, situation: &str, w: &LqrWeights) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "LQR of {plant} (nominal parameters) at Ts = {} s ({situation}'s): Q = diag({}), R = {}",
        d.ts,
        w.q.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(", "),
        w.r
    );
    let _ = writeln!(s, "  states: {}", states.join(", "));
    let _ = writeln!(s, "  equilibrium: x* = {:?}, u* = {}", d.x_eq, d.u_eq);
    let matrix = |s: &mut String, name: &str, m: &nalgebra::DMatrix<f64>| {
        for (i, r) in m.row_iter().enumerate() {
            let cells: Vec<String> = r.iter().map(|v| format!("{v:>13.6e}")).collect();
            let _ = writeln!(s, "  {:<3}{}", if i == 0 { name } else { "" }, cells.join(" "));
        }
    };
    matrix(&mut s, "A", &d.a);
    let _ = writeln!(s, "  B  {}", d.b.iter().map(|v| format!("{v:>13.6e}")).collect::<Vec<_>>().join(" "));
    matrix(&mut s, "Ad", &d.ad);
    let _ = writeln!(s, "  Bd {}", d.bd.iter().map(|v| format!("{v:>13.6e}")).collect::<Vec<_>>().join(" "));
    let _ = writeln!(
        s,
        "  K  {}   (u = u* − K·(x − x*))",
        d.k.iter().map(|v| format!("{v:>13.6e}")).collect::<Vec<_>>().join(" ")
    );
    let poles = |s: &mut String, title: &str, z: Vec<nalgebra::Complex<f64>>| {
        let _ = writeln!(s, "  {title}:");
        for z in z {
            let c = z.ln() / d.ts;
            let _ = writeln!(
                s,
                "    z = {:>10.6} {:+.6}i   |z| = {:.6}   s = ln(z)/Ts = {:>10.4} {:+.4}i",
                z.re,
                z.im,
                z.norm(),
                c.re,
                c.im
            );
        }
    };
    poles(&mut s, "open-loop poles (Ad)", d.open_loop_poles());
    poles(&mut s, "closed-loop poles (Ad − Bd·K)", d.closed_loop_poles());
    s
}
