#!/usr/bin/env bash
# Times fuzzylite and qfi on the same engines and the same data, in one go, and prints the
# ratio per engine: `fuzzylite benchmark E.fll DATA.fld RUNS` against
# `qfi kb bench E.fll --input DATA.fld --runs RUNS` (evaluation only, no parsing or printing,
# in both).
#
#   benches/vs_fuzzylite.sh [RUNS]        (default 10; needs `apt-get install fuzzylite`)
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-10}
examples=/usr/share/doc/fuzzylite/examples
bench=../shared/bench
command -v fuzzylite >/dev/null || { echo "fuzzylite not found: apt-get install fuzzylite" >&2; exit 2; }
cargo build --release --quiet
qfi=target/release/qfi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# The 729-rule grid KB and 10,000 random inputs, written by the reference scripts.
python3 "$bench/make_grid_kb.py" 9 >"$tmp/grid729.fll"
python3 "$bench/make_inputs.py" 10000 1 >"$tmp/grid729-inputs.fld"

cases=(
  "grid729 $tmp/grid729.fll $tmp/grid729-inputs.fld"
  "SimpleDimmer $examples/mamdani/SimpleDimmer.fll $examples/mamdani/SimpleDimmer.fld"
  "mamdani_tip_calculator $examples/mamdani/octave/mamdani_tip_calculator.fll $examples/mamdani/octave/mamdani_tip_calculator.fld"
  "tipper(hybrid) $examples/hybrid/tipper.fll $examples/hybrid/tipper.fld"
  "investment_portfolio $examples/mamdani/octave/investment_portfolio.fll $examples/mamdani/octave/investment_portfolio.fld"
  "Laundry $examples/mamdani/Laundry.fll $examples/mamdani/Laundry.fld"
)

printf '%-24s %14s %14s %10s\n' engine fuzzylite_ns qfi_ns ratio
for c in "${cases[@]}"; do
  read -r name fll fld <<<"$c"
  # fuzzylite prints a header and a row of tab-separated fields; mean(t) is per run.
  fl=$(fuzzylite benchmark "$fll" "$fld" "$runs" | awk -F'\t' '
    NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
    { printf "%.1f", $col["mean(t)"] / $col["evaluations"] }')
  q=$("$qfi" kb bench "$fll" --input "$fld" --runs "$runs" --json |
    python3 -c 'import json, sys; print("%.1f" % json.load(sys.stdin)["ns_per_eval"])')
  ratio=$(python3 -c "print('%.1f' % ($fl / $q))")
  printf '%-24s %14s %14s %9sx\n' "$name" "$fl" "$q" "$ratio"
done
