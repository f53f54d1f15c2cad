//! The state-vector simulator and the QFI gate.

use qfi::gate::{Correlation, Decoding, Encoding, Gate, GateConfig, Measurement};
use qfi::quantum::{C64, StateVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// The matrix of a gate, column by column (the gate applied to each basis state).
fn columns(n: usize, gate: &dyn Fn(&mut StateVector)) -> Vec<Vec<C64>> {
    (0..1 << n)
        .map(|j| {
            let mut s = StateVector::basis(n, j);
            gate(&mut s);
            s.amplitudes().to_vec()
        })
        .collect()
}

fn assert_unitary(name: &str, n: usize, gate: &dyn Fn(&mut StateVector)) {
    let cols = columns(n, gate);
    for (a, ca) in cols.iter().enumerate() {
        for (b, cb) in cols.iter().enumerate() {
            let dot = ca.iter().zip(cb).fold(C64::ZERO, |acc, (x, y)| acc + x.conj() * *y);
            let expect = if a == b { 1.0 } else { 0.0 };
            assert!((dot.re - expect).abs() < 1e-12 && dot.im.abs() < 1e-12, "{name}: <{a}|{b}> = {dot:?}");
        }
    }
}

#[test]
fn every_gate_is_unitary_and_preserves_the_norm() {
    for n in 1..=4 {
        for q in 0..n {
            assert_unitary("H", n, &|s| s.h(q));
            assert_unitary("Ry", n, &|s| s.ry(q, 0.7 + q as f64));
        }
        assert_unitary("H^n", n, &|s| s.h_all());
        assert_unitary("oracle", n, &|s| s.oracle(&[1, (1 << n) - 1]));
        assert_unitary("diffusion", n, &|s| s.diffusion());
    }
    let mut rng = StdRng::seed_from_u64(3);
    let qubits: Vec<(f64, f64)> = (0..6)
        .map(|_| {
            let p: f64 = rng.random();
            ((1.0 - p).sqrt(), p.sqrt())
        })
        .collect();
    let mut s = StateVector::product(&qubits);
    assert!((s.norm_sqr() - 1.0).abs() < 1e-12);
    s.h_all();
    s.oracle(&[5]);
    s.diffusion();
    s.ry(2, 1.1);
    assert!((s.norm_sqr() - 1.0).abs() < 1e-12);
}

#[test]
fn walsh_hadamard_equals_the_tensor_product_for_n_up_to_10() {
    let mut rng = StdRng::seed_from_u64(9);
    for n in 1..=10 {
        let len = 1usize << n;
        let amps: Vec<C64> =
            (0..len).map(|_| C64::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))).collect();
        let mut fast = StateVector::from_amplitudes(amps.clone()).unwrap();
        fast.h_all();
        // (H^⊗n)_{ij} = (−1)^{popcount(i & j)} / √N.
        let norm = 1.0 / (len as f64).sqrt();
        for i in 0..len {
            let mut acc = C64::ZERO;
            for (j, a) in amps.iter().enumerate() {
                let sign = if (i & j).count_ones() % 2 == 0 { 1.0 } else { -1.0 };
                acc = acc + a.scale(sign * norm);
            }
            let d = acc - fast.amplitudes()[i];
            assert!(d.norm_sqr().sqrt() < 1e-12, "n = {n}, i = {i}");
        }
        // And qubit by qubit.
        let mut slow = StateVector::from_amplitudes(amps).unwrap();
        (0..n).for_each(|q| slow.h(q));
        for (a, b) in slow.amplitudes().iter().zip(fast.amplitudes()) {
            assert!((*a - *b).norm_sqr().sqrt() < 1e-12);
        }
    }
}

