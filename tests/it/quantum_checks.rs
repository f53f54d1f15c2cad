//! Locking of classical correlation, the information-thermodynamic measures and the work bound
//! (DESIGN §8, paper §3 G and appendix).

use crate::common;

use common::{qfi, stderr, stdout};
use nalgebra::Complex;
use qfi::thermo::locking::{
    classical_mi, full_density, locking, partial_traces, random_product_unitary, random_unitary,
};
use qfi::thermo::{CMat, WorkProblem, povm_terms, relative_entropy, shannon, von_neumann};
use rand::SeedableRng;
use serde_json::Value;

const LN2: f64 = std::f64::consts::LN_2;

fn diag(v: &[f64]) -> CMat {
    CMat::from_diagonal(&nalgebra::DVector::from_iterator(v.len(), v.iter().map(|&x| Complex::new(x, 0.0))))
}

#[test]
fn locking_gives_half_then_all_the_bits_for_1_to_6_qubits() {
    for n in 1..=6 {
        let r = locking(n);
        let n = n as f64;
        assert!((r.i_before_bits - n / 2.0).abs() < 1e-9, "{r:?}");
        assert!((r.i_after_bits - (n + 1.0)).abs() < 1e-9, "{r:?}");
        assert!((r.quantum_mi_bits - n).abs() < 1e-9, "{r:?}");
    }
}

#[test]
fn the_block_computation_matches_the_whole_density_matrix() {
    for n in 1..=3 {
        let d = 1 << n;
        let rho = full_density(n);
        assert!((rho.trace().re - 1.0).abs() < 1e-12);
        let (ra, rb) = partial_traces(&rho, 2 * d, d);
        let qmi = (von_neumann(&ra) + von_neumann(&rb) - von_neumann(&rho)) / LN2;
        assert!((qmi - locking(n).quantum_mi_bits).abs() < 1e-9, "n {n}: {qmi}");
        // Bob's reduced state is maximally mixed.
        assert!((von_neumann(&rb) / LN2 - n as f64).abs() < 1e-9);
    }
}

#[test]
fn no_sampled_basis_for_bob_beats_half_the_bits() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(2026);
    for n in 1..=3 {
        let d = 1 << n;
        let bound = n as f64 / 2.0;
        let mut best: f64 = 0.0;
        for k in 0..1000 {
            // Half Haar-random bases, half random product bases (which come near the optimum).
            let v = if k % 2 == 0 { random_unitary(d, &mut rng) } else { random_product_unitary(n, &mut rng) };
            let unitary = (v.adjoint() * &v - CMat::identity(d, d)).iter().map(|c| c.norm()).fold(0.0, f64::max);
            assert!(unitary < 1e-12);
            let i = classical_mi(n, &|_| v.clone(), false);
            assert!(i <= bound + 1e-9, "n {n} basis {k}: {i} bits > {bound}");
            best = best.max(i);
        }
        // The sampling did approach the bound (it is not a vacuous check).
        assert!(best > 0.8 * bound, "n {n}: best sampled {best}");
    }
}

#[test]
fn entropies_and_the_povm_terms_meet_their_limits() {
    assert!((shannon(&[0.5, 0.5]) - LN2).abs() < 1e-15);
    // A qubit state with eigenvalues 0.8, 0.2 in a rotated basis.
    let (c, s) = (0.6f64, 0.8f64);
    let v = CMat::from_row_slice(2, 2, &[c, -s, s, c].map(|x| Complex::new(x, 0.0)));
    let rho = &v * diag(&[0.8, 0.2]) * v.adjoint();
    let h = -(0.8f64 * 0.8f64.ln() + 0.2 * 0.2f64.ln());
    assert!((von_neumann(&rho) - h).abs() < 1e-12);
    assert!(relative_entropy(&rho, &rho).abs() < 1e-12);
    let mixed = diag(&[0.5, 0.5]);
    assert!((relative_entropy(&rho, &mixed) - (LN2 - h)).abs() < 1e-12);
    assert!(relative_entropy(&mixed, &diag(&[1.0, 0.0])).is_infinite());
    // Uninformative measurement: I = 0. Projective measurement in ρ's eigenbasis: I = H(p) = S.
    let half = diag(&[0.5, 0.5]);
    let none = povm_terms(&rho, &[half.clone(), half]).unwrap();
    assert!(none.information.abs() < 1e-12, "{none:?}");
    let p0 = &v * diag(&[1.0, 0.0]) * v.adjoint();
    let p1 = &v * diag(&[0.0, 1.0]) * v.adjoint();
    let proj = povm_terms(&rho, &[p0, p1]).unwrap();
    assert!((proj.information - h).abs() < 1e-12 && (proj.h_p - h).abs() < 1e-12, "{proj:?}");
    // A weak measurement lies between; the computational basis (not commuting) gives 0 < I ≤ H(p).
    let comp = povm_terms(&rho, &[diag(&[1.0, 0.0]), diag(&[0.0, 1.0])]).unwrap();
    assert!(comp.information > 0.0 && comp.information <= comp.h_p + 1e-12, "{comp:?}");
    assert!(povm_terms(&rho, &[diag(&[1.0, 0.0])]).unwrap_err().to_string().contains("sum to the identity"));
}

