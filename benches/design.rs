//! The design steps a user waits for (issue #18's last two rows): the SCO chain (`qfi sco
//! train`) and the manipulator's whole design (`qfi sco arm`). Whole runs take seconds to
//! minutes, so criterion times the same work at a smaller size, ten samples each: the chain on
//! a 100,000-row teaching signal, and the arm's four design stages with each GA cut to one or
//! two generations. `benches/sco_train.sh` times the chain on 10⁶ rows and `qfi sco arm` is
//! timed whole (`benches/README.md`).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use qfi::control::teaching::TeachingSignal;
use qfi::sco::manipulator::{DEFAULT_CRITERION, DesignSettings, design};
use qfi::sco::train::{StageControl, TrainConfig, train};
use qfi::sco::{RunControl, ga};
use qfi::sim::manipulator::ManipulatorSituation;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// `rows` samples of damped swings from random starts under a state-dependent gain schedule:
/// `(t, e, ė, ∫e) → (kp, kd, ki)`, smooth in |e| and |ė| as a state-coded teaching signal is.
fn teaching_signal(rows: usize, seed: u64) -> TeachingSignal {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(rows);
    while out.len() < rows {
        let (a, w, phase) =
            (rng.random_range(0.05..0.3), rng.random_range(3.0..6.0), rng.random_range(0.0..std::f64::consts::TAU));
        let mut ie = 0.0;
        for k in 0..4000.min(rows - out.len()) {
            let t = k as f64 * 5e-3;
            let decay = (-0.8 * t).exp();
            let e = a * decay * (w * t + phase).cos();
            let de = -a * decay * (0.8 * (w * t + phase).cos() + w * (w * t + phase).sin());
            ie += e * 5e-3;
            let kp = 300.0 + 400.0 * (e.abs() / 0.3).min(1.0) + 50.0 * (de.abs() / 2.0).min(1.0);
            let kd = 40.0 + 60.0 * (de.abs() / 2.0).min(1.0);
            let ki = 10.0 + 30.0 * (1.0 - (e.abs() / 0.3).min(1.0));
            out.push([t, e, de, ie, kp, kd, ki]);
        }
    }
    TeachingSignal { rows: out, meta: Vec::new() }
}

fn silent(_: &str, _: usize) -> Box<dyn ga::Observer> {
    Box::new(ga::Silent)
}

fn chain(c: &mut Criterion) {
    let ts = teaching_signal(100_000, 1);
    let config = TrainConfig::default();
    c.bench_function("design/sco_train_100k_rows", |b| {
        b.iter(|| {
            let control = |_: &str| RunControl::default();
            let mut observer = silent;
            let out = train(black_box(&ts), &config, StageControl { control: &control, observer: &mut observer });
            black_box(out.expect("the chain runs").expect("not interrupted").1.error_engine)
        })
    });
}

fn arm_design(c: &mut Criterion) {
    let situation = ManipulatorSituation::preset("nominal").expect("nominal");
    let settings = DesignSettings {
        situation,
        more: Vec::new(),
        design_family: None,
        criterion: DEFAULT_CRITERION.parse().expect("criterion"),
        noise_seeds: 1,
        max_gains: [10000.0, 3000.0, 3000.0],
        segments: 4,
        generations: [2, 1, 1],
        population: 32,
        stage_generations: [2, 2, 2],
        max_lag: 20,
        seed: 1,
        core: Default::default(),
        anchor: None,
    };
    let dir = tempfile::tempdir().expect("a temporary directory");
    c.bench_function("design/sco_arm_short", |b| {
        b.iter(|| {
            let control = |_: &str| RunControl::default();
            let mut observer = silent;
            let out = design(&settings, dir.path(), StageControl { control: &control, observer: &mut observer });
            black_box(out.expect("the design runs").qfi.state.best_fitness)
        })
    });
}

/// Issue #48: what `sco qfi --design-family … --count 20` and `sco pid` pay per genome — the
/// shipped robust QFI controller and its GA-PID judged over the design family's first 20 draws
/// × 3 noise seeds (60 runs) — and the LQR's design on the cart-pole (linearisation, zero-order
/// hold, Riccati equation).
fn on_design_draws(c: &mut Criterion) {
    use qfi::control::ControllerSpec;
    use qfi::sim::balance::BalanceLoop;
    use qfi::sim::scenario::Scenario;
    let scenario = BalanceLoop { model: qfi::plant::CartPoleModel::Paper };
    let family = qfi::sim::family::Family::read(std::path::Path::new("kb/families/cartpole-moderate-design.json"))
        .expect("the design family");
    let draws = family.draw(&scenario, 20).expect("its draws");
    let criterion: qfi::sco::Criterion = "cvar(0.2, ise+2e-4*entropy_controller)".parse().expect("criterion");
    for (name, spec) in [
        (
            "design/qfi_genome_on_20_draws_x3_seeds",
            "qfi:kb/cartpole/robust/kb1.json,kb/cartpole/robust/kb2.json@kb/cartpole/robust/qfi.json",
        ),
        ("design/pid_genome_on_20_draws_x3_seeds", "pid:kb/cartpole/robust/pid.json"),
    ] {
        let spec = ControllerSpec::load(spec, qfi::control::Drives::Loop).expect("the shipped controller");
        c.bench_function(name, |b| {
            b.iter(|| {
                let mut scores = Vec::with_capacity(60);
                for s in &draws {
                    for seed in 1..=3 {
                        let m = scenario.run(s, &spec, seed).expect("a run");
                        scores.push(criterion.penalised(&m, 20.0));
                    }
                }
                black_box(criterion.aggregate().combine(&mut scores))
            })
        });
    }
    let s1 = qfi::sim::situation::BalanceSituation::preset("S1").expect("S1");
    let weights = qfi::control::lqr::LqrWeights::parse("25,1,4,1/0.04").expect("weights");
    c.bench_function("design/lqr_cartpole", |b| {
        b.iter(|| {
            black_box(qfi::sim::run::balance_lqr(&s1, qfi::plant::CartPoleModel::Paper, &weights).expect("lqr").k)
        })
    });
}

criterion_group! {
    name = benches;
    // No HTML plots: criterion would draw them with this crate's plotters build, whose text
    // needs a registered font.
    config = Criterion::default().without_plots().sample_size(10);
    targets = chain, arm_design, on_design_draws
}
criterion_main!(benches);