#[test]
fn partial_trace_of_a_product_state_is_the_factor() {
    let s = StateVector::product(&[((0.2f64).sqrt(), (0.8f64).sqrt()), ((0.4f64).sqrt(), (0.6f64).sqrt())]);
    let rho = s.density();
    assert!((rho.trace().re - 1.0).abs() < 1e-12);
    let r1 = rho.partial_trace(&[1]);
    assert!((r1.m[0].re - 0.4).abs() < 1e-12 && (r1.m[3].re - 0.6).abs() < 1e-12);
    assert!((r1.m[1].re - (0.24f64).sqrt()).abs() < 1e-12);
}

fn config(correlation: Correlation, decoding: Decoding) -> GateConfig {
    GateConfig {
        encoding: Encoding::Direct,
        window: 4,
        correlation,
        dt: 0.01,
        measurement: Measurement::Argmax,
        decoding,
        ranges: [(0.0, 10.0); 3],
        q: [2.0, 3.0, 4.0],
        seed: 1,
        gain_filter_s: 0.0,
        pid: None,
        anchor: None,
    }
}

#[test]
fn the_gate_gives_the_hand_computed_outputs() {
    // k̄ = 0.8 and 0.6 for kp: spatial P(11) = 0.48 is the selected state.
    let fc = [[8.0, 5.0, 1.0], [6.0, 5.0, 9.0]];
    let mut gate = Gate::new(config(Correlation::Spatial, Decoding::Pmax), 2, 0.005);
    let (out, stages) = gate.fuse_traced(&fc);
    let kp = &stages[0];
    assert_eq!(kp.normalised, vec![0.8, 0.6]);
    for (a, b) in kp.superposed.iter().zip([0.08, 0.32, 0.12, 0.48]) {
        assert!((a - b).abs() < 1e-12, "{:?}", kp.superposed);
    }
    assert_eq!(kp.marked, 3);
    assert!((out[0] - 2.0 * 0.48).abs() < 1e-12);
    // kd: both at 0.5, all states 0.25, the first is selected.
    assert!((out[1] - 3.0 * 0.25).abs() < 1e-12);
    // ki: 0.1 and 0.9: P(10 in b1b0 = qubit 1 set) = 0.9·0.9 = 0.81.
    assert!((out[2] - 4.0 * 0.81).abs() < 1e-12);
    // After the oracle and the diffusion: α ↦ 2·mean − α with the marked amplitude negated.
    let amps: Vec<f64> = [0.08f64, 0.32, 0.12, 0.48].iter().map(|p| p.sqrt()).collect();
    let flipped = [amps[0], amps[1], amps[2], -amps[3]];
    let mean = flipped.iter().sum::<f64>() / 4.0;
    let after: Vec<f64> = flipped.iter().map(|a| (2.0 * mean - a).powi(2)).collect();
    for (a, b) in kp.after_interference.iter().zip(&after) {
        assert!((a - b).abs() < 1e-12);
    }
    // Amplified decoding reports the measured state's probability after interference.
    let mut g2 = Gate::new(config(Correlation::Spatial, Decoding::Amplified), 2, 0.005);
    let (o2, s2) = g2.fuse_traced(&fc);
    assert!((o2[0] - 2.0 * s2[0].after_interference[s2[0].measured]).abs() < 1e-12);
    // Classical decoding: the mean k̄ of the qubits the measured state sets.
    let mut g3 = Gate::new(config(Correlation::Spatial, Decoding::Classical), 2, 0.005);
    let (o3, s3) = g3.fuse_traced(&fc);
    let m = s3[0].measured;
    let ones: Vec<f64> = (0..2).filter(|q| m >> q & 1 == 1).map(|q| s3[0].qubits[q]).collect();
    let expect = if ones.is_empty() { 0.0 } else { ones.iter().sum::<f64>() / ones.len() as f64 };
    assert!((o3[0] - 2.0 * expect).abs() < 1e-12);
}

