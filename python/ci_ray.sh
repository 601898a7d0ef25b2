#!/usr/bin/env bash
# Only the Ray tests (navrl sweep / navrl experiment --backend ray on a local Ray cluster on
# 127.0.0.1, always stopped) and the RLlib test, in python/ci.sh's venv (made when missing).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
NAVRL_CI_REUSE_VENV=1 exec bash "$ROOT/python/ci.sh" \
  "$ROOT/python/tests/test_sweep_ray.py" "$ROOT/python/tests/test_rllib.py"
