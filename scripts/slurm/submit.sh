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
# Every argument is checked before anything is made, removed or submitted.
fail() { echo "$0: $*" >&2; exit 2; }
[ -n "$out" ] && [ $# -ge 1 ] || usage
[ -n "$qfi" ] || fail "--qfi: no qfi on PATH; give the binary's path"
# A count in decimal (010 is ten, as qfi reads it, not octal eight), 1 to qfi's 1,000,000.
case "$shards" in
  ''|*[!0-9]*) fail "--shards: expected a whole number of shares 1..=1000000, found '$shards'" ;;
esac
shards="${shards#"${shards%%[!0]*}"}"
{ [ -n "$shards" ] && [ "${#shards}" -le 7 ] && [ "$shards" -le 1000000 ]; } \
  || fail "--shards: expected a whole number of shares 1..=1000000, found '${shards:-0}'"
command="$1"
case "$command" in report|map) ;; *) fail "expected report or map, found '$command'" ;; esac
[ -f "$qfi" ] && [ -x "$qfi" ] || fail "--qfi: $qfi is not an executable file"
qfi_dir="$(cd "$(dirname "$qfi")" && pwd)" || fail "--qfi: cannot resolve $qfi"
qfi="$qfi_dir/$(basename "$qfi")"
command -v sbatch >/dev/null || fail "sbatch: not found (is this a Slurm login node?)"
[ ! -e "$out" ] || [ -d "$out" ] || fail "--out: $out exists and is not a directory"
mkdir -p "$out" || fail "--out: cannot make $out"
out="$(cd "$out" && pwd)"
[ -w "$out" ] || fail "--out: $out is not writable"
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