#[test]
fn temporal_correlations_see_the_past_and_probabilities_sum_to_one() {
    // Δt = 0.01 s = 2 samples of 5 ms.
    for corr in [Correlation::Temporal, Correlation::SpaceTime, Correlation::SpaceTime4, Correlation::Spatial] {
        let mut gate = Gate::new(config(corr, Decoding::Pmax), 2, 0.005);
        let series = [[[1.0; 3], [2.0; 3]], [[3.0; 3], [4.0; 3]], [[5.0; 3], [6.0; 3]], [[7.0; 3], [8.0; 3]]];
        for (k, fc) in series.iter().enumerate() {
            let (_, stages) = gate.fuse_traced(fc);
            for st in &stages {
                for p in [&st.superposed, &st.after_oracle, &st.after_interference] {
                    assert!(
                        (p.iter().sum::<f64>() - 1.0).abs() < 1e-12,
                        "{corr:?}: probabilities sum to {}",
                        p.iter().sum::<f64>()
                    );
                }
            }
            let q = &stages[0].qubits;
            let back = |i: usize| series[k.saturating_sub(2)][i][0] / 10.0;
            let now = |i: usize| series[k][i][0] / 10.0;
            let expect: Vec<f64> = match corr {
                Correlation::Spatial => vec![now(0), now(1)],
                Correlation::Temporal => vec![now(0), back(0), now(1), back(1)],
                Correlation::SpaceTime => vec![now(0), back(1)],
                Correlation::SpaceTime4 => vec![now(0), now(1), back(0), back(1)],
            };
            for (a, b) in q.iter().zip(&expect) {
                assert!((a - b).abs() < 1e-12, "{corr:?} sample {k}: {q:?} vs {expect:?}");
            }
        }
    }
}

#[test]
fn histogram_encoding_uses_the_windows_mid_distribution_function() {
    // Window 4: the qubit's P(|1⟩) is the fraction of the last 4 normalised values below the
    // newest plus half the fraction equal to it (ties at mid-rank).
    let mut gate = Gate::new(
        GateConfig { encoding: Encoding::Histogram, ..config(Correlation::Spatial, Decoding::Pmax) },
        2,
        0.005,
    );
    let fc1 = [3.0, 1.0, 4.0, 1.5, 2.0, 2.0];
    // By hand: [3] → ½; [3, 1] → ¼; [3, 1, 4] → (2 + ½)/3; [3, 1, 4, 1.5] → (1 + ½)/4;
    // [1, 4, 1.5, 2] → (2 + ½)/4; [4, 1.5, 2, 2] → (1 + 1)/4.
    let by_hand = [0.5, 0.25, 2.5 / 3.0, 1.5 / 4.0, 2.5 / 4.0, 0.5];
    let mut last = None;
    for (k, v) in fc1.iter().enumerate() {
        let (_, stages) = gate.fuse_traced(&[[*v; 3], [5.0; 3]]);
        assert!(
            (stages[0].qubits[0] - by_hand[k]).abs() < 1e-12,
            "sample {k}: {} vs {}",
            stages[0].qubits[0],
            by_hand[k]
        );
        // A constant signal ties with its whole window: an even superposition, never a basis
        // state (the old ECDF gave P = 1 here, and QFI of constant FCs a constant gain).
        assert_eq!(stages[0].qubits[1], 0.5);
        last = Some(stages[0].clone());
    }
    // Amplitudes are the square roots of the probabilities, signed by the oracle.
    let st = last.unwrap();
    for (a, p) in st.amplitudes[0].iter().zip(&st.superposed) {
        assert!((a * a - p).abs() < 1e-12);
    }
    assert!(st.amplitudes[1][st.marked] <= 0.0);
    // The older ECDF rule, kept for configs tuned with it: P(x ≤ v), so a constant is p = 1.
    let mut ecdf =
        Gate::new(GateConfig { encoding: Encoding::Ecdf, ..config(Correlation::Spatial, Decoding::Pmax) }, 2, 0.005);
    for (k, v) in fc1.iter().enumerate() {
        let (_, stages) = ecdf.fuse_traced(&[[*v; 3], [5.0; 3]]);
        let window = &fc1[k.saturating_sub(3)..=k];
        let expect = window.iter().filter(|&&x| x <= *v).count() as f64 / window.len() as f64;
        assert!((stages[0].qubits[0] - expect).abs() < 1e-12);
        assert_eq!(stages[0].qubits[1], 1.0);
    }
}

