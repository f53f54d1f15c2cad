#!/usr/bin/env bash
# Benchmarks 2 and 3 of the paper (§5 K–L) on the inverted-pendulum robot, against the robot
# emulator over a pseudo-terminal. Writes everything to target/robot-benchmarks/ and prints the
# ISE tables (Markdown) that the README shows.
#
#   scripts/robot-benchmarks.sh [SEEDS]        (default 200 seeds per table cell)
#
# The "real robot" is the emulator with parameters the design model does not know (a heavier,
# taller body, more bearing friction: ROBOT_SET below); "math modelling" means design on the
# nominal model (R1 as shipped). Nothing is fitted on R2 or R3: every design step uses R1.
#
# Benchmark 2 — six KBs (the paper's table):
#   FC1  TS from the model (sco teach)            → SCO chain (sco train)
#   FC2  TS from the robot (remote --optimize teach, from the GA-PID) → SCO chain
#   FC3  TS from the model  → structure only (GA1 + rule rating), consequents by remote GA2
#   FC4  TS from the robot  → structure only, consequents by remote GA2
#   FC5  FC1, then remote GA2 on the robot                (model + remote)
#   FC6  FC4, then GA2 against the model (emulator without the mismatch)  (remote + model)
# compared in R1 (typical, 1°) and R2 (unexpected, 5°), on the model and on the robot.
# Benchmark 3 — PID, FC1, FC4 and QFI over FC1 and FC4 with the spatial, temporal and
# space-time correlations, each QFI's scaling factors optimised remotely (qfi-scale, on R1);
# compared in R1 (delay 0.015 s) and R3 (unpredicted delay 0.035 s).
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-200}
cargo build --release --quiet
q=target/release/qfi
out=target/robot-benchmarks
rm -rf "$out"
mkdir -p "$out"
ROBOT_SET=(--set plant.m_b=1.8 --set plant.l=0.17 --set plant.b=0.02)
GA=(--population 10 --generations 5 --quiet)
REMOTE=(--episodes --reset seed=1 --cycles 2000 --timeout-ms 3000 --json)
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true' EXIT

start_robot() { # name, extra robot args...: starts an emulator, sets $port
  local name=$1
  shift
  "$q" robot --pty --plant wip --situation R1 --fast --reply-timeout-ms 2000 "$@" > "$out/$name.port" &
  pids+=($!)
  for _ in $(seq 100); do [ -s "$out/$name.port" ] && break; sleep 0.02; done
  port=$(head -1 "$out/$name.port")
}

echo "== design on the model (R1)"
"$q" sco pid --plant wip --situation R1 --max-gains 30,3,30 --criterion ise --out "$out/pid.json" --quiet
"$q" sco teach --plant wip --situation R1 --criterion ise --max-gains 30,3,30 --start-from "$out/pid.json" \
  --out "$out/ts-model.csv" --quiet
start_robot robot "${ROBOT_SET[@]}"
robot=$port
start_robot model
model=$port
echo "== the robot (emulator on $robot), the model (emulator on $model)"
"$q" remote --port "$robot" --controller "pid:$out/pid.json" --optimize teach --max-gains 30,3,30 \
  "${REMOTE[@]}" "${GA[@]}" --best "$out/ts-robot.csv" > "$out/teach-robot.json"
"$q" sco train --ts "$out/ts-model.csv" --out "$out/fc1.json" --quiet
"$q" sco train --ts "$out/ts-robot.csv" --out "$out/fc2.json" --quiet
"$q" sco train --ts "$out/ts-model.csv" --out "$out/fc3-structure.json" --stage-generations 25,0,0 --bp-epochs 0 --quiet
"$q" sco train --ts "$out/ts-robot.csv" --out "$out/fc4-structure.json" --stage-generations 25,0,0 --bp-epochs 0 --quiet
remote_kb() { # port, start KB, out KB
  "$q" remote --port "$1" --controller "fc:$2" --optimize kb "${REMOTE[@]}" "${GA[@]}" --best "$3" > "$3.log.json"
}
remote_kb "$robot" "$out/fc3-structure.json" "$out/fc3.json"
remote_kb "$robot" "$out/fc4-structure.json" "$out/fc4.json"
remote_kb "$robot" "$out/fc1.json" "$out/fc5.json"
remote_kb "$model" "$out/fc4.json" "$out/fc6.json"
for corr in spatial temporal spacetime; do
  "$q" remote --port "$robot" --controller "qfi:$out/fc1.json,$out/fc4.json:$corr" --optimize qfi-scale \
    "${REMOTE[@]}" "${GA[@]}" --best "$out/qfi-$corr.json" > "$out/qfi-$corr.log.json"
