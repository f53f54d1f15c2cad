//! The GA engine: known optima, elitism, reproducibility across thread counts, and a killed
//! then resumed run that ends where an uninterrupted one does.

use qfi::sco::ga::{self, Fitness, GaConfig, Gene, RunControl, Silent, StopReason};

struct Function {
    name: &'static str,
    genes: Vec<Gene>,
    f: fn(&[f64]) -> f64,
}

impl Fitness for Function {
    fn genes(&self) -> &[Gene] {
        &self.genes
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        (self.f)(x)
    }
    fn fingerprint(&self) -> String {
        format!("{} {:?}", self.name, self.genes)
    }
}

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2).map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2)).sum()
}

fn rastrigin(x: &[f64]) -> f64 {
    10.0 * x.len() as f64 + x.iter().map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos()).sum::<f64>()
}

fn real(n: usize, lo: f64, hi: f64) -> Vec<Gene> {
    vec![Gene::Real { lo, hi }; n]
}

fn solve(p: &Function, population: usize, generations: usize, seed: u64) -> ga::GaResult {
    let config = GaConfig { population, generations, seed, ..GaConfig::default() };
    ga::run(p, &config, &[], &RunControl::default(), &mut Silent).unwrap()
}

#[test]
fn finds_known_optima_for_every_seed() {
    // Seeds 1–10 reach (worst seen): sphere 3e-7, Rosenbrock 9e-5, Rastrigin 1.2e-7.
    for seed in 1..=10 {
        let s = solve(&Function { name: "sphere", genes: real(5, -5.0, 5.0), f: sphere }, 60, 200, seed);
        assert!(s.state.best_fitness < 1e-6, "seed {seed}: sphere {}", s.state.best_fitness);
        let r = solve(&Function { name: "rosenbrock", genes: real(2, -2.0, 2.0), f: rosenbrock }, 60, 300, seed);
        assert!(r.state.best_fitness < 1e-3, "seed {seed}: rosenbrock {}", r.state.best_fitness);
        assert!(r.best.iter().all(|v| (v - 1.0).abs() < 0.05), "seed {seed}: rosenbrock at {:?}", r.best);
        let g = solve(&Function { name: "rastrigin", genes: real(3, -5.12, 5.12), f: rastrigin }, 120, 300, seed);
        assert!(g.state.best_fitness < 1e-2, "seed {seed}: rastrigin {}", g.state.best_fitness);
        assert!(g.best.iter().all(|v| v.abs() < 0.01), "seed {seed}: rastrigin at {:?}", g.best);
    }
}

#[test]
fn integer_genes_are_whole_numbers_within_bounds() {
    fn f(x: &[f64]) -> f64 {
        assert!(x[0].fract() == 0.0 && (2.0..=9.0).contains(&x[0]), "{x:?}");
        (x[0] - 7.0).powi(2) + x[1] * x[1]
    }
    let p = Function { name: "int", genes: vec![Gene::Int { lo: 2, hi: 9 }, Gene::Real { lo: -1.0, hi: 1.0 }], f };
    let r = solve(&p, 30, 60, 3);
    assert_eq!(r.best[0], 7.0);
}

#[test]
fn elitism_never_lowers_the_best() {
    let r = solve(&Function { name: "rastrigin", genes: real(4, -5.12, 5.12), f: rastrigin }, 30, 80, 9);
    for w in r.state.history.windows(2) {
        assert!(
            w[1].best <= w[0].best,
            "best rose from {} to {} at generation {}",
            w[0].best,
            w[1].best,
            w[1].generation
        );
    }
    assert_eq!(r.state.history.len(), 81);
}

#[test]
fn a_seed_gives_the_same_run_with_one_or_two_threads() {
    let p = Function { name: "rosenbrock", genes: real(3, -2.0, 2.0), f: rosenbrock };
    let run_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| solve(&p, 40, 50, 11))
    };
    let (a, b) = (run_with(1), run_with(2));
    assert_eq!(a.state, b.state);
    assert_ne!(solve(&p, 40, 50, 12).state, a.state, "another seed, another run");
}

/// A problem that counts its runs, repeatable or not, and records the genomes it was given.
struct Counted {
    inner: Function,
    repeatable: bool,
    runs: std::sync::Mutex<Vec<Vec<f64>>>,
}

impl Fitness for Counted {
    fn genes(&self) -> &[Gene] {
        self.inner.genes()
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        self.runs.lock().unwrap().push(x.to_vec());
        self.inner.evaluate(x)
    }
    fn fingerprint(&self) -> String {
        self.inner.fingerprint()
    }
    fn repeatable(&self) -> bool {
        self.repeatable
    }
}