#[test]
fn bad_gate_configs_are_refused() {
    let c = config(Correlation::Spatial, Decoding::Pmax);
    assert!(c.check(1, 0.005).unwrap_err().to_string().contains("needs at least 2 FCs"));
    assert!(GateConfig { dt: -1.0, ..c.clone() }.check(2, 0.005).unwrap_err().to_string().contains("dt"));
    assert!(
        GateConfig { ranges: [(1.0, 1.0); 3], ..c.clone() }
            .check(2, 0.005)
            .unwrap_err()
            .to_string()
            .contains("LOW < HIGH")
    );
    assert!(
        GateConfig { correlation: Correlation::Temporal, ..c }
            .check(9, 0.005)
            .unwrap_err()
            .to_string()
            .contains("qubits")
    );
    assert!("timely".parse::<Correlation>().is_err());
}

#[test]
fn the_gates_fast_path_is_the_state_vector_path_to_the_bit() {
    // `Gate::fuse` computes the register on real numbers in reused buffers; `fuse_traced`
    // runs the state vector. Every option, one to three FCs, series with ties, clamping
    // (values outside the ranges), non-finite gains and constant stretches: the outputs and
    // the qubit counts agree exactly, sample by sample.
    let mut rng = StdRng::seed_from_u64(18);
    let mut compared = 0;
    for correlation in [Correlation::Spatial, Correlation::Temporal, Correlation::SpaceTime, Correlation::SpaceTime4] {
        for encoding in [Encoding::Direct, Encoding::Histogram, Encoding::Ecdf] {
            for measurement in [Measurement::Argmax, Measurement::Sampled] {
                for decoding in [Decoding::Pmax, Decoding::Amplified, Decoding::Classical] {
                    for fcs in 1..=3usize {
                        let cfg =
                            GateConfig { encoding, measurement, seed: rng.random(), ..config(correlation, decoding) };
                        if cfg.check(fcs, 0.005).is_err() {
                            continue;
                        }
                        let (mut fast, mut reference) =
                            (Gate::new(cfg.clone(), fcs, 0.005), Gate::new(cfg, fcs, 0.005));
                        for k in 0..300 {
                            let gains: Vec<[f64; 3]> = (0..fcs)
                                .map(|_| {
                                    std::array::from_fn(|_| match rng.random_range(0..10) {
                                        0 => 5.0,
                                        1 => rng.random_range(-5.0..15.0),
                                        2 if k % 50 == 7 => f64::NAN,
                                        3 => (rng.random_range(0..5) as f64) * 2.5,
                                        _ => rng.random_range(0.0..10.0),
                                    })
                                })
                                .collect();
                            let a = fast.fuse(&gains);
                            let (b, _) = reference.fuse_traced(&gains);
                            assert_eq!(
                                a.map(f64::to_bits),
                                b.map(f64::to_bits),
                                "{:?} sample {k}: {a:?} vs {b:?}",
                                fast.config
                            );
                            assert_eq!(fast.last_qubits(), reference.last_qubits());
                            compared += 1;
                        }
                        fast.reset();
                        reference.reset();
                        let g = [[1.0, 2.0, 3.0]; 3];
                        assert_eq!(fast.fuse(&g[..fcs]), reference.fuse_traced(&g[..fcs]).0);
                    }
                }
            }
        }
    }
    assert!(compared > 40_000, "{compared} samples compared");
}