done

fcs=()
for i in 1 2 3 4 5 6; do fcs+=("fc:$out/fc$i.json"); done
b3=("pid:$out/pid.json" "fc:$out/fc1.json" "fc:$out/fc4.json")
for corr in spatial temporal spacetime; do b3+=("qfi:$out/fc1.json,$out/fc4.json@$out/qfi-$corr.json"); done
# The baseline every QFI claim needs: a fixed PID at each QFI's own time-mean gains, run in the
# same situation with the same seed.
for corr in spatial temporal spacetime; do b3+=("mean-gains:qfi:$out/fc1.json,$out/fc4.json@$out/qfi-$corr.json"); done
"$q" report --plant wip --situations R1,R2 --controllers "${fcs[@]}" --seeds "$seeds" --json > "$out/b2-model.json"
"$q" report --plant wip --situations R1,R2 --controllers "${fcs[@]}" --seeds "$seeds" "${ROBOT_SET[@]}" --json > "$out/b2-robot.json"
"$q" report --plant wip --situations R1,R3 --controllers "${b3[@]}" --seeds "$seeds" --json > "$out/b3-model.json"
"$q" report --plant wip --situations R1,R3 --controllers "${b3[@]}" --seeds "$seeds" "${ROBOT_SET[@]}" --json > "$out/b3-robot.json"
# The control error of one run (the first seed) of each Benchmark-3 controller on the robot (the
# paper's Figs. 17-18): θ, the distance rolled and kp, overlaid.
mkdir -p docs
for s in R1 R3; do
  "$q" report --plant wip --situations "$s" --controllers "${b3[@]:0:6}" --seeds 1 "${ROBOT_SET[@]}" \
    --figure "docs/benchmark3-robot-$s.png" > /dev/null
done
python3 - "$out" "$seeds" <<'PY'
import json, re, sys
out, seeds = sys.argv[1], sys.argv[2]
def label(c):
    c = c.replace(out + "/", "")
    m = re.match(r"(mean-gains:)?qfi:fc1\.json,fc4\.json@qfi-(\w+)\.json", c)
    if m:
        name = {"spatial": "QFI Q-S", "temporal": "QFI Q-T", "spacetime": "QFI Q-ST"}[m.group(2)]
        return f"PID at {name}'s mean gains" if m.group(1) else name + " (FC1+FC4)"
    return {"pid:pid.json": "GA-PID"}.get(c, re.sub(r"fc:fc(\d)\.json", r"FC\1", c))
def cell(r):
    n = int(r["seeds"])
    f = int(r["failures"])
    if f == n:
        return f"fell {f}/{n}"
    lo, hi = r["ise_ci95"]
    s = f'{r["ise_mean"]:.2e}' + ("" if lo is None else f" [{lo:.2e}, {hi:.2e}]")
    return s + (f" (fell {f}/{n})" if f else "")
def table(title, files, situations):
    cols = [(w, s) for w in files for s in situations]
    data = {w: json.load(open(f"{out}/{f}"))["rows"] for w, f in files.items()}
    ctrls = []
    for r in data[next(iter(files))]:
        if r["controller"] not in ctrls:
            ctrls.append(r["controller"])
    print(f"\n{title} — ISE (rad²·s), mean [95 % CI] over the runs that did not fall, {seeds} seeds\n")
    print("| controller | " + " | ".join(f"{s} {w}" for w, s in cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    for c in ctrls:
        cells = []
        for w, s in cols:
            r = next(r for r in data[w] if r["controller"] == c and r["situation"] == s)
            cells.append(cell(r))
        print(f"| {label(c)} | " + " | ".join(cells) + " |")
table("Benchmark 2", {"model": "b2-model.json", "robot": "b2-robot.json"}, ["R1", "R2"])
table("Benchmark 3", {"model": "b3-model.json", "robot": "b3-robot.json"}, ["R1", "R3"])
PY
