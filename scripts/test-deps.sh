#!/usr/bin/env bash
# Installs every peer the full test suite uses, on Debian, as root. Without them the suite still
# passes: each test that needs a missing peer is reported as ignored, with the reason (with `CI`
# set it fails instead). Run once, then the README's test command:
#
#   sudo scripts/test-deps.sh [--download-only] [VENV]
#
# VENV is where pyfuzzylite goes (default /opt/qfi-peers, where the tests look unless
# $QFI_PEERS names another). --download-only fetches the packages and installs nothing (CI
# does that while the peer-less run goes on).
#
# What each peer is for:
# - fuzzylite: the reference engine. Its `fuzzylite` command is the oracle of the differential
#   tests, and its 18 example engines with expected outputs (.fld, under
#   /usr/share/doc/fuzzylite/examples) are the conformance cases.
# - pyfuzzylite (PyPI, in a virtual environment): its wheel carries fuzzylite 8's example
#   engines with their .fld outputs, among them the Tsukamoto case with the inverses fuzzylite 7
#   fixed. Both fuzzylites are GPL: their files are read where they are installed and never
#   copied into the repository.
# - GNU Octave and its fuzzy-logic-toolkit: reads the .fis files qfi writes (tests/peers/octave.rs).
# - slurm-wlm and munge: a one-node Slurm cluster runs a sharded report (tests/peers/slurm.rs).
# - FMPy (PyPI, in a virtual environment of its own, VENV/fmpy: it needs NumPy 2, pyfuzzylite
#   NumPy 1): the independent FMI implementation that validates and runs the FMUs qfi writes
#   and builds, and whose FMI headers the FMUs' C is compiled against (tests/peers/fmi.rs).
# - python-control (PyPI `control`, in a virtual environment of its own, VENV/control): the
#   control engineer's peer. Its exact zero-order-hold discretisation of a linear plant file
#   (`c2d`) closes the loop with the PID as qfi documents it, for every option of the PID core
#   (tests/peers/control.rs).
# - fonts-dejavu-core: the TrueType font that plot text is drawn with. gcc and libc6-dev build
#   the reference C firmware and the generated C. procps: `kill`. python3: the import-cycle check.
set -euo pipefail
download_only=false
if [ "${1:-}" = --download-only ]; then
  download_only=true
  shift
fi
venv=${1:-${QFI_PEERS:-/opt/qfi-peers}}
export DEBIAN_FRONTEND=noninteractive
base=(fuzzylite fonts-dejavu-core procps gcc libc6-dev python3 python3-venv)
# Without the recommended packages (a GUI, docs) Octave takes about two minutes.
lean=(octave octave-fuzzy-logic-toolkit slurm-wlm munge)
pyfuzzylite='pyfuzzylite==8.0.6'
fmpy='fmpy==0.3.32'
control='control==0.10.2'
wheels=/var/cache/qfi-peers/wheels

apt-get update -qq
if $download_only; then
  apt-get install -y -qq --download-only "${base[@]}" >/dev/null
  apt-get install -y -qq --download-only --no-install-recommends "${lean[@]}" >/dev/null
  mkdir -p "$wheels"
  python3 -m pip download -q --disable-pip-version-check -d "$wheels" "$pyfuzzylite" || true
  python3 -m pip download -q --disable-pip-version-check -d "$wheels/fmpy" "$fmpy" || true
  python3 -m pip download -q --disable-pip-version-check -d "$wheels/control" "$control" || true
  exit 0
fi
apt-get install -y -qq "${base[@]}" >/dev/null
apt-get install -y -qq --no-install-recommends "${lean[@]}" >/dev/null
# A virtual environment DIR with the package SPEC from the wheels fetched for it (WHEELS, when
# there), then CHECK run by its Python.
python_peer() {
  local dir=$1 spec=$2 from=$3 check=$4 links=()
  if [ ! -x "$dir/bin/python" ]; then
    python3 -m venv "$dir"
  fi
  if [ -d "$from" ]; then links=(--find-links "$from"); fi
  "$dir/bin/pip" install -q --disable-pip-version-check "${links[@]}" "$spec"
  "$dir/bin/python" -c "$check"
}
python_peer "$venv" "$pyfuzzylite" "$wheels" 'import fuzzylite, pathlib; p = pathlib.Path(fuzzylite.__file__).parent / "examples"; n = len(list(p.rglob("*.fld"))); assert n > 0, p; print(f"pyfuzzylite {fuzzylite.__version__}: {n} examples with .fld under {p}")'
python_peer "$venv/fmpy" "$fmpy" "$wheels/fmpy" 'import fmpy, pathlib; h = pathlib.Path(fmpy.__file__).parent / "c-code" / "fmi2Functions.h"; assert h.is_file(), h; print(f"FMPy {fmpy.__version__}: FMI headers in {h.parent}")'
python_peer "$venv/control" "$control" "$wheels/control" 'import control, scipy; print(f"python-control {control.__version__} (SciPy {scipy.__version__})")'
