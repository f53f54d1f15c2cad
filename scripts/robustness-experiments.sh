#!/usr/bin/env bash
# The robustness experiments of issue 13: which teaching signal, which gate, which criterion
# makes QFI over KB1 + KB2 do what a fixed PID cannot. Every design step sees S1, S2 and their
# variants only; every design is then tested on 500 fresh seeds (100001–100500) in S1–S4,
# next to the two baselines: a fixed PID at that QFI's own time-mean gains (mean-gains:) and
# one PID designed by GA on S1 + S2 with the same criterion as the gate.
#
#   scripts/robustness-experiments.sh [SEEDS [FIRST]]   (default 500 seeds from 100001;
#                                                         writes target/robustness/)
#
# Designs (KB1 from S1 with ∫θ² + ∫θ̇², KB2 from S2 with ∫|θ| + ∫|θ̇|, both teaching GAs
# started from that situation's GA-PID, as the shipped KBs were):
#   A  the paper's chain: step-coded K(t) from the nominal initial state (the KBs shipped
#      before this study); paper gate
#   B  coverage: step-coded K(t), judged and recorded over 9 initial states (θ₀ 5/10/15°,
#      θ̇₀ −0.5/0.1/0.5 rad/s) × 3 noise seeds; paper gate
#   C  state-coded K(|e|, |ė|) (4 × 4 nodes, interpolated) over the same 9 initial states;
#      paper gate
#   D  C's teaching signals, KBs with a completed grid (every cell has a rule) and input
#      ranges 25 % wider than the TS's; paper gate
#   E  D with the gate's extensions allowed (amplified decoding)
#   F  D with the thermodynamic criterion ∫θ² + 2e-4·S_u for the gate and its GA-PID baseline
#      (the design shipped in kb/cartpole since: every prescription of issue 13 item 5 with the
#      paper's criterion; see the README for how it was chosen and confirmed)
# "Paper gate": `sco qfi` choosing among the paper's options (encoding direct/histogram,
# correlation, Δt, decoding Q·P_max or classical, Q per gain) on S1 + S2 by the criterion.
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-500}
first=${2:-100001}
cargo build --release --quiet
q=target/release/qfi
out=target/robustness
mkdir -p "$out"
variants=(--variants init.theta0_deg=5,10,15 --variants init.dtheta0=-0.5,0.1,0.5)
ga=(--population 24 --generations 20 --quiet)

teach() { # NAME SITUATION CRITERION PID EXTRA…
  local name=$1 s=$2 c=$3 pid=$4
  shift 4
  [ -s "$out/$name.csv" ] || "$q" sco teach --situation "$s" --criterion "$c" --start-from "$pid" "$@" \
    --out "$out/$name.csv" --quiet
}
train() { # TS KB EXTRA…
  local ts=$1 kb=$2
  shift 2
  [ -s "$out/$kb.json" ] || "$q" sco train --ts "$out/$ts.csv" --out "$out/$kb.json" --quiet "$@" >/dev/null
}
gate() { # DESIGN KB1 KB2 CRITERION EXTRA…
  local d=$1 k1=$2 k2=$3 c=$4
  shift 4
  [ -s "$out/qfi-$d.json" ] || "$q" sco qfi --kbs "$k1,$k2" --criterion "$c" "${ga[@]}" "$@" \
    --out "$out/qfi-$d.json" >/dev/null
}

# Teaching signals and KBs.
teach ts1-time S1 ise+ise_dtheta kb/cartpole/pid-s1.json
teach ts2-time S2 iae+iae_dtheta kb/cartpole/pid-s2.json
teach ts1-cover S1 ise+ise_dtheta kb/cartpole/pid-s1.json "${variants[@]}"
teach ts2-cover S2 iae+iae_dtheta kb/cartpole/pid-s2.json "${variants[@]}"
teach ts1-state S1 ise+ise_dtheta kb/cartpole/pid-s1.json --coding state "${variants[@]}"
teach ts2-state S2 iae+iae_dtheta kb/cartpole/pid-s2.json --coding state "${variants[@]}"
train ts1-time kb1-time
train ts2-time kb2-time
train ts1-cover kb1-cover
train ts2-cover kb2-cover
train ts1-state kb1-state
train ts2-state kb2-state
train ts1-state kb1-full --complete --margin 0.25
train ts2-state kb2-full --complete --margin 0.25

