#!/usr/bin/env bash
# Issue #18's first row: a 20-s fixed-PID run in S1 as `qfi report` runs it against a plain C
# loop of the same work (benches/c/cartpole_pid.c, gcc -O2, glibc's sincos), both on one
# thread, one after the other, and the ratio. qfi's time is the throughput line `qfi report`
# prints on stderr (runs only: loading and the table are outside it).
#
#   benches/vs_c.sh [RUNS]     (default 2000)
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-2000}
cargo build --release --quiet
cc -O2 -std=c99 -o target/cartpole_pid benches/c/cartpole_pid.c -lm
c_line=$(target/cartpole_pid "$runs")
q_line=$(RAYON_NUM_THREADS=1 target/release/qfi report --situations S1 --controllers pid:kb/cartpole/pid-s1s2.json \
  --seeds "$runs" 2>&1 >/dev/null | grep '^report:')
echo "$c_line"
echo "qfi   : $q_line"
c_ns=$(echo "$c_line" | sed -E 's/.*: ([0-9]+) ns\/run.*/\1/')
q_rate=$(echo "$q_line" | sed -E 's/.*\(([0-9]+) runs\/s\).*/\1/')
awk -v c="$c_ns" -v r="$q_rate" 'BEGIN { q = 1e9 / r; printf "ns/run: C %.0f, qfi %.0f; qfi / C = %.2f\n", c, q, q / c }'
