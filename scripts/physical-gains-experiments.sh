#!/usr/bin/env bash
# Physical gains and a design for robustness (issue 34): the cart-pole designs built after the
# KB chain was made to keep every gain in [0, its stated maximum], each tested on S1–S4 (SEEDS
# fresh seeds from FIRST) and on the first 40 situations of kb/families/cartpole-wide.json
# (FAMILY_SEEDS seeds from 100001), beside three baselines: the PID at the design's own
# time-mean gains, the GA-PID on S1 + S2 with the paper's thermodynamic criterion
# (kb/cartpole/pid-s1s2.json) and the GA-PID on S1 + S2 with the robust design's criterion and
# variants (kb/cartpole/pid-s1s2-cvar.json).
#
#   scripts/physical-gains-experiments.sh [SEEDS [FIRST [FAMILY_SEEDS [FAMILY]]]]
#       (default 500 seeds from 100001, 200 per family situation, cartpole-wide; writes
#        target/physical/)
#
# Every design uses the state-coded teaching signals of design F (scripts/robustness-experiments.sh)
# and KBs with a completed grid and 25 % wider input ranges; they differ in:
#   G   gains bounded by the teaching signal's own largest values; the paper's gate options,
#       criterion ∫θ² + 2e-4·S_u (the `# max_gains:` line removed from the signal, which is how
#       the chain bounded the gains before the signal recorded its bounds)
#   G2  gains bounded by the bounds the teaching GA searched (the signal's `max_gains`, 500, 100,
#       100), the paper's gate options, the same criterion
#   H   G's KBs; the gate chosen with the robust criterion cvar(0.2, ∫θ² + 2e-4·S_u) over
#       ±10 % variants of the cart mass and the pole half-length, among the paper's options and
#       a low-pass on the fused gains (τ ∈ {0, 0.02, 0.05, 0.1, 0.2} s, qfi's extension)
#   H2  G2's KBs with H's gate design: what kb/cartpole ships
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-500}
first=${2:-100001}
fseeds=${3:-200}
family=${4:-kb/families/cartpole-wide.json}
cargo build --release --quiet
q=target/release/qfi
out=target/physical
mkdir -p "$out"
variants=(--variants init.theta0_deg=5,10,15 --variants init.dtheta0=-0.5,0.1,0.5)
thermo='ise+2e-4*entropy_controller'
robust=(--criterion "cvar(0.2, $thermo)" --variants plant.m_c=0.9,1,1.1 --variants plant.l=0.486,0.54,0.594)
filters=(--gain-filters 0,0.02,0.05,0.1,0.2)
ga=(--population 24 --generations 20 --quiet)

[ -s "$out/ts1.csv" ] || "$q" sco teach --situation S1 --criterion ise+ise_dtheta --coding state "${variants[@]}" \
  --start-from kb/cartpole/pid-s1.json --out "$out/ts1.csv" --quiet
[ -s "$out/ts2.csv" ] || "$q" sco teach --situation S2 --criterion iae+iae_dtheta --coding state "${variants[@]}" \
  --start-from kb/cartpole/pid-s2.json --out "$out/ts2.csv" --quiet
for i in 1 2; do
  grep -v '^# max_gains:' "$out/ts$i.csv" >"$out/ts$i-tsmax.csv"
  [ -s "$out/kb$i-tsmax.json" ] || "$q" sco train --signal "$out/ts$i-tsmax.csv" --complete --margin 0.25 \
    --out "$out/kb$i-tsmax.json" --quiet >/dev/null
  [ -s "$out/kb$i.json" ] || "$q" sco train --signal "$out/ts$i.csv" --complete --margin 0.25 \
    --out "$out/kb$i.json" --quiet >/dev/null
done
kbs() { case $1 in G | H) echo "$out/kb1-tsmax.json,$out/kb2-tsmax.json" ;; *) echo "$out/kb1.json,$out/kb2.json" ;; esac; }
for d in G G2; do
  [ -s "$out/qfi-$d.json" ] || "$q" sco qfi --kbs "$(kbs $d)" --criterion "$thermo" "${ga[@]}" --out "$out/qfi-$d.json" >/dev/null
done
for d in H H2; do
  [ -s "$out/qfi-$d.json" ] || "$q" sco qfi --kbs "$(kbs $d)" "${robust[@]}" "${filters[@]}" "${ga[@]}" \
    --out "$out/qfi-$d.json" >/dev/null
