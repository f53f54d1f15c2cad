//! Times `N` steps of the cart-pole plant (one RK4 step of 1 ms each, under a bang-bang force
//! like gymnasium's CartPole actions) and prints nanoseconds per step. Used by
//! `benches/vs_gymnasium.sh`.
//!
//! `cargo run --release --example plant_steps -- 100000`

use std::hint::black_box;
use std::time::Instant;

use qfi::plant::{CartPole, CartPoleModel, CartPoleParams, Integrator, Rk4};

fn main() {
    let steps: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let plant = CartPole::new(CartPoleParams::default(), CartPoleModel::Paper);
    let mut rk4 = Rk4::new(6);
    let start_state = [0.02, 0.0, 0.0, 0.0, 0.0, 0.0];
    let mut x = start_state;
    let start = Instant::now();
    for k in 0..steps {
        // Push against the lean, and start over when the pole falls (as an episode would).
        let u = -(5.0f64.copysign(x[0]));
        rk4.step(&plant, k as f64 * 1e-3, &mut x, &[u], 1e-3);
        if x[0].abs() > 0.2 {
            x = start_state;
        }
    }
    let ns = start.elapsed().as_secs_f64() * 1e9 / steps as f64;
    black_box(x);
    println!("{ns:.2}");
}
