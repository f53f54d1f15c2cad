#!/usr/bin/env bash
# The serial link's speed over a pseudo-terminal, emulator and host in one go:
#  1. host-side work per cycle (decode, inference or QFI, encode) and with the port write, p50
#     and p99 over a 10,000-cycle session (`qfi robot --fast`: no pacing);
#  2. with the emulator's UART giving every frame its wire time at 115200 baud (`--wire`), the
#     achieved cycle period against the wire time of the bytes exchanged (bytes × 10 / baud).
#
#   benches/link.sh [CYCLES]     (default 2000 for the wire-timed runs)
set -euo pipefail
cd "$(dirname "$0")/.."
cycles=${1:-2000}
cargo build --release --quiet
bin=target/release/qfi
# Robot and host on their own cores when taskset is there (less preemption of the host).
if command -v taskset >/dev/null && [ "$(nproc)" -ge 2 ]; then pin_robot="taskset -c 0"; pin_host="taskset -c 1"; else pin_robot=""; pin_host=""; fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
session() { # robot-args... -- remote-args...
  local r=() h=()
  while [ "$1" != "--" ]; do r+=("$1"); shift; done
  shift
  h=("$@")
  $pin_robot "$bin" robot --pty --sessions 1 --situation S1 "${r[@]}" > "$tmp/robot.out" &
  local pid=$!
  for _ in $(seq 100); do [ -s "$tmp/robot.out" ] && break; sleep 0.02; done
  $pin_host "$bin" remote --port "$(head -1 "$tmp/robot.out")" --json --timeout-ms 3000 "${h[@]}"
  wait "$pid"
}
printf '%-10s %-12s %8s %10s %10s %10s %10s %12s %12s %7s\n' controller mode cycles work_p50 work_p99 lat_p50 lat_p99 period_ms wire_ms ratio
for spin in "" --spin "--keep-warm-us 100"; do
for name in fc1 qfi; do
  case $name in
    fc1) spec=fc:kb/cartpole/kb1.json ;;
    qfi) spec=qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json ;;
  esac
  for mode in fast wire; do
    if [ "$mode" = fast ]; then n=10000; extra=(--fast --reply-timeout-ms 2000); else n=$cycles; extra=(--fast --wire --reply-timeout-ms 2000); fi
    session "${extra[@]}" -- --controller "$spec" --cycles "$n" $spin > "$tmp/host.json"
    python3 - "$tmp/host.json" "$name" "$mode${spin:+ }${spin/--keep-warm-us 100/warm}" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
n = d["cycles"]
period = d["elapsed_s"] * 1000 / n
wire = (d["bytes_in"] + d["bytes_out"]) * 10 / d["baud"] * 1000 / n
print(f'{sys.argv[2]:<10} {sys.argv[3]:<12} {n:>8} {d["work_us_p50"]:>9.1f}µ {d["work_us_p99"]:>9.1f}µ {d["latency_us_p50"]:>9.1f}µ {d["latency_us_p99"]:>9.1f}µ {period:>12.3f} {wire:>12.3f} {period / wire:>7.3f}')
PY
  done
done
done
echo
echo "The same work with no port at all, after the same idle gap (examples/idle_work.rs; warm: sleep, then the"
echo "last 1 ms spent repeating the work on a shadow controller every 100 µs): p50 p99 max (µs)"
cargo build --release --quiet --example idle_work
for c in fc qfi; do
  for mode in sleep spin warm; do
    echo "  $c, after 11 ms of $mode: $($pin_host target/release/examples/idle_work 11 2000 $mode $c);  back to back: $($pin_host target/release/examples/idle_work 0 2000 $mode $c)"
  done
done
echo "targets: work p99 <= 20 µs; with --wire, period / wire time <= 1.2 (fast rows: a pty has no baud rate, the ratio is only the kernel's speed)"
