#!/usr/bin/env bash
# The manipulator's robust design (issue #48) into kb/manipulator/robust/ (or DIR): its whole
# design (per-joint GA-PID, teaching signals, seven KBs, the gate per link) on the nominal
# situation and the first 4 draws of the design family kb/families/manipulator-moderate-design.json
# (role design, seed 4811), the gate held near stage 1's GA-PID (δ ≤ 0.5, qfi's anchor); then
# the report in the paper's two noise situations and on the first 20 draws of the test family
# kb/families/manipulator-moderate.json (seed 4812), 65 seeds each from 100001.
#
#   scripts/robust-arm.sh [DIR [OUT]]     (QFI=path runs that binary instead of building one)
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-kb/manipulator/robust}
out=${2:-target/robust-arm}
if [ -z "${QFI:-}" ]; then cargo build --release --quiet; fi
q=${QFI:-target/release/qfi}
mkdir -p "$dir" "$out"
[ -s "$dir/arm-qfi.json" ] || "$q" sco manipulator --design-family kb/families/manipulator-moderate-design.json \
  --count 4 --anchor-delta-max 0.5 --seed 48 --quiet --out "$dir" >/dev/null
rm -rf "$dir/ts"
robust="qfi:$dir/arm-fc.json@$dir/arm-qfi.json"
controllers=("$robust" "fc:$dir/arm-fc.json" "pid:$dir/arm-pid.json" "mean-gains:$robust"
  "qfi:kb/manipulator/arm-fc.json@kb/manipulator/arm-qfi.json" "fc:kb/manipulator/arm-fc.json" "pid:kb/manipulator/arm-pid.json")
[ -s "$out/noise.json" ] || "$q" report --plant manipulator --situations control-noise,measurement-noise --seeds 65 \
  --seed 100001 --controllers "${controllers[@]}" --reference "pid:$dir/arm-pid.json" --json --quiet >"$out/noise.json"
[ -s "$out/family.json" ] || "$q" report --plant manipulator --family kb/families/manipulator-moderate.json --count 20 \
  --seeds 65 --seed 100001 --controllers "${controllers[@]}" --reference "pid:$dir/arm-pid.json" --json --quiet \
  >"$out/family.json"
python3 - "$out" <<'EOF'
import json, sys
out = sys.argv[1]
def name(label):
    robust = "robust" in label
    kind = "QFC" if label.startswith("qfi:") else "FC" if label.startswith("fc:") else "mean-gains PID of the QFC" if label.startswith("mean-gains:") else "GA-PID"
    return f"{'robust' if robust else 'paper-design'} {kind}"
noise = json.load(open(f"{out}/noise.json"))["rows"]
print("| situation | controller | position error (m) [95 % CI] | against the robust GA-PID |")
print("|---|---|---|---|")
for r in noise:
    lo, hi = r["position_error_m_ci95"]
    c = r.get("reference")
    v = "—" if not c else (c.get("position_error_m") or {}).get("verdict", "—").replace("_", " ")
    print(f"| {r['situation']} | {name(r['controller'])} | {r['position_error_m_mean']:.4f} [{lo:.4f}, {hi:.4f}] | {v} |")
fam = json.load(open(f"{out}/family.json"))
print()
print(f"Test family {fam['family']['name']} (seed {fam['family']['seed']}, {fam['family']['count']} situations × 65 seeds):")
print()
print("| controller | mean position error over the family (m) | situations better / worse than the robust GA-PID (Holm) |")
print("|---|---|---|")
by = {}
for r in fam["rows"]:
    by.setdefault(r["controller"], []).append(r["position_error_m_mean"])
for row in fam["family"]["rows"]:
    errs = by[row["controller"]]
    v = row.get("versus")
    vs = "—" if not v else f"{v['metric']['better_holm']} / {v['metric']['worse_holm']}"
    print(f"| {name(row['controller'])} | {sum(errs) / len(errs):.4f} | {vs} |")
EOF
