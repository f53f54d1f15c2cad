//! The manipulator's rigid-body dynamics (DESIGN §10, issue #7 item 1).

use qfi::plant::manipulator::{Link, Manipulator, ManipulatorParams};
use qfi::plant::{Integrator, Plant, Rk4};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn random_q(rng: &mut StdRng, n: usize, scale: f64) -> Vec<f64> {
    (0..n).map(|_| scale * (2.0 * rng.random::<f64>() - 1.0)).collect()
}

/// A 7-link arm that is not planar and not uniform, for the algebra's sake.
fn twisted() -> ManipulatorParams {
    let mut p = ManipulatorParams::default();
    for (i, l) in p.links.iter_mut().enumerate() {
        l.length = 0.5 + 0.1 * i as f64;
        l.mass = 1.5 - 0.1 * i as f64;
        l.twist = if i % 2 == 0 { 0.0 } else { std::f64::consts::FRAC_PI_2 };
    }
    p
}

#[test]
fn the_mass_matrix_is_symmetric_positive_definite() {
    let mut rng = StdRng::seed_from_u64(1);
    for params in [ManipulatorParams::default(), twisted()] {
        let arm = Manipulator::new(params);
        for _ in 0..200 {
            let q = random_q(&mut rng, 7, std::f64::consts::PI);
            let h = arm.mass_matrix(&q);
            let asym = (&h - h.transpose()).amax();
            assert!(asym < 1e-12 * h.amax(), "asymmetry {asym}");
            let eig = h.clone().symmetric_eigenvalues();
            assert!(eig.min() > 0.0, "eigenvalues {eig}");
        }
    }
}

#[test]
fn rnea_inverts_the_forward_dynamics() {
    let mut rng = StdRng::seed_from_u64(2);
    for params in [ManipulatorParams::default(), twisted()] {
        let arm = Manipulator::new(params);
        for _ in 0..200 {
            let q = random_q(&mut rng, 7, std::f64::consts::PI);
            let qd = random_q(&mut rng, 7, 2.0);
            let tau = random_q(&mut rng, 7, 50.0);
            let qdd = arm.forward_dynamics(&q, &qd, &tau).unwrap();
            let back = arm.inverse_dynamics(&q, &qd, &qdd);
            for (a, b) in back.iter().zip(&tau) {
                assert!((a - b).abs() < 1e-9, "{a} vs {b}");
            }
        }
    }
}

#[test]
fn the_mass_matrix_is_the_kinetic_energy() {
    // RNEA with no gravity, no friction and q̇ = 0 gives H·q̈: column by column.
    let mut p = twisted();
    p.g = 0.0;
    p.links.iter_mut().for_each(|l| l.friction = 0.0);
    let arm = Manipulator::new(p);
    let q = [0.3, -1.1, 0.7, 2.0, -0.4, 0.1, 1.3];
    let h = arm.mass_matrix(&q);
    for j in 0..7 {
        let mut e = vec![0.0; 7];
        e[j] = 1.0;
        let col = arm.inverse_dynamics(&q, &[0.0; 7], &e);
        for i in 0..7 {
            assert!((col[i] - h[(i, j)]).abs() < 1e-12, "H[{i},{j}]");
        }
    }
}

#[test]
fn without_friction_or_torque_the_energy_is_conserved() {
    for params in [ManipulatorParams::default(), twisted()] {
        let mut p = params;
        p.links.iter_mut().for_each(|l| l.friction = 0.0);
        let arm = Manipulator::new(p);
        // From rest, stretched out sideways with a bend: the arm swings through large angles.
        let mut x = vec![0.0; 14];
        x[..7].copy_from_slice(&[0.2, 0.3, -0.2, 0.1, 0.4, -0.3, 0.2]);
        let e0 = arm.energy(&x[..7], &x[7..]);
        let mut rk4 = Rk4::new(14);
        let (dt, zero) = (1e-3, [0.0; 7]);
        let mut swing: f64 = 0.0;
        for k in 0..5000 {
            rk4.step(&arm, k as f64 * dt, &mut x, &zero, dt);
            swing = swing.max(x[0].abs());
        }
        let e1 = arm.energy(&x[..7], &x[7..]);
        let drift = (e1 - e0).abs() / e0.abs();
        eprintln!("E0 {e0:.6} J, E(5 s) {e1:.6} J, relative drift {drift:.2e}, largest |q1| {swing:.2} rad");
        assert!(drift < 1e-5, "relative energy drift {drift} over 5 s");
        assert!(swing > 1.0, "the arm hardly moved ({swing} rad)");
    }
}

