#!/usr/bin/env bash
# What sharding costs, in one go, on one thread (RAYON_NUM_THREADS=1):
#  1. the map's per-run cost against the report's on the same runs (S3 under FC1: a 1 x 1 map
#     at S3's own delay and noise, and `report --situations S3`, both over SEEDS seeds);
#  2. the work of N shares (the sum of their times) against the unsharded report, and the
#     merge's time;
#  3. the merge of a 10^4-cell map (100 x 100, one seed a cell, four shares).
#
#   benches/shard.sh [SEEDS] [N] [REPS]        (defaults 2000, 10 and 3)
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-2000}
n=${2:-10}
cargo build --release --quiet
qfi=$PWD/target/release/qfi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export RAYON_NUM_THREADS=1
now() { date +%s.%N; }
secs() { python3 -c "print(f'{$2 - $1:.3f}')"; }

report=(report --situations S3 --controllers fc:kb/cartpole/kb1.json --seeds "$seeds")
map=(map --situation S3 --controller fc:kb/cartpole/kb1.json --x delay=0.03:0.03:0.01 --y sensor_noise=0.015:0.015:0.01 --seeds "$seeds" --quiet)

t0=$(now); "$qfi" "${report[@]}" >"$tmp/report.md" 2>/dev/null; t1=$(now)
"$qfi" "${map[@]}" >"$tmp/map.md"; t2=$(now)
r=$(secs "$t0" "$t1"); m=$(secs "$t1" "$t2")
echo "1. $seeds runs: report $r s ($(python3 -c "print(f'{1e6*$r/$seeds:.0f}')") µs/run), map $m s ($(python3 -c "print(f'{1e6*$m/$seeds:.0f}')") µs/run): map/report = $(python3 -c "print(f'{$m/$r:.3f}')")"

# Unsharded and sharded runs alternate, REPS times, so that the machine's drift (1-2 % here
# between identical runs minutes apart) falls on both; the median ratio is printed.
reps=${3:-3}
ratios=()
for rep in $(seq 1 "$reps"); do
  a=$(now); "$qfi" "${report[@]}" >"$tmp/report.md" 2>/dev/null; b=$(now)
  whole=$(secs "$a" "$b")
  total=0
  for k in $(seq 0 $((n - 1))); do
    a=$(now); "$qfi" "${report[@]}" --shard "$k/$n" --out "$tmp/part-$k.json" 2>/dev/null; b=$(now)
    total=$(python3 -c "print($total + $b - $a)")
  done
  ratios+=("$(python3 -c "print($total / $whole)")")
  echo "   rep $rep: unsharded $whole s, $n shares $(python3 -c "print(f'{$total:.3f}')") s in all"
done
a=$(now); "$qfi" report merge "$tmp"/part-*.json >"$tmp/merged.md"; b=$(now)
cmp -s "$tmp/report.md" "$tmp/merged.md" || { echo "merged output differs" >&2; exit 1; }
merge=$(secs "$a" "$b")
median=$(python3 -c "import statistics; print(statistics.median([$(IFS=,; echo "${ratios[*]}")]))")
a=$(now); "$qfi" "${report[@]}" --shard "0/$seeds" --out "$tmp/one.json" 2>/dev/null; b=$(now)
one=$(secs "$a" "$b")
echo "2. $n shares against the unsharded report, median of $reps: $(python3 -c "print(f'{100*($median-1):+.1f}')") % of the work; the fixed cost of one share (a share of one run: process start, loading, its part file) $one s; merge $merge s ($(python3 -c "print(f'{100*$merge/$r:.1f}')") % of the work); output identical"

big=(map --situation S3 --controller pid:kb/cartpole/pid-s1.json --x delay=0:0.495:0.005 --y sensor_noise=0:0.0099:0.0001 --seeds 1 --quiet)
for k in 0 1 2 3; do "$qfi" "${big[@]}" --shard "$k/4" --out "$tmp/big-$k.json" 2>/dev/null; done
a=$(now); "$qfi" map merge "$tmp"/big-*.json --json >"$tmp/big.json"; b=$(now)
cells=$(python3 -c "import json; print(len(json.load(open('$tmp/big.json'))['cells']))")
echo "3. merge of a $cells-cell map (4 parts): $(secs "$a" "$b") s"
