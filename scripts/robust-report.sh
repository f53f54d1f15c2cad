#!/usr/bin/env bash
# The robust design's test (issue #48): the shipped test families, drawn before any controller
# ran on them, 200 seeds a situation past every design seed, and S1–S4 on 500; then the README's
# tables, printed from the reports' JSON by scripts/robust-tables.py.
#
#   scripts/robust-report.sh [OUT]     (QFI=path runs that binary instead of building one)
#
# Controllers: the robust QFI (kb/cartpole/robust/), the GA-PID designed on the same family
# with the same criterion and budget, the robust QFI's mean-gains PID, the LQR (Bryson's rule:
# Q = diag(1/0.2², 1/1², 1/0.5², 1/1²), R = 1/5²; it measures the whole state), the paper's QFI
# and its S1+S2 GA-PID. Each family is reported twice, against the GA-PID and against the
# mean-gains PID (the same runs: a run depends only on its situation, controller and seed).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/robust}
if [ -z "${QFI:-}" ]; then cargo build --release --quiet; fi
q=${QFI:-target/release/qfi}
mkdir -p "$out"
r=kb/cartpole/robust
robust="qfi:$r/kb1.json,$r/kb2.json@$r/qfi.json"
pid="pid:$r/pid.json"
mean="mean-gains:$robust"
lqr="lqr:25,1,4,1/0.04"
paper="qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json"
s1s2="pid:kb/cartpole/pid-s1s2.json"
controllers=("$robust" "$pid" "$mean" "$lqr" "$paper" "$s1s2")
for family in cartpole-moderate cartpole-moderate-confirm; do
  for ref in pid mean; do
    [ "$ref" = pid ] && reference=$pid || reference=$mean
    [ -s "$out/$family-vs-$ref.json" ] || "$q" report --family "kb/families/$family.json" --count 40 --seeds 200 \
      --seed 100001 --controllers "${controllers[@]}" --reference "$reference" --json --quiet \
      >"$out/$family-vs-$ref.json"
  done
done
[ -s "$out/bench.json" ] || "$q" report --situations S1,S2,S3,S4 --seeds 500 --seed 100001 \
  --controllers "${controllers[@]}" --reference "$pid" --json --quiet >"$out/bench.json"
python3 scripts/robust-tables.py "$out"
