#!/usr/bin/env bash
# Set up mobman in a virtual environment of this repository and run it (the README's Quick start):
#
#   bash tools/setup.sh reproduce   mobman and its runtime dependencies, then mobman reproduce --out results/
#   bash tools/setup.sh test        also the dev extra (tests, lint, MuJoCo, pybind11) and the compiled
#                                   kernels (when a C++ compiler and Python's headers exist), then python -m pytest
#                                   (on every core, then the real-time tests alone)
#
# Further arguments go to that command (bash tools/setup.sh test tests/test_cli.py -x).
# It uses the active virtual environment, else .venv here (made with $PYTHON, default python3).
# Versions are pinned by constraints.txt; an install is skipped when pyproject.toml and
# constraints.txt have not changed since it was made, so running it again is fast.
# It never asks for root: a missing system package is named, and the rest goes on without it.
set -euo pipefail
cd "$(dirname "$0")/.."

mode=${1:-}
case $mode in
    reproduce | test) shift ;;
    *) echo "usage: bash tools/setup.sh {reproduce|test} [arguments of the command]" >&2; exit 2 ;;
esac
note() { echo "setup: $*" >&2; }
at_least() { "$1" -c "import sys; sys.exit(sys.version_info < (3, $2))"; }  # at_least PYTHON MINOR

# 1. The virtual environment (PEP 668: Debian's own Python refuses pip installs outside one).
venv=${VIRTUAL_ENV:-$PWD/.venv}
if [ ! -x "$venv/bin/python" ]; then
    py=${PYTHON:-python3}
    at_least "$py" 10 || { note "mobman needs Python 3.10+, $py is $("$py" -V 2>&1); set PYTHON"; exit 1; }
    note "making the virtual environment $venv"
    "$py" -m venv "$venv" || { rm -rf "$venv"; note "no venv module: apt-get install python3-venv"; exit 1; }
    echo '*' >"$venv/.gitignore"  # not part of the repository
fi
export VIRTUAL_ENV=$venv PATH=$venv/bin:$PATH
py=$venv/bin/python
[ "$mode" = reproduce ] || at_least "$py" 11 \
    || { note "the dev extra needs Python 3.11+ (mujoco 4): make $venv with one, e.g. PYTHON=python3.11"; exit 1; }

# 2. Python packages: pip install -e ".[EXTRA]" pinned by constraints.txt (its versions need Python 3.11+).
pins=(-c constraints.txt)
at_least "$py" 11 || { pins=(); note "Python 3.10: installing without constraints.txt's pins (they need 3.11+)"; }
install() {  # install NAME PIP_TARGET: skipped if the stamp .venv/.mobman-NAME matches the inputs
    local want
    want=$(cat pyproject.toml constraints.txt | sha256sum)
    [ -x "$venv/bin/mobman" ] && [ "$(cat "$venv/.mobman-$1" 2>/dev/null)" = "$want" ] && return 0
    note "installing $2 into $venv (about a minute the first time) ..."
    "$py" -m pip install --quiet --disable-pip-version-check ${pins[@]+"${pins[@]}"} -e "$2"
    echo "$want" >"$venv/.mobman-$1"
}

if [ "$mode" = reproduce ]; then
    install base .
    exec mobman reproduce --out results/ "$@"
fi

install dev ".[dev]"
cp "$venv/.mobman-dev" "$venv/.mobman-base"  # the dev install contains the base one

# 3. The compiled kernels (docs/native.md): a C++ compiler and Python's C headers; cached, so fast again.
missing=()
[ -n "${CXX:-}" ] || command -v c++ >/dev/null || command -v g++ >/dev/null || command -v clang++ >/dev/null \
    || missing+=(g++)
"$py" -c 'import pathlib, sys, sysconfig; sys.exit(not (pathlib.Path(sysconfig.get_paths()["include"]) / "Python.h").is_file())' \
    || missing+=(python3-dev)
if [ ${#missing[@]} = 0 ]; then
    mobman native build >/dev/null || note "mobman native build failed (above): the native tests will skip (fail with MOBMAN_REQUIRE_NATIVE=1)"
else
    note "no compiled kernels (mobman runs in Python, the native tests are skipped): as root, apt-get install ${missing[*]}"
fi

# 4. The browser tests drive Debian's Chromium (tests/test_animation_browser.py).
[ -x /usr/bin/chromium ] || note "no Chromium (the browser tests are skipped): as root, apt-get install chromium"

# 5. The tests: with arguments, pytest with them; without, the suite on every core (pytest-xdist), then alone the
#    tests marked realtime (processes that must keep real time: other tests beside them would make them late).
if [ $# -gt 0 ]; then
    exec python -m pytest "$@"
fi
python -m pytest -n auto -m "not slow and not realtime"
exec python -m pytest -m "realtime and not slow"
