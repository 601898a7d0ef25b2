#!/usr/bin/env bash
# CI of the Ray backend of `navrl sweep` and of RLlib on navrl's environments: a venv under
# target/ (kept between runs: Ray and torch are large), `pip install ./python` with
# python/requirements-rllib.txt (NAVRL_CI_RLLIB=0: requirements-ray.txt only, and the RLlib
# test skips), then pytest on test_sweep_ray.py (a local Ray cluster on 127.0.0.1, always
# stopped) and test_rllib.py. Needs the CLI built (target/debug/navrl; built when missing).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${NAVRL_CI_RAY_VENV:-$ROOT/target/ci-venv-ray}"
PYTHON="${PYTHON:-python3}"
REQS="python/requirements-rllib.txt"
if [ "${NAVRL_CI_RLLIB:-1}" = "0" ]; then REQS="python/requirements-ray.txt"; fi
cd "$ROOT"
start=$(date +%s)
[ -x "$VENV/bin/python" ] || "$PYTHON" -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet --upgrade pip
"$VENV/bin/python" -m pip install --quiet ./python -r "$REQS"
echo "python/ci_ray.sh: installed in $(( $(date +%s) - start )) s"
[ -x target/debug/navrl ] || cargo build -p navrl
cd "$ROOT/target"
NAVRL_BIN="${NAVRL_BIN:-$ROOT/target/debug/navrl}" "$VENV/bin/python" -m pytest \
  "$ROOT/python/tests/test_sweep_ray.py" "$ROOT/python/tests/test_rllib.py" -q -rs -p no:cacheprovider
echo "python/ci_ray.sh: done in $(( $(date +%s) - start )) s"