#[test]
fn a_genome_judged_before_is_not_run_again_and_the_run_is_the_same() {
    fn mixed(x: &[f64]) -> f64 {
        (x[0] - 7.0).powi(2) + (x[1] - 3.0).powi(2) + rastrigin(&x[2..])
    }
    let genes = vec![Gene::Int { lo: 2, hi: 9 }, Gene::Int { lo: 0, hi: 5 }, Gene::Real { lo: -5.12, hi: 5.12 }];
    for (name, genes, f) in [
        ("rastrigin", real(4, -5.12, 5.12), rastrigin as fn(&[f64]) -> f64),
        ("mixed", genes, mixed as fn(&[f64]) -> f64),
    ] {
        let config = GaConfig { population: 30, generations: 40, seed: 4, ..GaConfig::default() };
        let run = |repeatable: bool| {
            let p = Counted { inner: Function { name, genes: genes.clone(), f }, repeatable, runs: Default::default() };
            let r = ga::run(&p, &config, &[], &RunControl::default(), &mut Silent).unwrap();
            (r, p.runs.into_inner().unwrap())
        };
        let ((every, all_runs), (memo, memo_runs)) = (run(false), run(true));
        assert_eq!(memo.state, every.state, "{name}: the same run, generation by generation");
        assert_eq!(memo.best, every.best, "{name}");
        let new_each_generation = config.population - config.elitism;
        assert_eq!(
            all_runs.len(),
            config.population + config.generations * new_each_generation,
            "{name}: without recall every new individual is run"
        );
        assert!(memo_runs.len() < all_runs.len(), "{name}: {} runs, {} with recall", all_runs.len(), memo_runs.len());
        // Every genome it ran was one the unrecalled run ran too, and every genome the
        // unrecalled run ran the recalling one ran at least once.
        let key = |x: &Vec<f64>| x.iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
        let ran: std::collections::HashSet<_> = memo_runs.iter().map(key).collect();
        let all: std::collections::HashSet<_> = all_runs.iter().map(key).collect();
        assert_eq!(ran, all, "{name}");
    }
}

#[test]
fn a_killed_and_resumed_run_ends_as_an_uninterrupted_one() {
    let p = Function { name: "rastrigin", genes: real(3, -5.12, 5.12), f: rastrigin };
    let config = GaConfig { population: 30, generations: 25, seed: 5, ..GaConfig::default() };
    let whole = ga::run(&p, &config, &[], &RunControl::default(), &mut Silent).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let checkpoint = dir.path().join("ga.json");
    let killed = RunControl { checkpoint: Some(checkpoint.clone()), interrupt: None, stop_after: Some(9) };
    let first = ga::run(&p, &config, &[], &killed, &mut Silent).unwrap();
    assert_eq!(first.reason, StopReason::Interrupted);
    assert_eq!(first.state.generation, 9);
    let resume = RunControl { checkpoint: Some(checkpoint.clone()), interrupt: None, stop_after: None };
    let rest = ga::run(&p, &config, &[], &resume, &mut Silent).unwrap();
    assert_eq!(rest.reason, StopReason::Generations);
    assert_eq!(rest.state, whole.state);
    // A checkpoint of another problem, or of other GA settings, is refused.
    let other = Function { name: "sphere", genes: real(3, -5.12, 5.12), f: sphere };
    let err = ga::run(&other, &config, &[], &resume, &mut Silent).unwrap_err();
    assert!(err.to_string().contains("another problem"), "{err}");
    let other_config = GaConfig { tournament: 5, ..config.clone() };
    let err = ga::run(&p, &other_config, &[], &resume, &mut Silent).unwrap_err();
    assert!(err.to_string().contains("other GA settings"), "{err}");
    std::fs::write(&checkpoint, "{ not json").unwrap();
    let err = ga::run(&p, &config, &[], &resume, &mut Silent).unwrap_err();
    assert!(err.to_string().contains("not a GA checkpoint"), "{err}");
}

