//! Grover's search (DESIGN §8): the full state vector and the two-amplitude reduction against
//! sin²((2j+1)·asin(√(K/N))).

use crate::common;

use common::{qfi, stderr, stdout};
use qfi::quantum::grover::{Grover, Method};
use serde_json::Value;

#[test]
fn the_full_state_vector_follows_the_closed_form_for_1_to_20_qubits() {
    for n in 1..=20usize {
        let marked = vec![(7 * n + 1) % (1 << n)];
        let g = Grover::new(n, marked, Method::Full).unwrap();
        let j_max = g.optimal_iterations().max(1);
        let full = g.run_full(j_max);
        let reduced = g.run_reduced(j_max);
        for j in 0..=j_max {
            let want = g.analytic(j);
            assert!((full[j] - want).abs() <= 1e-12, "n {n} j {j}: full {} vs {want}", full[j]);
            assert!((reduced[j] - want).abs() <= 1e-12, "n {n} j {j}: reduced {} vs {want}", reduced[j]);
        }
        // The optimum is where the closed form peaks, and it finds a marked state with
        // probability at least 1 − K/N.
        let opt = g.optimal_iterations();
        assert!((0..=2 * j_max).all(|j| g.analytic(j) <= g.analytic(opt) + 1e-15), "n {n}");
        assert!(full[opt.min(j_max)] >= 1.0 - 1.0 / (1u64 << n) as f64 - 1e-12, "n {n}");
    }
}

#[test]
fn several_marked_states_full_equals_reduced() {
    for (n, marked) in [(6, vec![0, 5, 63]), (10, vec![1, 2, 3, 500, 1023]), (12, (0..40).map(|k| 97 * k).collect())] {
        let g = Grover::new(n, marked.clone(), Method::Full).unwrap();
        let j = 3 * g.optimal_iterations();
        let (full, reduced) = (g.run_full(j), g.run_reduced(j));
        for k in 0..=j {
            assert!((full[k] - reduced[k]).abs() <= 1e-12, "n {n} K {} j {k}", marked.len());
            assert!((full[k] - g.analytic(k)).abs() <= 1e-12);
        }
    }
}

#[test]
fn bad_problems_are_refused() {
    let cases = [
        (0, vec![0], "qubits: expected 1..=30"),
        (31, vec![0], "qubits: expected 1..=30 for the Full method, found 31"),
        (3, vec![8], "marked: state 8 is outside 0..8 (3 qubits)"),
        (3, vec![1, 2, 1], "marked: state 1 is listed twice"),
        (1, vec![0, 1], "every state is marked"),
        (3, vec![], "at least one marked state"),
    ];
    for (n, marked, want) in cases {
        let err = Grover::new(n, marked, Method::Full).unwrap_err();
        assert!(err.to_string().contains(want), "{err}");
    }
    assert!(Grover::new(31, vec![0], Method::Reduced).is_ok());
}

#[test]
fn the_command_runs_26_qubits_and_prints_the_contract_keys() {
    let dir = tempfile::tempdir().unwrap();
    let plot = dir.path().join("grover.png");
    // 26 qubits on the full state vector (1 GiB): prepare, H^⊗26, two iterations.
    let o = qfi(&[
        "quantum",
        "grover",
        "--qubits",
        "26",
        "--marked",
        "12345",
        "--iterations",
        "2",
        "--method",
        "full",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(v["method"], "full");
    assert_eq!(v["iterations"], 2);
    let (p, want) = (v["success_probability"].as_f64().unwrap(), v["analytic_probability"].as_f64().unwrap());
    assert!((p - want).abs() <= 1e-12 && (want - (5.0 * (2f64.powi(-13)).asin()).sin().powi(2)).abs() < 1e-15, "{v}");
    // Default iterations: the optimum; auto picks the reduction above 20 qubits.
    let o =
        qfi(&["quantum", "grover", "--qubits", "26", "--marked", "1,2", "--json", "--plot", plot.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(v["method"], "reduced");
    assert_eq!(v["iterations"], v["optimal_iterations"]);
    assert!(v["success_probability"].as_f64().unwrap() > 0.999999);
    assert_eq!(v["curve"].as_array().unwrap().len(), v["iterations"].as_u64().unwrap() as usize + 1);
    assert_eq!(&std::fs::read(&plot).unwrap()[..4], b"\x89PNG");
    for (args, want) in [
        (vec!["--qubits", "4", "--marked", "16"], "--marked: state 16 is outside 0..16 (4 qubits)"),
        (vec!["--qubits", "4", "--marked", "1", "--method", "exact"], "--method: expected auto, full or reduced"),
        (vec!["--qubits", "30", "--marked", "1", "--method", "full"], "more than 10^12 amplitude updates"),
        (vec!["--qubits", "4", "--marked", "1", "--plot", "g.gif"], "g.gif"),
    ] {
        let mut a = vec!["quantum", "grover"];
        a.extend(args);
        let o = qfi(&a);
        assert_eq!(o.status.code(), Some(2), "{a:?}");
        let err = stderr(&o);
        assert!(err.contains(want) && err.trim().lines().count() == 1, "{err}");
    }
}
