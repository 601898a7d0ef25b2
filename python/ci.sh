#!/usr/bin/env bash
# The Python package's CI: a fresh venv under target/, `pip install ./python` (which builds
# the extension with maturin, release profile) with every test requirement (pytest,
# Gymnasium, Stable-Baselines3, onnxruntime, Ray Tune and RLlib with torch: one venv, so
# torch is installed once), then pytest on python/tests, the Ray tests included (they start a
# local Ray cluster on 127.0.0.1 and always stop it).
#   NAVRL_CI_RAY=0 bash python/ci.sh   # without Ray/RLlib: their tests skip
#   bash python/ci_ray.sh              # only the Ray/RLlib tests, reusing this venv
# Run from anywhere. .ci/run calls it after the Rust checks, with $NAVRL_BIN set.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${NAVRL_CI_VENV:-$ROOT/target/ci-venv}"
PYTHON="${PYTHON:-python3}"
REQS=(-r python/requirements-test.txt -r python/requirements-onnx.txt)
if [ "${NAVRL_CI_RAY:-1}" != "0" ]; then REQS+=(-r python/requirements-rllib.txt); fi
cd "$ROOT"
start=$(date +%s)
if [ "${NAVRL_CI_REUSE_VENV:-0}" != "1" ] || [ ! -x "$VENV/bin/python" ]; then
  rm -rf "$VENV"
  "$PYTHON" -m venv "$VENV"
  "$VENV/bin/python" -m pip install --quiet --upgrade pip
  "$VENV/bin/python" -m pip install --quiet ./python "${REQS[@]}"
  echo "python/ci.sh: installed in $(( $(date +%s) - start )) s"
fi
[ -n "${NAVRL_BIN:-}" ] || { [ -x target/debug/navrl ] || cargo build -p navrl; export NAVRL_BIN="$ROOT/target/debug/navrl"; }
# From outside python/, so the installed package (not the source folder) is imported.
cd "$ROOT/target"
if [ "$#" -eq 0 ]; then set -- "$ROOT/python/tests"; fi
"$VENV/bin/python" -m pytest "$@" -q -rs -p no:cacheprovider
echo "python/ci.sh: done in $(( $(date +%s) - start )) s"
