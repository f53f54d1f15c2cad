//! The LQR reference (`lqr:Q1,…,Qn/R`, `qfi lqr show`; DESIGN §3.5): the linearisation it is
//! designed on, the loop it closes on every plant that has one, and its refusals.

use std::path::Path;

use crate::common::{assert_refused, qfi, stderr};

fn show(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["lqr", "show"];
    all.extend_from_slice(args);
    all.push("--json");
    let o = qfi(&all);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn matrix(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()).collect()
}

#[test]
fn the_cartpoles_linearisation_is_the_papers_equations_at_rest() {
    // DESIGN §4's printed equations at θ = θ̇ = z = ż = 0: with D = l(4/3 − m/M),
    // θ̈ = (g θ + (u + a1 ż + a2 z)/M − k θ̇)/D and z̈ = (u − a1 ż − a2 z − m l θ̈)/M.
    let (mc, m, l, k, a1, a2, g) = (1.0, 0.1, 0.54, 0.4, 0.1, 5.0, 9.8);
    let big_m = mc + m;
    let d = l * (4.0 / 3.0 - m / big_m);
    let th = [g / d, -k / d, a2 / big_m / d, a1 / big_m / d];
    let bth = 1.0 / big_m / d;
    let z =
        [-m * l * th[0] / big_m, -m * l * th[1] / big_m, (-a2 - m * l * th[2]) / big_m, (-a1 - m * l * th[3]) / big_m];
    let bz = (1.0 - m * l * bth) / big_m;
    let expected = [[0.0, 1.0, 0.0, 0.0], th, [0.0, 0.0, 0.0, 1.0], z];
    let v = show(&["lqr:100,1,10,1/0.01"]);
    let (a, b) = (matrix(&v["a"]), v["b"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>());
    for (i, row) in expected.iter().enumerate() {
        for (j, &e) in row.iter().enumerate() {
            assert!((a[i][j] - e).abs() <= 1e-9 * e.abs().max(1.0), "A[{i}][{j}] = {} against {e}", a[i][j]);
        }
    }
    for (i, e) in [0.0, bth, 0.0, bz].into_iter().enumerate() {
        assert!((b[i] - e).abs() <= 1e-9 * e.abs().max(1.0), "B[{i}] = {} against {e}", b[i]);
    }
    // The closed loop is stable and the open loop was not.
    let abs = |key: &str| v[key].as_array().unwrap().iter().map(|p| p["abs"].as_f64().unwrap()).collect::<Vec<_>>();
    assert!(abs("open_loop_poles").iter().any(|&z| z > 1.0));
    assert!(abs("closed_loop_poles").iter().all(|&z| z < 1.0));
    // Designed on the nominal plant: a situation's other parameters do not change it; its
    // sample period does.
    let heavier = show(&["lqr:100,1,10,1/0.01", "--set", "plant.m=0.2"]);
    assert_eq!(heavier["k"], v["k"]);
    let slower = show(&["lqr:100,1,10,1/0.01", "--set", "ts=0.01"]);
    assert_ne!(slower["k"], v["k"]);
}

#[test]
fn the_lqr_holds_every_plant_it_serves_and_follows_a_set_point() {
    for (plant, situation, spec) in [
        ("cartpole", "S3", "lqr:100,1,10,1/0.01"),
        ("cartpole-physical", "S1", "lqr:100,1,10,1/0.01"),
        ("wip", "R1", "lqr:100,1,10,1/1"),
    ] {
        let o = qfi(&["simulate", "--plant", plant, "--situation", situation, "--controller", spec, "--json"]);
        assert!(o.status.success(), "{plant}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["metrics"]["failed"], false, "{plant}: {}", v["metrics"]);
    }
    // The DC motor's speed steps to 1 rad/s at 0.505 s: the LQR's equilibrium follows it
    // (w = 1, i = b/K·w + …, V = R·i + K·w) and the speed settles there.
    let motor = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/plants/dcmotor.json");
    let o = qfi(&[
        "simulate",
        "--plant",
        motor.to_str().unwrap(),
        "--situation",
        "M1",
        "--controller",
        "lqr:1,0.1/0.01",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m: serde_json::Value = serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()["metrics"].clone();
    assert!(m["final_abs_error"].as_f64().unwrap() < 1e-4, "{m}");
    assert_eq!(m["settled"], true);
}

#[test]
fn an_lqr_that_cannot_be_is_refused_on_one_line() {
    let sim = |plant: &str, spec: &str| qfi(&["simulate", "--plant", plant, "--controller", spec]);
    assert_refused(&sim("cartpole", "lqr:1,1/1"), "2 weights of Q for a plant of 4 states (theta, dtheta, z, dz)");
    assert_refused(&sim("cartpole", "lqr:1,1,1,1/0"), "expected lqr:Q1,…,Qn/R");
    assert_refused(&sim("cartpole", "lqr:1,1,1,1"), "expected lqr:Q1,…,Qn/R");
    assert_refused(&sim("cartpole", "mean-gains:lqr:1,1,1,1/1"), "`lqr:` applies no PID gains to average");
    assert_refused(&sim("pendulum", "lqr:1,1/1"), "the plant has no linearisation here");
    let o = qfi(&["simulate", "--plant", "manipulator", "--situation", "nominal", "--controller", "lqr:1/1"]);
    assert_refused(&o, "`lqr:` drives one loop");
    let o = qfi(&["lqr", "show", "1,1,1/1"]);
    assert_refused(&o, "3 weights of Q for a plant of 4 states");
    // Without any weight on the angle the pole's mode is not detectable: no stabilising gains.
    let o = qfi(&["lqr", "show", "lqr:0,0,0,0/1"]);
    assert_refused(&o, "no stabilising solution of the Riccati equation");
}