/// #15 (found by tests/fuzz): a checkpoint whose genomes were cut short, or hold values out of
/// their genes' ranges, panicked when the run continued (an index out of bounds in crossover).
#[test]
fn a_damaged_checkpoint_state_is_refused() {
    let p = Function { name: "sphere", genes: real(3, -5.12, 5.12), f: sphere };
    let config = GaConfig { population: 8, generations: 2, seed: 5, ..GaConfig::default() };
    let dir = tempfile::tempdir().unwrap();
    let checkpoint = dir.path().join("ga.json");
    let first = RunControl { checkpoint: Some(checkpoint.clone()), interrupt: None, stop_after: Some(1) };
    ga::run(&p, &config, &[], &first, &mut Silent).unwrap();
    let saved: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&checkpoint).unwrap()).unwrap();
    let resume = RunControl { checkpoint: Some(checkpoint.clone()), interrupt: None, stop_after: None };
    // Each edit with the digest recomputed as qfi computes it (FNV-1a 64 of the JSON without
    // `digest`), so that the state's own checks are what refuses it.
    let damaged = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v = saved.clone();
        edit(&mut v);
        v["digest"] = qfi::hash::json_digest_without(&v, "digest").into();
        std::fs::write(&checkpoint, v.to_string()).unwrap();
        ga::run(&p, &config, &[], &resume, &mut Silent).unwrap_err().to_string()
    };
    let e = damaged(&|v| {
        v["state"]["population"][3].as_array_mut().unwrap().pop();
    });
    assert!(e.ends_with("checkpoint state: genome 3 has 2 genes, expected 3"), "{e}");
    let e = damaged(&|v| v["state"]["population"][0][1] = serde_json::json!(7.5));
    assert!(e.ends_with("checkpoint state: genome 0, gene 1: 7.5 outside [-5.12, 5.12]"), "{e}");
    let e = damaged(&|v| v["state"]["best"] = serde_json::json!([0.0]));
    assert!(e.ends_with("the best genome has 1 genes, expected 3"), "{e}");
    // #35 item 6: `best_fitness: -1` resumed and wrote those gains. The best genome is evaluated
    // again on resume; a population fitness below the best is not a state a run can reach.
    let e = damaged(&|v| v["state"]["best_fitness"] = serde_json::json!(-1.0));
    assert!(e.contains("checkpoint state: the best fitness -1 is not its genome's, which evaluates to"), "{e}");
    let e = damaged(&|v| v["state"]["fitness"][2] = serde_json::json!(-3.0));
    assert!(e.contains("is worse than genome 2's -3"), "{e}");
    // Edited without a new digest: refused as such.
    let mut v = saved.clone();
    v["state"]["generation"] = serde_json::json!(0);
    std::fs::write(&checkpoint, v.to_string()).unwrap();
    let e = ga::run(&p, &config, &[], &resume, &mut Silent).unwrap_err().to_string();
    assert!(
        e.ends_with(
            "checkpoint state: its contents do not match its digest (edited or damaged since the run wrote it)"
        ),
        "{e}"
    );
    // The undamaged checkpoint still resumes.
    std::fs::write(&checkpoint, saved.to_string()).unwrap();
    assert_eq!(ga::run(&p, &config, &[], &resume, &mut Silent).unwrap().state.generation, 2);
}

#[test]
fn bad_settings_are_refused_before_any_evaluation() {
    let p = Function { name: "sphere", genes: real(2, -1.0, 1.0), f: |_| panic!("evaluated") };
    for (config, expected) in [
        (GaConfig { population: 1, ..GaConfig::default() }, "population"),
        (GaConfig { tournament: 0, ..GaConfig::default() }, "tournament"),
        (GaConfig { elitism: 40, ..GaConfig::default() }, "elitism"),
        (GaConfig { crossover_rate: 1.5, ..GaConfig::default() }, "crossover rate"),
    ] {
        let err = ga::run(&p, &config, &[], &RunControl::default(), &mut Silent).unwrap_err();
        assert!(err.to_string().contains(expected), "{err}");
    }
    let bad = Function { name: "bad", genes: vec![Gene::Real { lo: 1.0, hi: -1.0 }], f: sphere };
    assert!(
        ga::run(&bad, &GaConfig::default(), &[], &RunControl::default(), &mut Silent)
            .unwrap_err()
            .to_string()
            .contains("not an interval")
    );
}

#[test]
fn settings_are_checked_apart_from_the_genome() {
    use qfi::sco::ga::{GaError, check_genes};
    // No dummy gene needed to validate settings.
    let valid = GaConfig::default().check().unwrap();
    assert_eq!(valid.population, GaConfig::default().population);
    let bad = GaConfig { population: 1, ..GaConfig::default() };
    assert_eq!(bad.check().unwrap_err(), GaError::Population(1));
    assert_eq!(bad.check().unwrap_err().to_string(), "population: expected 2..=100000, found 1");
    let e = GaConfig { elitism: 40, ..GaConfig::default() }.check().unwrap_err();
    assert_eq!(e, GaError::Elitism { population: 40, found: 40 });
    assert_eq!(check_genes(&[]), Err(GaError::NoGenes));
    let reversed = Gene::Real { lo: 1.0, hi: 0.0 };
    assert_eq!(check_genes(&[Gene::Int { lo: 0, hi: 1 }, reversed]), Err(GaError::Gene { index: 1, gene: reversed }));
}