#[test]
fn a_gate_runs_at_any_sample_period_with_its_lag_the_nearest_whole_number_of_samples() {
    // Δt = 0.085 s is 17 samples of 5 ms and 8.5 of 10 ms (a test family's sample period): the
    // gate runs at both, its lag at 10 ms being 9 samples (half-way rounds up).
    let dt = |c: Correlation, dt: f64| GateConfig { dt, ..config(c, Decoding::Pmax) };
    for c in [Correlation::Spatial, Correlation::Temporal, Correlation::SpaceTime] {
        for ts in [0.005, 0.01, 0.003] {
            assert_eq!(dt(c, 0.085).check(2, ts), Ok(()), "{c:?} ts {ts}");
        }
    }
    // The lag is what the rounded Δt gives: fusing a history with Δt 0.085 s at 10 ms equals
    // fusing it with 0.09 s, and differs from 0.08 s.
    let fc: Vec<[[f64; 3]; 2]> =
        (0..30).map(|k| [[k as f64 % 7.0, 5.0, (k * k) as f64 % 10.0], [6.0, k as f64 % 4.0, 9.0]]).collect();
    let run = |d: f64| {
        let mut g = Gate::new(dt(Correlation::Temporal, d), 2, 0.01);
        fc.iter().map(|x| g.fuse(x)).collect::<Vec<_>>()
    };
    assert_eq!(run(0.085), run(0.09));
    assert_ne!(run(0.085), run(0.08));
    // Spatial correlation reads no lag: its Δt changes nothing.
    let spatial = |d: f64| {
        let mut g = Gate::new(dt(Correlation::Spatial, d), 2, 0.01);
        fc.iter().map(|x| g.fuse(x)).collect::<Vec<_>>()
    };
    assert_eq!(spatial(0.085), spatial(0.01));
}

#[test]
fn the_fused_gains_low_pass_follows_its_recurrence() {
    // τ = 0.02 s at ts = 0.005: a = 0.2. Its first output is the fused value itself, each next
    // one k + a·(fused − k), on the unfiltered gate's outputs; reset starts it again.
    let fc: Vec<[[f64; 3]; 2]> =
        (0..20).map(|k| [[(k % 5) as f64 * 2.0, 5.0, 1.0], [6.0, (k % 3) as f64, 9.0]]).collect();
    let plain: Vec<[f64; 3]> = {
        let mut g = Gate::new(config(Correlation::Spatial, Decoding::Pmax), 2, 0.005);
        fc.iter().map(|x| g.fuse(x)).collect()
    };
    let filtered_config = GateConfig { gain_filter_s: 0.02, ..config(Correlation::Spatial, Decoding::Pmax) };
    let mut g = Gate::new(filtered_config.clone(), 2, 0.005);
    let a = 0.005 / (0.02 + 0.005);
    let mut k = plain[0];
    for (i, x) in fc.iter().enumerate() {
        if i > 0 {
            k = [0, 1, 2].map(|j| k[j] + a * (plain[i][j] - k[j]));
        }
        assert_eq!(g.fuse(x), k, "sample {i}");
    }
    // The plain gate's kp moves; the filtered one moves less (total variation).
    let tv = |v: &[[f64; 3]]| v.windows(2).map(|w| (w[1][0] - w[0][0]).abs()).sum::<f64>();
    let mut g2 = Gate::new(filtered_config.clone(), 2, 0.005);
    let smooth: Vec<[f64; 3]> = fc.iter().map(|x| g2.fuse(x)).collect();
    assert!(tv(&plain) > 0.0 && tv(&smooth) < 0.5 * tv(&plain), "{} vs {}", tv(&smooth), tv(&plain));
    g2.reset();
    assert_eq!(g2.fuse(&fc[0]), plain[0]);
    // The traced path filters the same way.
    let mut g3 = Gate::new(filtered_config.clone(), 2, 0.005);
    let traced: Vec<[f64; 3]> = fc.iter().map(|x| g3.fuse_traced(x).0).collect();
    assert_eq!(traced, smooth);
    // And a time constant out of range is refused with its field.
    for bad in [-0.1, f64::NAN, 11.0] {
        let e = GateConfig { gain_filter_s: bad, ..filtered_config.clone() }.check(2, 0.005).unwrap_err();
        assert!(e.to_string().starts_with("gain_filter_s:"), "{e}");
    }
}
