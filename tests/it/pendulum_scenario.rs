//! The "adding a plant" recipe of docs/ARCHITECTURE.md, followed outside the crate: a one-link
//! pendulum balanced upright by a PID joins the closed-loop seam ([`Scenario`] to run,
//! [`Design`] to design with, [`Reporting`] for its rows) in this one file and gets the Monte
//! Carlo report, its intervals and tests, and a design criterion for free; one more line
//! ([`qfi::sim::scenario::OneGate`]) gives it the QFI gate's GA.

use qfi::control::{Controller, ControllerError, GainSchedule, Gains, PidController, PidCore};
use qfi::plant::{Integrator, Plant, Rk4, StepOutcome};
use qfi::sco::pid::{GainCoding, PidTuning};
use qfi::sco::{Criterion, GaConfig, RunControl};
use qfi::sim::report::run_report;
use qfi::sim::scenario::{Cell, Design, Reporting, RunMetrics, Scenario};
use qfi::sim::stats::{Comparison, Verdict, Z95, wilson};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

// Step 1: the plant. θ from upright, torque u at the pivot: m·l²·θ̈ = m·g·l·sin θ − b·θ̇ + u.
struct Pendulum {
    m: f64,
    l: f64,
    b: f64,
}

impl Plant for Pendulum {
    fn state_len(&self) -> usize {
        2
    }
    fn input_len(&self) -> usize {
        1
    }
    fn derivative(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let inertia = self.m * self.l * self.l;
        dx[0] = x[1];
        dx[1] = (self.m * 9.81 * self.l * x[0].sin() - self.b * x[1] + u[0]) / inertia;
    }
}

// Step 2: its situation and metrics.
#[derive(Debug, Clone, Serialize)]
struct Situation {
    name: String,
    theta0: f64,
    sensor_noise: f64,
}

#[derive(Debug, Clone, Serialize)]
struct Metrics {
    ise: f64,
    control_effort: f64,
    failed: bool,
    t_end: f64,
}

impl RunMetrics for Metrics {
    const TERMS: &'static [&'static str] = &["ise", "control_effort"];
    fn term(&self, i: usize) -> f64 {
        [self.ise, self.control_effort][i]
    }
    fn failed(&self) -> bool {
        self.failed
    }
    fn t_end(&self) -> f64 {
        self.t_end
    }
}

// Step 3: the closed loop and the report row.
#[derive(Debug)]
struct PendulumLoop;

const DT: f64 = 0.001;
const TS: f64 = 0.01;
const DURATION: f64 = 5.0;
const U_MAX: f64 = 20.0;

#[derive(Debug, Serialize)]
struct Row {
    situation: String,
    controller: String,
    failures: usize,
    failure_ci95: [f64; 2],
    reference: Option<Comparison>,
}

impl Scenario for PendulumLoop {
    type Situation = Situation;
    type Spec = Gains;
    type Metrics = Metrics;

    fn situation_name(s: &Situation) -> &str {
        &s.name
    }
    fn label(g: &Gains) -> String {
        format!("pid:{},{},{}", g.kp, g.kd, g.ki)
    }

    fn run(&self, s: &Situation, gains: &Gains, seed: u64) -> Result<Metrics, ControllerError> {
        Ok(self.run_controller(s, Self::fixed_pid(s, &[*gains], &PidCore::default()).as_mut(), seed))
    }

    fn duration(_: &Situation) -> f64 {
        DURATION
    }
}

impl Design for PendulumLoop {
    fn run_controller(&self, s: &Situation, controller: &mut dyn Controller, seed: u64) -> Metrics {
        let plant = Pendulum { m: 1.0, l: 0.5, b: 0.01 };
        let noise = Normal::new(0.0, s.sensor_noise).expect("a finite, non-negative sigma");
        let mut rng = StdRng::seed_from_u64(seed);
        controller.reset();
        let (mut x, mut u) = ([s.theta0, 0.0], [0.0]);
        let mut m = Metrics { ise: 0.0, control_effort: 0.0, failed: false, t_end: DURATION };
        let substeps = (TS / DT).round() as usize;
        let mut rk4 = Rk4::new(2);
        for k in 0..(DURATION / TS).round() as usize {
            controller.control(k as f64 * TS, &[x[0] + noise.sample(&mut rng)], &mut u);
            let applied = u[0].clamp(-U_MAX, U_MAX);
            for j in 0..substeps {
                let t = k as f64 * TS + j as f64 * DT;
                let fell = rk4.step(&plant, t, &mut x, &[applied], DT) != StepOutcome::Ok || x[0].abs() > 1.5;
                if fell {
                    m.failed = true;
                    m.t_end = t + DT;
                    return m;
                }
                m.ise += DT * x[0] * x[0];
                m.control_effort += DT * applied * applied;
            }
        }
        m
    }

