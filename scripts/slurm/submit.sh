#!/usr/bin/env bash
# Runs a qfi report or robustness map on a Slurm cluster as N shares and merges them.
#
#   scripts/slurm/submit.sh --out DIR --shards N [--partition P] [--qfi PATH] [--wait] -- report|map ARGS…
#
# Submits an array job (sbatch --array=0-(N-1), one share per task: qfi-array.sh) and a merge
# job that runs when every task has succeeded (--dependency=afterok): it writes DIR/report.md
# and DIR/report.json (DIR/map.md, DIR/map.json and the heat maps DIR/map.png for a map),
# exactly what `qfi report ARGS…` prints unsharded (and --json). Prints the
# two job ids. With --wait it returns when the merge has run, with its exit status. Jobs run in
# the current directory, so relative paths in ARGS (kb/…) are read from here. A failed task can
# be resubmitted alone (sbatch --array=K …); its part is replaced.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="" shards="" partition="" qfi="$(command -v qfi || true)" wait=""
usage() { echo "usage: $0 --out DIR --shards N [--partition P] [--qfi PATH] [--wait] -- report|map ARGS…" >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="${2:?}"; shift 2 ;;
    --shards) shards="${2:?}"; shift 2 ;;
    --partition) partition="${2:?}"; shift 2 ;;
    --qfi) qfi="${2:?}"; shift 2 ;;
    --wait) wait=1; shift ;;
    --) shift; break ;;
    *) usage ;;
  esac
done
[ -n "$out" ] && [ -n "$qfi" ] && [ $# -ge 1 ] || usage
case "$shards" in ''|*[!0-9]*|0) echo "$0: --shards: expected a positive count, found '$shards'" >&2; exit 2 ;; esac
command="$1"
case "$command" in report|map) ;; *) echo "$0: expected report or map, found '$command'" >&2; exit 2 ;; esac
qfi="$(cd "$(dirname "$qfi")" && pwd)/$(basename "$qfi")"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
rm -f "$out"/part-*.json
part=(); [ -n "$partition" ] && part=(--partition="$partition")
array=$(QFI="$qfi" QFI_OUT="$out" QFI_SHARDS="$shards" sbatch --parsable "${part[@]}" \
  --array="0-$((shards - 1))" --job-name="qfi-$command" --output="$out/slurm-%A_%a.out" \
  --export=ALL "$here/qfi-array.sh" "$@")
array="${array%%;*}"
q() { printf '%q' "$1"; }
plot=""; [ "$command" = map ] && plot="--plot $(q "$out/map.png")"
merge="$(q "$qfi") $command merge $(q "$out")/part-*.json --out $(q "$out/$command.md") $plot && $(q "$qfi") $command merge $(q "$out")/part-*.json --json --out $(q "$out/$command.json")"
flags=(--parsable "${part[@]}" --dependency="afterok:$array" --kill-on-invalid-dep=yes --job-name="qfi-$command-merge" --output="$out/slurm-merge-%j.out")
[ -n "$wait" ] && flags+=(--wait)
echo "array job $array: $shards shares of qfi $* into $out"
set +e
merged=$(sbatch "${flags[@]}" --wrap "$merge")
status=$?
set -e
echo "merge job ${merged%%;*}: $out/$command.md, $out/$command.json"
exit $status