#[test]
fn the_qubit_work_bound_matches_its_closed_form() {
    // H0 = diag(0, 1), HT = diag(0, 2.5); ρ0 with eigenvalues 0.3, 0.7 in a rotated basis.
    let (eps0, eps_t, lam) = (1.0, 2.5, 0.3f64);
    let (c, s) = (0.28f64, 0.96f64);
    let v = CMat::from_row_slice(2, 2, &[c, -s, s, c].map(|x| Complex::new(x, 0.0)));
    let rho = &v * diag(&[1.0 - lam, lam]) * v.adjoint();
    let p = WorkProblem::new(diag(&[0.0, eps0]), diag(&[0.0, eps_t]), rho.clone()).unwrap();
    // The written-out relative entropy equals the general one against the canonical state.
    for alpha in [0.2, 1.0, 4.0] {
        let general = relative_entropy(&rho, &p.canonical(alpha, false));
        assert!((general - p.relative_entropy_to_canonical(alpha)).abs() < 1e-12, "α {alpha}");
    }
    let e0 = (rho[(1, 1)].re) * eps0;
    let h = -(lam * lam.ln() + (1.0 - lam) * (1.0 - lam).ln());
    for alpha in [0.05, 0.3, 1.0, 2.7, 10.0] {
        // W_LB(α) = −α⁻¹(ln Z_T(α) − S(ρ0)) − ⟨H0⟩.
        let want = -((1.0 + (-alpha * eps_t).exp()).ln() - h) / alpha - e0;
        let got = p.bound(alpha).w_lb;
        assert!((got - want).abs() < 1e-10, "α {alpha}: {got} vs {want}");
    }
    // Maximised where the final canonical state has ρ0's entropy: excited population λ.
    let best = p.best_alpha().unwrap();
    let want = ((1.0 - lam) / lam).ln() / eps_t;
    assert!((best - want).abs() < 1e-6, "{best} vs {want}");
    assert!((p.bound(best).w_lb - (lam * eps_t - e0)).abs() < 1e-9);
    for d in [-1e-3, 1e-3] {
        assert!(p.bound(best + d).w_lb < p.bound(best).w_lb);
    }
}

#[test]
fn the_oscillator_work_bound_matches_its_closed_form() {
    // 40 levels of ω(n + ½), ω0 = 1 → ωT = 2, ρ0 thermal at β = 0.7: the best α scales the
    // temperature with the frequency (α* = β·ω0/ωT) and W_LB(α*) = ⟨H0⟩·(ωT/ω0 − 1).
    let (m, w0, wt, beta) = (40usize, 1.0, 2.0, 0.7f64);
    let levels = |w: f64| (0..m).map(|n| w * (n as f64 + 0.5)).collect::<Vec<f64>>();
    let boltz: Vec<f64> = levels(w0).iter().map(|e| (-beta * e).exp()).collect();
    let z: f64 = boltz.iter().sum();
    let p0: Vec<f64> = boltz.iter().map(|b| b / z).collect();
    let e0: f64 = p0.iter().zip(levels(w0)).map(|(p, e)| p * e).sum();
    let s0 = shannon(&p0);
    let p = WorkProblem::new(diag(&levels(w0)), diag(&levels(wt)), diag(&p0)).unwrap();
    let ln_zt = |a: f64| {
        let x = (-a * wt).exp();
        -a * wt / 2.0 + ((1.0 - x.powi(m as i32)) / (1.0 - x)).ln()
    };
    for alpha in [0.1, 0.35, 1.3] {
        let want = -(ln_zt(alpha) - s0) / alpha - e0;
        assert!((p.bound(alpha).w_lb - want).abs() < 1e-9, "α {alpha}");
    }
    let best = p.best_alpha().unwrap();
    assert!((best - beta * w0 / wt).abs() < 1e-6, "{best}");
    assert!((p.bound(best).w_lb - e0 * (wt / w0 - 1.0)).abs() < 1e-8);
}