done
[ -s "$out/pid-thermo.json" ] || "$q" sco pid --situations S1,S2 --criterion "$thermo" --quiet --out "$out/pid-thermo.json" >/dev/null
[ -s "$out/pid-cvar.json" ] || "$q" sco pid --situations S1,S2 "${robust[@]}" --quiet --out "$out/pid-cvar.json" >/dev/null

fname=$(basename "$family" .json)
for d in G G2 H H2; do
  qfi="qfi:$(kbs $d)@$out/qfi-$d.json"
  controllers=("$qfi" "mean-gains:$qfi" "pid:$out/pid-thermo.json" "pid:$out/pid-cvar.json")
  for ref in mean "pid:$out/pid-thermo.json" "pid:$out/pid-cvar.json"; do
    [ "$ref" = mean ] && ref="mean-gains:$qfi"
    tag=$(case $ref in mean-gains:*) echo mean ;; *thermo*) echo thermo ;; *) echo cvar ;; esac)
    "$q" report --situations S1,S2,S3,S4 --seeds "$seeds" --seed "$first" --controllers "$qfi" --reference "$ref" \
      --json --quiet >"$out/s-$d-$tag-$first.json"
    "$q" report --family "$family" --count 40 --seeds "$fseeds" --seed 100001 --controllers "${controllers[@]}" \
      --reference "$ref" --json --quiet >"$out/f-$d-$tag-$fname.json"
  done
done

python3 - "$out" "$first" "$fname" <<'EOF'
import json, sys
out, first, fname = sys.argv[1:]
def fmt(p): return "p < 0.001" if p < 0.001 else f"p = {p:.3f}"
def short(v): return {"better": "better", "worse": "worse", "no_difference": "same"}.get(v, v)
def ci(lo, hi, scale=1.0, digits=5): return f"[{scale * lo:.{digits}f}, {scale * hi:.{digits}f}]"
print(f"| design | S3 failures (seeds {first}–) [95 % CI, %] | S3 ISE [95 % CI] | S3, PID at its mean gains: failures; verdicts | GA-PID thermo | GA-PID cvar | S4 ISE [95 % CI] | family failed runs [95 % CI] | family vs mean-gains (failures better/worse; ISE better/worse) | vs GA-PID thermo | vs GA-PID cvar |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for d in ["G", "G2", "H", "H2"]:
    row = [d]
    s = {tag: json.load(open(f"{out}/s-{d}-{tag}-{first}.json"))["rows"] for tag in ["mean", "thermo", "cvar"]}
    q3 = next(r for r in s["mean"] if r["situation"] == "S3" and r["controller"].startswith("qfi:"))
    q4 = next(r for r in s["mean"] if r["situation"] == "S4" and r["controller"].startswith("qfi:"))
    row += [f"{q3['failures']}/{q3['seeds']} {ci(*q3['failure_ci95'], 100, 1)}", f"{q3['ise_mean']:.5f} {ci(*q3['ise_ci95'])}"]
    for tag in ["mean", "thermo", "cvar"]:
        r = next(r for r in s[tag] if r["situation"] == "S3" and r["controller"].startswith("qfi:"))
        b = next(r for r in s[tag] if r["situation"] == "S3" and not r["controller"].startswith("qfi:"))
        ref = r["reference"]
        row.append(f"{b['failures']} {ci(*b['failure_ci95'], 100, 1)}: {short(ref['failures']['verdict'])}; {short((ref.get('ise') or {}).get('verdict', '—'))}")
    row.append(f"{q4['ise_mean']:.5f} {ci(*q4['ise_ci95'])}")
    for i, tag in enumerate(["mean", "thermo", "cvar"]):
        f = json.load(open(f"{out}/f-{d}-{tag}-{fname}.json"))["family"]["rows"]
        q = next(r for r in f if r["controller"].startswith("qfi:"))
        if i == 0:
            lo, hi = q["failure_ci95"]
            row.append(f"{100 * q['failures'] / q['runs']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]")
        v = q["versus"]
        row.append(f"{v['failures']['better']}/{v['failures']['worse']}; {v['metric']['better']}/{v['metric']['worse']} of {40 - v['metric']['untested']}")
    print("| " + " | ".join(row) + " |")
EOF