#[test]
fn one_link_is_the_closed_form_pendulum() {
    let (m, l, r, g) = (2.0, 0.8, 0.02, 9.81);
    let link = Link { length: l, mass: m, radius: r, twist: 0.0, friction: 0.3, torque_max: 100.0 };
    let arm = Manipulator::new(ManipulatorParams { links: vec![link], g });
    // A rod about one end: I = m (3 r² + l²) / 12 + m (l/2)², torque of gravity −m g (l/2) cos q.
    let inertia = m * (3.0 * r * r + l * l) / 12.0 + m * 0.25 * l * l;
    for (q, qd, tau) in [(0.0, 0.0, 0.0), (0.7, -1.2, 3.0), (-2.0, 0.4, -1.5), (3.0, 2.0, 10.0)] {
        let got = arm.forward_dynamics(&[q], &[qd], &[tau]).unwrap()[0];
        let want = (tau - m * g * 0.5 * l * q.cos() - 0.3 * qd) / inertia;
        assert!((got - want).abs() < 1e-12, "q {q}: {got} vs {want}");
    }
    // Forward kinematics: the tip.
    let tip = arm.end_effector(&[0.5]);
    assert!((tip.x - l * 0.5f64.cos()).abs() < 1e-15 && (tip.y - l * 0.5f64.sin()).abs() < 1e-15);
}

#[test]
fn forward_kinematics_of_the_planar_arm() {
    let arm = Manipulator::new(ManipulatorParams::default());
    // Straight out along x, then every joint at +90°: a square spiral.
    assert!((arm.end_effector(&[0.0; 7]) - nalgebra::Vector3::new(7.0, 0.0, 0.0)).norm() < 1e-12);
    let q = [std::f64::consts::FRAC_PI_2; 7];
    let p = arm.joint_positions(&q);
    let want = [(0.0, 0.0), (0.0, 1.0), (-1.0, 1.0), (-1.0, 0.0), (0.0, 0.0), (0.0, 1.0), (-1.0, 1.0), (-1.0, 0.0)];
    for (got, (x, y)) in p.iter().zip(want) {
        assert!((got.x - x).abs() < 1e-12 && (got.y - y).abs() < 1e-12, "{got:?} vs ({x}, {y})");
    }
    assert_eq!(arm.state_len(), 14);
}

#[test]
fn bad_chains_are_refused_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (r#"{"links": []}"#, "links: expected 1 to 32 links, found 0"),
        (r#"{"links": [{"length": -1, "mass": 1, "torque_max": 10}]}"#, "links[0].length: expected a positive number"),
        (r#"{"links": [{"length": 1, "mass": 0, "torque_max": 10}]}"#, "links[0].mass: expected a positive number"),
        (
            r#"{"links": [{"length": 1, "mass": 1, "torque_max": 10}, {"length": 1, "mass": 1, "torque_max": -5}]}"#,
            "links[1].torque_max: expected a positive number",
        ),
        (
            r#"{"links": [{"length": 1, "mass": 1, "torque_max": 10, "friction": -1}]}"#,
            "links[0].friction: expected a non-negative",
        ),
        (r#"{"links": [{"length": 1, "mass": 1}]}"#, "missing field `torque_max`"),
        (r#"{"links": [{"length": 1, "mass": 1, "torque_max": 1, "colour": 3}]}"#, "unknown field `colour`"),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("arm{i}.json"));
        std::fs::write(&path, text).unwrap();
        let err = ManipulatorParams::load(&path).unwrap_err().to_string();
        assert!(err.contains(want) && err.contains(&format!("arm{i}.json")), "{err}");
        assert_eq!(err.lines().count(), 1);
    }
}
