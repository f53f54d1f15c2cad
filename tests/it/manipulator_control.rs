//! The manipulator's QFI controller: link i fuses FC i, i+1, i+2 (wrapping), each FC fed its
//! own joint's errors.

use qfi::control::manipulator::{ManipulatorQfi, ManipulatorQfiConfig};
use qfi::control::pid::ErrorSignals;
use qfi::control::{Controller, FuzzyGains, GainSchedule, JointLoop};
use qfi::fuzzy::Engine;
use qfi::fuzzy::format::read_engine;
use qfi::gate::{Correlation, Gate, GateConfig};

fn kbs() -> Vec<Engine> {
    ["kb/cartpole/kb1.json", "kb/cartpole/kb2.json"]
        .iter()
        .map(|p| read_engine(std::path::Path::new(p), Default::default()).unwrap())
        .collect()
}

#[test]
fn each_link_fuses_its_own_fc_and_the_next_two_with_wrapping() {
    let k = kbs();
    // Five joints with alternating KBs, so neighbours differ.
    let refs: Vec<&Engine> = (0..5).map(|i| &k[i % 2]).collect();
    let base = GateConfig::defaults(Correlation::Spatial, [(0.0, 1.0); 3]);
    let cfg = ManipulatorQfiConfig::neighbours(&refs, &base, [1.0, 0.5, 2.0]);
    assert_eq!(cfg.neighbours, 3);
    assert_eq!(cfg.fused(3, 5).collect::<Vec<_>>(), [3, 4, 0]);
    assert_eq!(cfg.fused(4, 5).collect::<Vec<_>>(), [4, 0, 1]);
    let lp = JointLoop {
        targets: vec![0.1, -0.05, 0.02, 0.08, -0.1],
        limits: vec![50.0; 5],
        ts: 0.001,
        tf: 0.005,
        core: Default::default(),
    };
    let mut ctl = ManipulatorQfi::new(&refs, &cfg, &lp).unwrap();
    let mut chains = vec![ErrorSignals::with_filter(0.001, 0.005); 5];
    let mut fcs: Vec<FuzzyGains> = refs.iter().map(|kb| FuzzyGains::new(kb).unwrap()).collect();
    let mut gates: Vec<Gate> = cfg.links.iter().map(|c| Gate::new(c.clone(), 3, 0.001)).collect();
    let mut u = [0.0; 5];
    let ys = [[0.0, 0.0, 0.0, 0.0, 0.0], [0.01, -0.01, 0.005, 0.02, -0.03], [0.03, -0.02, 0.01, 0.05, -0.06]];
    for (k, y) in ys.iter().enumerate() {
        let t = k as f64 * 0.001;
        ctl.control(t, y, &mut u);
        let mut per = [[0.0; 3]; 5];
        for i in 0..5 {
            chains[i].update(lp.targets[i] - y[i]);
            let g = fcs[i].gains(t, chains[i].e, chains[i].de, chains[i].ie);
            per[i] = [g.kp, g.kd, g.ki];
        }
        for i in 0..5 {
            let [kp, kd, ki] = gates[i].fuse(&[per[i], per[(i + 1) % 5], per[(i + 2) % 5]]);
            let c = &chains[i];
            let want = (kp * c.e + kd * c.de + ki * c.ie).clamp(-50.0, 50.0);
            assert!((u[i] - want).abs() <= 1e-12 * want.abs().max(1.0), "sample {k} joint {i}: {} vs {want}", u[i]);
        }
    }
    // Link i scales by the top of its own FC's range times the multiplier; it normalises by
    // the union of the three FCs' ranges.
    let own = qfi::control::qfi::output_ranges(&[refs[1]]);
    assert!((cfg.links[1].q[1] - 0.5 * own[1].1).abs() < 1e-12);
    let union = qfi::control::qfi::output_ranges(&[refs[1], refs[2], refs[3]]);
    assert_eq!(cfg.links[1].ranges, union);
}

#[test]
fn a_config_for_another_chain_is_refused() {
    let k = kbs();
    let refs: Vec<&Engine> = (0..4).map(|i| &k[i % 2]).collect();
    let base = GateConfig::defaults(Correlation::Spatial, [(0.0, 1.0); 3]);
    let cfg = ManipulatorQfiConfig::neighbours(&refs, &base, [1.0; 3]);
    let lp = JointLoop { targets: vec![0.0; 3], limits: vec![1.0; 3], ts: 0.001, tf: 0.005, core: Default::default() };
    let three: Vec<&Engine> = refs[..3].to_vec();
    let err = ManipulatorQfi::new(&three, &cfg, &lp).err().unwrap().to_string();
    assert!(err.contains("links: expected 3 gate configs (one per joint), found 4"), "{err}");
    let mut bad = cfg.clone();
    bad.links[2].gain_filter_s = -0.5;
    let lp4 = JointLoop { targets: vec![0.0; 4], limits: vec![1.0; 4], ts: 0.001, tf: 0.005, core: Default::default() };
    let err = ManipulatorQfi::new(&refs, &bad, &lp4).err().unwrap().to_string();
    assert!(err.starts_with("links[2]: gain_filter_s: expected a time constant"), "{err}");
}
