#!/usr/bin/env bash
# Times gymnasium's CartPole step() and qfi's cart-pole plant step on the same number of steps,
# in one go, and prints the ratio. gymnasium is installed from PyPI into a venv this script
# makes (target/gym-venv, or $QFI_VENV).
#
#   benches/vs_gymnasium.sh [STEPS]     (default 200000; needs python3-venv and access to PyPI)
#
# The two steps are not the same work: gymnasium's is one explicit-Euler step of its own
# cart-pole (tau = 0.02 s) plus its Python environment machinery; qfi's is one RK4 step (four
# derivative evaluations, entropy production integrated alongside) of the paper's model.
# Both raw `env.unwrapped.step` and the wrapped `env.step` users call are timed.
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-200000}
venv=${QFI_VENV:-target/gym-venv}
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check gymnasium
cargo build --release --quiet --example plant_steps
qfi_ns=$(target/release/examples/plant_steps "$steps")
read -r gym_ns raw_ns < <("$venv/bin/python" - "$steps" <<'PY'
import sys, time
import gymnasium as gym
steps = int(sys.argv[1])
def run(step, reset):
    reset()
    t0 = time.perf_counter()
    obs = None
    a = 0
    for _ in range(steps):
        obs, r, term, trunc, info = step(a)
        a = 1 - a
        if term or trunc:
            reset()
    return (time.perf_counter() - t0) * 1e9 / steps
env = gym.make("CartPole-v1")
wrapped = run(env.step, lambda: env.reset(seed=0))
raw = run(env.unwrapped.step, lambda: env.unwrapped.reset(seed=0))
print(f"{wrapped:.1f} {raw:.1f}")
PY
)
printf '%-40s %12s\n' "step" "ns/step"
printf '%-40s %12s\n' "gymnasium CartPole-v1 env.step()" "$gym_ns"
printf '%-40s %12s\n' "gymnasium env.unwrapped.step()" "$raw_ns"
printf '%-40s %12s\n' "qfi cartpole RK4 step (1 ms)" "$qfi_ns"
python3 -c "print('ratio: %.0fx (env.step), %.0fx (unwrapped.step)' % ($gym_ns / $qfi_ns, $raw_ns / $qfi_ns))"
