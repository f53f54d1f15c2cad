#!/usr/bin/env bash
# Times fuzzylite and qfi on the same engines and the same data, in one go, and prints the
# ratio per engine: `fuzzylite benchmark E.fll DATA.fld RUNS` against
# `qfi kb bench E.fll --input DATA.fld --runs RUNS` (evaluation only, no parsing or printing,
# in both). The last columns time the C module `qfi kb export-c` writes for the engine (what
# runs on a board: the same operations, memberships computed at each sample point rather than
# tabulated; gcc -O2) on the same rows with benches/c/kb_eval_bench.c.
#
#   benches/vs_fuzzylite.sh [RUNS]        (default 10; needs `apt-get install fuzzylite gcc`)
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-10}
examples=/usr/share/doc/fuzzylite/examples
command -v fuzzylite >/dev/null || { echo "fuzzylite not found: apt-get install fuzzylite" >&2; exit 2; }
cargo build --release --quiet --bin qfi --example grid_kb
qfi=target/release/qfi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# The 729-rule grid KB and 10,000 random inputs (seed 1): the engine and rows of the criterion
# bench, written as files by the project's own generator.
target/release/examples/grid_kb 9 10000 1 "$tmp" >/dev/null
# With fuzzylite's outputs beside the inputs, as the examples' data are (its benchmark then
# checks them, and prints the columns read below).
fuzzylite -i "$tmp/grid729.fll" -if fll -o "$tmp/grid729.fld" -of fld -d "$tmp/grid729-inputs.fld" -decimals 9

cases=(
  "grid729 $tmp/grid729.fll $tmp/grid729.fld"
  "SimpleDimmer $examples/mamdani/SimpleDimmer.fll $examples/mamdani/SimpleDimmer.fld"
  "mamdani_tip_calculator $examples/mamdani/octave/mamdani_tip_calculator.fll $examples/mamdani/octave/mamdani_tip_calculator.fld"
  "tipper(hybrid) $examples/hybrid/tipper.fll $examples/hybrid/tipper.fld"
  "investment_portfolio $examples/mamdani/octave/investment_portfolio.fll $examples/mamdani/octave/investment_portfolio.fld"
  "Laundry $examples/mamdani/Laundry.fll $examples/mamdani/Laundry.fld"
)

printf '%-24s %14s %14s %10s %12s %12s\n' engine fuzzylite_ns qfi_ns ratio c_ns fuzzylite/c
for c in "${cases[@]}"; do
  read -r name fll fld <<<"$c"
  # fuzzylite prints a header and a row of tab-separated fields; mean(t) is per run.
  fl=$(fuzzylite benchmark "$fll" "$fld" "$runs" | awk -F'\t' '
    NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
    { printf "%.1f", $col["mean(t)"] / $col["evaluations"] }')
  q=$("$qfi" kb bench "$fll" --input "$fld" --runs "$runs" --json |
    python3 -c 'import json, sys; print("%.1f" % json.load(sys.stdin)["ns_per_eval"])')
  ratio=$(python3 -c "print('%.1f' % ($fl / $q))")
  # The C module: named after the engine, its inputs the first columns of the data.
  "$qfi" kb export-c "$fll" --out "$tmp/c" >"$tmp/export.txt"
  header=$(sed -E 's/.*-> (.*)\.h, .*/\1.h/' "$tmp/export.txt")
  kb=$(basename "$header" .h)
  n_in=$(awk -v k="${kb}_INPUTS" '$1 == "#define" && $2 == k { print $3 }' "$header")
  awk -v n="$n_in" 'NR > 1 && $1 !~ /^#/ { for (i = 1; i <= n; i++) printf "%s%s", $i, (i < n ? " " : "\n") }' "$fld" >"$tmp/rows.txt"
  cc -std=c99 -O2 -o "$tmp/c-$kb" -I"$tmp/c" "-DKB_HEADER=\"$kb.h\"" "-DKB_INPUTS=${kb}_INPUTS" \
    "-DKB_OUTPUTS=${kb}_OUTPUTS" "-DKB_EVAL=${kb}_eval" benches/c/kb_eval_bench.c "$tmp/c/$kb.c" -lm
  c=$("$tmp/c-$kb" "$tmp/rows.txt" "$runs" | sed -E 's/^C +: ([0-9.]+) ns.*/\1/')
  c_ratio=$(python3 -c "print('%.1f' % ($fl / $c))")
  printf '%-24s %14s %14s %9sx %12s %11sx\n' "$name" "$fl" "$q" "$ratio" "$c" "$c_ratio"
done
