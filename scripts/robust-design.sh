#!/usr/bin/env bash
# The cart-pole's robust design (issue #48), from scratch, into kb/cartpole/robust/ (or DIR):
# every step on the first 20 draws of the design family kb/families/cartpole-moderate-design.json
# (role design, seed 4801) with one criterion and one GA budget, nothing on a test family.
#
#   scripts/robust-design.sh [DIR]          (QFI=path runs that binary instead of building one)
#
# 1. The GA-PID on the draws, with the default PID core and with conditional integration; the
#    core whose GA-PID has the lower design fitness is the design's (a choice on the design
#    draws alone), and that GA-PID is the baseline designed for the same family with the same
#    criterion and budget (pid.json).
# 2. Two state-coded teaching signals on the draws, started from that GA-PID: FC1 by ∫θ² + ∫θ̇²,
#    FC2 by ∫|θ| + ∫|θ̇| (the paper's two criteria), each judged and recorded over every draw.
# 3. Their KBs by the SCO chain: a completed grid, inputs 25 % wider than the signal's, every
#    gain in [0, the teaching bounds].
# 4. The gate by sco qfi on the draws: the paper's options, the fused gains' low-pass and the
#    anchor (qfi's extensions) at the GA-PID's gains with δ in [0, 0.5], the GA started from
#    δ = 0 too.
# Each step is skipped when its file exists (delete one to redo it and what follows).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-kb/cartpole/robust}
if [ -z "${QFI:-}" ]; then cargo build --release --quiet; fi
q=${QFI:-target/release/qfi}
mkdir -p "$out"
family=(--design-family kb/families/cartpole-moderate-design.json --count 20)
criterion='cvar(0.2, ise+2e-4*entropy_controller)'
ga=(--population 40 --generations 40 --seed 48 --quiet)

for core in default conditional; do
  pid=()
  [ "$core" = conditional ] && pid=(--pid anti_windup=conditional)
  [ -s "$out/pid-$core.json" ] || "$q" sco pid "${family[@]}" --criterion "$criterion" --noise-seeds 3 \
    "${pid[@]}" "${ga[@]}" --out "$out/pid-$core.json" >/dev/null
done
fitness() { python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["provenance"]["fitness"])' "$1"; }
core=$(python3 -c 'import sys; d, c = map(float, sys.argv[1:]); print("conditional" if c < d else "default")' \
  "$(fitness "$out/pid-default.json")" "$(fitness "$out/pid-conditional.json")")
echo "PID core: $core (design fitness: default $(fitness "$out/pid-default.json"), conditional $(fitness "$out/pid-conditional.json"))"
pid=()
[ "$core" = conditional ] && pid=(--pid anti_windup=conditional)
cp "$out/pid-$core.json" "$out/pid.json"

[ -s "$out/ts1.csv" ] || "$q" sco teach "${family[@]}" --criterion ise+ise_dtheta --coding state --noise-seeds 1 \
  --start-from "$out/pid.json" "${pid[@]}" "${ga[@]}" --out "$out/ts1.csv" >/dev/null
[ -s "$out/ts2.csv" ] || "$q" sco teach "${family[@]}" --criterion iae+iae_dtheta --coding state --noise-seeds 1 \
  --start-from "$out/pid.json" "${pid[@]}" "${ga[@]}" --out "$out/ts2.csv" >/dev/null
for i in 1 2; do
  [ -s "$out/kb$i.json" ] || "$q" sco train --signal "$out/ts$i.csv" --complete --margin 0.25 --seed 48 --quiet \
    --out "$out/kb$i.json" >/dev/null
done
[ -s "$out/qfi.json" ] || "$q" sco qfi --kbs "$out/kb1.json,$out/kb2.json" "${family[@]}" --criterion "$criterion" \
  --noise-seeds 3 --gain-filters 0,0.02,0.05,0.1,0.2 --anchor "$out/pid.json" --delta-max 0.5 "${pid[@]}" \
  "${ga[@]}" --out "$out/qfi.json" >/dev/null
echo "written: $(ls "$out" | tr '\n' ' ')"
