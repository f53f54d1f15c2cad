#!/usr/bin/env bash
# Issue #19: the C that `qfi kb export-c` writes for KB1 and KB2, built for this host (gcc -O2),
# against qfi's own evaluator on the same inputs in one go: code size (`size` of the object:
# text = code and tables) and time per evaluation, and the ratio. The inputs are the
# (e, ė, ∫e) of a KB2 run in S1 (what an FC sees in the loop) from `qfi simulate --out`.
# Then the whole shipped QFI controller from `qfi gate export-c`: its size and time per step
# on that run's angles.
#
#   benches/export_c.sh [RUNS]     (passes over the inputs; default 200)
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-200}
cargo build --release --quiet
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
qfi=target/release/qfi
# The loop's inputs: e = -theta, de ~ -dtheta, ie by the rectangle rule (Ts = 5 ms).
$qfi simulate --situation S1 --controller fc:kb/cartpole/kb2.json --seed 1 --out "$tmp/run.csv" > /dev/null
awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
         { ie -= 0.005 * $c["theta"]; printf "%.17g %.17g %.17g\n", -$c["theta"], -$c["dtheta"], ie }' \
  "$tmp/run.csv" > "$tmp/rows.txt"
{ echo "e de ie"; cat "$tmp/rows.txt"; } > "$tmp/rows.fld"
for kb in kb1 kb2; do
  for real in double float; do
    $qfi kb export-c "kb/cartpole/$kb.json" --out "$tmp/$real" --name "$kb" --real "$real" > /dev/null
    cc -std=c99 -O2 -c -o "$tmp/$kb-$real.o" "$tmp/$real/$kb.c"
    cc -std=c99 -O2 -o "$tmp/$kb-$real" -I"$tmp/$real" "-DKB_HEADER=\"$kb.h\"" "-DKB_INPUTS=${kb}_INPUTS" \
      "-DKB_OUTPUTS=${kb}_OUTPUTS" "-DKB_EVAL=${kb}_eval" benches/c/kb_eval_bench.c "$tmp/$kb-$real.o" -lm
    text=$(size "$tmp/$kb-$real.o" | awk 'NR == 2 { print $1 }')
    echo "$kb ($real): object text $text bytes (code and tables)"
    "$tmp/$kb-$real" "$tmp/rows.txt" "$runs" | tee "$tmp/c-$kb-$real.txt"
  done
  q=$($qfi kb bench "kb/cartpole/$kb.json" --input "$tmp/rows.fld" --runs "$runs" --json)
  q_ns=$(echo "$q" | sed -E 's/.*"ns_per_eval": *([0-9.eE+-]+).*/\1/')
  c_ns=$(sed -E 's/^C +: ([0-9.]+) ns.*/\1/' "$tmp/c-$kb-double.txt")
  awk -v c="$c_ns" -v q="$q_ns" -v kb="$kb" 'BEGIN { printf "%s: qfi %.1f ns/eval, C (double) %.1f ns/eval; C / qfi = %.2f\n", kb, q, c, c / q }'
done
$qfi gate export-c kb/cartpole/qfi.json --kbs kb/cartpole/kb1.json,kb/cartpole/kb2.json --out "$tmp/qfi" > /dev/null
cc -std=c99 -O2 -c -o "$tmp/qfi.o" "$tmp/qfi/qfi_controller.c"
cc -std=c99 -O2 -o "$tmp/qfi-step" -I"$tmp/qfi" benches/c/qfi_step_bench.c "$tmp/qfi.o" -lm
awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next } { printf "%.17g\n", $c["theta"] }' "$tmp/run.csv" > "$tmp/ys.txt"
echo "QFI controller (2 FCs + gate + PID, double): object text $(size "$tmp/qfi.o" | awk 'NR == 2 { print $1 }') bytes"
"$tmp/qfi-step" "$tmp/ys.txt" "$runs"
