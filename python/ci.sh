#!/usr/bin/env bash
# The Python package's CI: a fresh venv under target/, `pip install ./python` (which builds
# the extension with maturin, release profile) with the test and ONNX requirements, then pytest.
# The Ray and RLlib tests need their own pins (RLlib pins gymnasium): python/ci_ray.sh runs them.
# Run from anywhere: bash python/ci.sh. .ci/run calls it after the Rust checks.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${NAVRL_CI_VENV:-$ROOT/target/ci-venv}"
PYTHON="${PYTHON:-python3}"
cd "$ROOT"
start=$(date +%s)
rm -rf "$VENV"
"$PYTHON" -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet --upgrade pip
"$VENV/bin/python" -m pip install --quiet ./python -r python/requirements-test.txt \
  -r python/requirements-onnx.txt
echo "python/ci.sh: installed in $(( $(date +%s) - start )) s"
# From outside python/, so the installed package (not the source folder) is imported.
cd "$ROOT/target"
"$VENV/bin/python" -m pytest "$ROOT/python/tests" -q -rs -p no:cacheprovider \
  --ignore "$ROOT/python/tests/test_sweep_ray.py" --ignore "$ROOT/python/tests/test_rllib.py"
echo "python/ci.sh: done in $(( $(date +%s) - start )) s"
