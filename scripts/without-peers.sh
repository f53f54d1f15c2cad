#!/usr/bin/env bash
# Runs a command as on a machine without the test suite's peers: in a private mount namespace
# (as root, util-linux's `unshare`) whose view hides Debian's fuzzylite examples and its command,
# pyfuzzylite's virtual environment, Octave and Slurm, whatever this machine has installed.
# Nothing outside the namespace changes.
#
#   scripts/without-peers.sh COMMAND [ARG…]      e.g. scripts/without-peers.sh cargo test --release
set -euo pipefail
[ $# -gt 0 ] || { echo "usage: scripts/without-peers.sh COMMAND [ARG…]" >&2; exit 2; }
exec unshare --mount --propagation private bash -s "$@" <<'EOF'
set -euo pipefail
# Folders: an empty tmpfs over each.
for d in /usr/share/doc/fuzzylite "${QFI_PEERS:-/opt/qfi-peers}" /usr/share/octave /usr/lib/x86_64-linux-gnu/octave; do
  if [ -d "$d" ]; then mount -t tmpfs -o ro,size=1m none "$d"; fi
done
# Programs: /dev/null over each (not a regular file, and not executable); a symbolic link is
# followed to its file, once.
hidden=" "
for p in fuzzylite octave octave-cli sbatch slurmctld slurmd munged; do
  for d in /usr/bin /usr/sbin /usr/local/bin; do
    [ -f "$d/$p" ] || continue
    f=$(readlink -f "$d/$p")
    case "$hidden" in *" $f "*) continue ;; esac
    mount --bind /dev/null "$f"
    hidden="$hidden$f "
  done
done
exec "$@"
EOF