    fn joints(_: &Situation) -> usize {
        1
    }

    fn sample_period(_: &Situation) -> f64 {
        TS
    }

    fn pid<'c, G: GainSchedule + 'c>(_: &Situation, schedules: Vec<G>, core: &PidCore) -> Box<dyn Controller + 'c> {
        let Some(g) = schedules.into_iter().next() else { unreachable!("one joint") };
        Box::new(PidController::with_core(g, TS, U_MAX, core))
    }
}

impl Reporting for PendulumLoop {
    type Row = Row;
    const COMPARED: &'static str = "ise";

    fn compared(m: &Metrics) -> f64 {
        m.ise
    }

    fn summarise(cell: Cell<'_, Self>, runs: &[Metrics], reference: Option<Comparison>) -> Row {
        let failures = runs.iter().filter(|m| m.failed).count();
        let (lo, hi) = wilson(failures, runs.len(), Z95);
        Row {
            situation: cell.situation.name.clone(),
            controller: Self::label(cell.spec),
            failures,
            failure_ci95: [lo, hi],
            reference,
        }
    }

    fn markdown(rows: &[Row]) -> String {
        rows.iter().map(|r| format!("| {} | {} | {} |\n", r.situation, r.controller, r.failures)).collect()
    }
}

#[test]
fn a_plant_outside_the_crate_gets_the_report_and_the_criterion() {
    let situations = vec![
        (Situation { name: "small".into(), theta0: 0.1, sensor_noise: 0.002 }, None),
        (Situation { name: "large".into(), theta0: 0.4, sensor_noise: 0.01 }, None),
    ];
    let good = Gains { kp: 40.0, kd: 4.0, ki: 5.0 };
    // Too weak to hold 0.5 kg at 0.5 m upright: m·g·l ≈ 2.45 N·m/rad against kp = 1.
    let weak = Gains { kp: 1.0, kd: 0.1, ki: 0.0 };
    let seeds: Vec<u64> = (1..=30).collect();
    let rows = run_report(&PendulumLoop, &situations, &[weak, good], &seeds, Some(0)).unwrap();
    assert_eq!(rows.len(), 4);
    for r in &rows {
        if r.controller == PendulumLoop::label(&good) {
            assert_eq!(r.failures, 0, "{r:?}");
            let c = r.reference.as_ref().expect("compared with the weak PID");
            assert_eq!(c.failures.verdict, Verdict::Better, "{r:?}");
        } else {
            assert_eq!(r.failures, 30, "{r:?}");
            assert!(r.reference.is_none());
        }
    }
    // The JSON names the compared metric as the scenario does.
    let json = serde_json::to_string(&rows[1]).unwrap();
    assert!(
        json.contains(r#""reference":{"controller":"pid:1,0.1,0","failures":{"#) && json.contains(r#""ise":null"#),
        "{json}"
    );
    // A criterion parses against the pendulum's own metric names and penalises a fall.
    let c: Criterion<Metrics> = "ise+0.001*control_effort".parse().unwrap();
    let kept = PendulumLoop.run(&situations[0].0, &good, 1).unwrap();
    assert!((c.penalised(&kept, DURATION) - (kept.ise + 0.001 * kept.control_effort)).abs() < 1e-15);
    let fell = PendulumLoop.run(&situations[0].0, &weak, 1).unwrap();
    assert!(c.penalised(&fell, DURATION) > 1e3);
    assert!("iae".parse::<Criterion<Metrics>>().is_err());
}

#[test]
fn the_ga_pid_designs_the_new_plants_pid() {
    let situations = vec![Situation { name: "design".into(), theta0: 0.2, sensor_noise: 0.002 }];
    let criterion: Criterion<Metrics> = "ise+0.0001*control_effort".parse().unwrap();
    let tuning =
        PidTuning::new(PendulumLoop, situations, criterion, vec![1, 2], [100.0, 20.0, 20.0], GainCoding::Linear);
    assert_eq!(tuning.genes.len(), 3);
    let config = GaConfig { population: 16, generations: 8, seed: 7, ..GaConfig::default() };
    let r = qfi::sco::ga::run(&tuning, &config, &[], &RunControl::default(), &mut qfi::sco::ga::Silent).unwrap();
    let best = tuning.gains(&r.best)[0];
    // The design holds the pendulum on every seed, and beats a hand-picked PID on its own
    // criterion.
    assert!(r.state.best_fitness < 1.0, "{best:?}: {}", r.state.best_fitness);
    let hand = tuning.score(&[Gains { kp: 10.0, kd: 1.0, ki: 0.0 }]);
    assert!(r.state.best_fitness < hand, "GA {} vs hand {hand}", r.state.best_fitness);
    assert_eq!(tuning.score(&[best]), r.state.best_fitness);
}

#[test]
fn a_plant_that_records_no_trace_is_refused_a_teaching_signal_not_given_an_empty_one() {
    use qfi::sco::teach::{Coding, SignalError, SignalProvenance, Teaching};
    // The pendulum's scenario does not override `run_recorded`: its runs have no trace.
    let situations = vec![Situation { name: "design".into(), theta0: 0.2, sensor_noise: 0.002 }];
    let criterion: Criterion<Metrics> = "ise".parse().unwrap();
    let teach = Teaching::new(
        PendulumLoop,
        situations,
        criterion,
        vec![1],
        Coding::Time { segments: 2 },
        [100.0, 20.0, 20.0],
        GainCoding::Linear,
    )
    .unwrap();
    let x = teach.constant(&[Gains { kp: 10.0, kd: 1.0, ki: 0.0 }]);
    let about = SignalProvenance {
        plant: "pendulum",
        start_from: None,
        seed: 1,
        generations: 0,
        variant_keys: &[],
        design_family: None,
    };
    let err = teach.signal(&x, 0.0, &about).unwrap_err();
    assert_eq!(err, SignalError::NoTrace { plant: "pendulum".into() });
    assert_eq!(err.to_string(), "pendulum: its runs record no trace, so they give no teaching signal");
}

// Step 4 (optional): its QFI is one gate over every FC.
impl qfi::sim::scenario::OneGate for PendulumLoop {}

#[test]
fn one_line_gives_the_new_plant_the_qfi_gates_ga() {
    use qfi::sco::Fitness;
    use qfi::sco::qfi::{PAPER_DECODINGS, QfiTuning};
    let read = |p: &str| qfi::fuzzy::format::read_engine(std::path::Path::new(p), Default::default()).unwrap();
    let kbs = [read("kb/cartpole/kb1.json"), read("kb/cartpole/kb2.json")];
    let situations = vec![Situation { name: "design".into(), theta0: 0.2, sensor_noise: 0.002 }];
    let criterion: Criterion<Metrics> = "ise".parse().unwrap();
    let tuning = QfiTuning::new(
        PendulumLoop,
        kbs.iter().collect(),
        situations,
        criterion,
        vec![1, 2],
        None,
        10,
        &PAPER_DECODINGS,
    );
    // Four option genes and the three scaling factors, each up to twice the top of its range.
    let tops = qfi::control::qfi::output_ranges(&kbs.iter().collect::<Vec<_>>()).map(|(_, hi)| hi);
    assert_eq!(tuning.genes().len(), 7);
    assert_eq!(tuning.genes()[4..], tops.map(|hi| qfi::sco::Gene::Real { lo: 0.0, hi: 2.0 * hi }));
    let config = GaConfig { population: 8, generations: 3, seed: 7, ..GaConfig::default() };
    let starts = tuning.starts();
    let r = qfi::sco::ga::run(&tuning, &config, &starts, &RunControl::default(), &mut qfi::sco::ga::Silent).unwrap();
    // The QFI it found holds the pendulum on both seeds, scores what the GA said, and is no
    // worse than the default settings it started from.
    assert!(r.state.best_fitness < 1.0, "{}", r.state.best_fitness);
    assert_eq!(tuning.score(&tuning.config(&r.best)), r.state.best_fitness);
    assert!(starts.iter().all(|s| tuning.evaluate(s) >= r.state.best_fitness));
}
