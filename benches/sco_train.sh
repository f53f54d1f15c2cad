#!/usr/bin/env bash
# Issue #18's `sco train` row: the SCO chain (GA1, rating, GA2, GA3, BP) on a teaching signal of
# about 10^6 rows. The signal is KB2's (README's recipe: `qfi sco teach` on S2, state-coded,
# nine initial states), its sample rows repeated until there are at least ROWS of them; the
# wall time of `qfi sco train` on it is printed, with the KB's digest, so two builds can be
# compared on the same work.
#
#   benches/sco_train.sh [ROWS] [QFI]     (default 1000000, target/release/qfi)
set -euo pipefail
cd "$(dirname "$0")/.."
rows=${1:-1000000}
qfi=${2:-target/release/qfi}
if [ "$qfi" = target/release/qfi ]; then cargo build --release --quiet; fi
dir=target/sco-train-bench
mkdir -p "$dir"
if [ ! -s "$dir/ts2.csv" ]; then
  "$qfi" sco teach --situation S2 --criterion iae+iae_dtheta --coding state \
    --variants init.theta0_deg=5,10,15 --variants init.dtheta0=-0.5,0.1,0.5 \
    --start-from kb/cartpole/pid-s2.json --out "$dir/ts2.csv"
fi
# The header (provenance lines and the column names), then the samples repeated.
awk -v want="$rows" '
  /^#/ || !header { print; if (!/^#/) header = 1; next }
  { row[n++] = $0 }
  END { for (k = 0; k < want; k++) print row[k % n] }
' "$dir/ts2.csv" > "$dir/ts-big.csv.tmp"
mv "$dir/ts-big.csv.tmp" "$dir/ts-big.csv"
echo "teaching signal: $(( $(grep -vc "^#" "$dir/ts2.csv") - 1 )) rows, repeated to $rows"
start=$(date +%s.%N)
"$qfi" sco train --ts "$dir/ts-big.csv" --out "$dir/kb.json"
end=$(date +%s.%N)
awk -v s="$start" -v e="$end" 'BEGIN { printf "sco train: %.1f s\n", e - s }'
echo "KB md5: $(md5sum < "$dir/kb.json" | cut -d' ' -f1)"