#[test]
fn the_commands_print_the_contract_keys_and_refuse_bad_input() {
    let o = qfi(&["quantum", "locking", "--qubits", "3", "--random-bases", "50", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(v["n"], 3);
    assert!((v["i_before_bits"].as_f64().unwrap() - 1.5).abs() < 1e-9);
    assert!((v["i_after_bits"].as_f64().unwrap() - 4.0).abs() < 1e-9);
    assert!((v["quantum_mi_bits"].as_f64().unwrap() - 3.0).abs() < 1e-9);
    assert!(v["random_bases_max_bits"].as_f64().unwrap() <= 1.5 + 1e-9);
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let h = write("h.json", r#"{"initial": [[0, 0], [0, 1]], "final": [[0, 0], [0, 2.5]]}"#);
    let rho = write("rho.json", r#"{"rho": [[0.7, 0], [0, 0.3]]}"#);
    let o = qfi(&["quantum", "work", "--hamiltonian", &h, "--state", &rho, "--alpha", "1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert!((v["best_alpha"].as_f64().unwrap() - (7.0f64 / 3.0).ln() / 2.5).abs() < 1e-6, "{v}");
    assert!((v["best"]["w_lb"].as_f64().unwrap() - (0.3 * 2.5 - 0.3)).abs() < 1e-9, "{v}");
    assert_eq!(v["at"].as_array().unwrap().len(), 1);
    let f0 = write("tr.json", r#"{"rho": [[0.5, 0], [0, 0.3]]}"#);
    let f1 = write("neg.json", r#"{"rho": [[1.2, 0], [0, -0.2]]}"#);
    let f2 = write("nh.json", r#"{"initial": [[0, 1], [0, 1]], "final": [[0, 0], [0, 1]]}"#);
    let f3 = write("sq.json", r#"{"initial": [[0, 1]], "final": [[0]]}"#);
    let f4 = write("mf.json", r#"{"initial": [[0, 0], [0, 1]]}"#);
    let f5 = write("d3.json", r#"{"psi": [1, 0, 0]}"#);
    let cases = [
        (vec!["locking", "--qubits", "9"], "--qubits: expected 1..=8".to_string()),
        (vec!["work", "--hamiltonian", &h, "--state", &f0], "state: trace 0.8, expected 1".into()),
        (vec!["work", "--hamiltonian", &h, "--state", &f1], "not positive semidefinite".into()),
        (vec!["work", "--hamiltonian", &f2, "--state", &rho], "initial Hamiltonian: not Hermitian".into()),
        (
            vec!["work", "--hamiltonian", &f3, "--state", &rho],
            "initial[0]: expected 1 entries (a square matrix), found 2".into(),
        ),
        (vec!["work", "--hamiltonian", &f4, "--state", &rho], "final: missing".into()),
        (vec!["work", "--hamiltonian", &h, "--state", &f5], "expected all equal".into()),
        (
            vec!["work", "--hamiltonian", &h, "--state", &rho, "--alpha", "0,1"],
            "--alpha: expected positive numbers".into(),
        ),
    ];
    for (args, want) in cases {
        let mut a = vec!["quantum"];
        a.extend(args.iter().copied());
        let o = qfi(&a);
        assert_eq!(o.status.code(), Some(2), "{a:?}");
        let err = stderr(&o);
        assert!(err.contains(&want) && err.trim().lines().count() == 1, "{a:?}: {err}");
    }
}