# Gates, and the GA-PID baselines of each gate criterion.
thermo='ise+2e-4*entropy_controller'
gate A "$out/kb1-time.json" "$out/kb2-time.json" ise
gate B "$out/kb1-cover.json" "$out/kb2-cover.json" ise
gate C "$out/kb1-state.json" "$out/kb2-state.json" ise
gate D "$out/kb1-full.json" "$out/kb2-full.json" ise
gate E "$out/kb1-full.json" "$out/kb2-full.json" ise --extensions
gate F "$out/kb1-full.json" "$out/kb2-full.json" "$thermo"
[ -s "$out/pid-ise.json" ] || "$q" sco pid --situations S1,S2 --criterion ise --quiet --out "$out/pid-ise.json" >/dev/null
[ -s "$out/pid-thermo.json" ] || "$q" sco pid --situations S1,S2 --criterion "$thermo" --quiet \
  --out "$out/pid-thermo.json" >/dev/null

kbs() {
  case $1 in
    A) echo "$out/kb1-time.json,$out/kb2-time.json" ;;
    B) echo "$out/kb1-cover.json,$out/kb2-cover.json" ;;
    C) echo "$out/kb1-state.json,$out/kb2-state.json" ;;
    *) echo "$out/kb1-full.json,$out/kb2-full.json" ;;
  esac
}
for d in A B C D E F; do
  qfi="qfi:$(kbs $d)@$out/qfi-$d.json"
  pid="pid:$out/pid-ise.json"
  [ "$d" = F ] && pid="pid:$out/pid-thermo.json"
  for ref in "mean-gains:$qfi" "$pid"; do
    tag=$([ "$ref" = "$pid" ] && echo pid || echo mean)
    "$q" report --situations S1,S2,S3,S4 --seeds "$seeds" --seed "$first" --controllers "$qfi" --reference "$ref" --json \
        >"$out/report-$d-$tag-$first.json"
  done
done

# The compact table: per design and situation, QFI against both baselines.
python3 - "$out" "$first" <<'EOF'
import json, sys
out, first = sys.argv[1], sys.argv[2]
def pct(x): return f"{100 * x:.1f}"
def fmt(p): return "p < 0.001" if p < 0.001 else f"p = {p:.3f}"
def verdict(c):
    f = c["failures"]
    s = f"{f['verdict'].replace('_', ' ')} ({fmt(f['p'])})"
    i = c.get("ise")
    s += "; " + (f"{i['verdict'].replace('_', ' ')} ({fmt(i['p'])})" if i else "—")
    return s
print("| design | situation | QFI failures [95 % CI] | QFI ISE [95 % CI] | no rule fired (FC1, FC2) | saturated | kp sd / mean | PID at its mean gains: failures, ISE | vs it (failures; ISE) | GA-PID S1+S2: failures, ISE | vs it (failures; ISE) |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for d in "ABCDEF":
    mean = json.load(open(f"{out}/report-{d}-mean-{first}.json"))["rows"]
    pid = json.load(open(f"{out}/report-{d}-pid-{first}.json"))["rows"]
    for s in ["S1", "S2", "S3", "S4"]:
        q = next(r for r in mean if r["situation"] == s and "reference" in r)
        m = next(r for r in mean if r["situation"] == s and "reference" not in r)
        p = next(r for r in pid if r["situation"] == s and "reference" not in r)
        qp = next(r for r in pid if r["situation"] == s and "reference" in r)
        ise = lambda r: "—" if r["ise_mean"] is None else f"{r['ise_mean']:.5f}"
        ci = lambda r: "" if r["ise_ci95"][0] is None else f" [{r['ise_ci95'][0]:.5f}, {r['ise_ci95'][1]:.5f}]"
        cv = q["gain_sd_mean"]["kp"] / q["gain_mean"]["kp"]
        nr = ", ".join(pct(x) for x in q["no_rule_fraction_mean"])
        print(f"| {d} | {s} | {q['failures']}/{q['seeds']} [{pct(q['failure_ci95'][0])}, {pct(q['failure_ci95'][1])}] % "
              f"| {ise(q)}{ci(q)} | {nr} % | {pct(q['saturation_fraction_mean'])} % | {pct(cv)} % "
              f"| {m['failures']}/{m['seeds']}, {ise(m)} | {verdict(q['reference'])} "
              f"| {p['failures']}/{p['seeds']}, {ise(p)} | {verdict(qp['reference'])} |")
EOF
