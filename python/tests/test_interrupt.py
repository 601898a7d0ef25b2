"""Ctrl-C during navrl.train: KeyboardInterrupt with a kept, resumable checkpoint."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

SCRIPT = r"""
import signal, sys, navrl
# Ctrl-C as at a terminal, even when this test runs where SIGINT is inherited as ignored (a
# background job of a non-interactive shell): Python then installs no KeyboardInterrupt.
signal.signal(signal.SIGINT, signal.default_int_handler)
cfg = {
    "environment": {"map": "report-map3", "commands": "grid"},
    "goals": [{"formula": "<!red*; red; !yellow*; yellow; !blue*; blue>end"}],
    "training": {"episodes": 10000000, "max_steps": 200, "eval_every": 0},
}
print("ready", flush=True)
try:
    navrl.train(cfg, out=sys.argv[1])
except KeyboardInterrupt as e:
    print("interrupted:", e, flush=True)
    sys.exit(7)
"""


def test_ctrl_c_keeps_a_checkpoint(tmp_path):
    out = tmp_path / "run"
    p = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert p.stdout.readline().strip() == "ready"
    deadline = time.time() + 60
    while not (out / "config.toml").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 7, (stdout, stderr)
    assert "checkpoint is kept in" in stdout
    assert (out / "checkpoint").is_dir() and any((out / "checkpoint").iterdir())
    # The checkpoint loads.
    import navrl

    assert navrl.load(out).trained_episodes > 0
