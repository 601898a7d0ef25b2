"""onnxruntime inference time of a model written by `navrl export --samples N`, for
comparison with the agent's own `act` (`cargo run --release -p navrl-runner --example
export_bench -- RUN_DIR`).

Usage: python3 bench/onnx_speed.py MODEL.onnx   (needs MODEL.onnx.samples.json beside it)

One thread (intra_op_num_threads=1), CPU provider. Prints the time per `session.run` at
batch 1 (cycling through the recorded observations) and per row at batch N: the best of
five rounds of 0.2 s each, as the Rust examples measure.
"""
import json
import sys
import time

import numpy as np
import onnxruntime as ort


def per_call(f):
    for _ in range(100):
        f()
    best = float("inf")
    for _ in range(5):
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < 0.2:
            f()
            n += 1
        best = min(best, (time.perf_counter() - t0) / n)
    return best


path = sys.argv[1]
samples = json.load(open(path + ".samples.json"))
x = {"features": np.asarray(samples["inputs"]["features"], np.float32)}
if "automata" in samples["inputs"]:
    x["automata"] = np.asarray(samples["inputs"]["automata"], np.int64)
opts = ort.SessionOptions()
opts.intra_op_num_threads = 1
opts.inter_op_num_threads = 1
sess = ort.InferenceSession(path, opts, providers=["CPUExecutionProvider"])
rows = [{k: v[r:r + 1] for k, v in x.items()} for r in range(len(x["features"]))]
i = 0


def one():
    global i
    sess.run(["action"], rows[i % len(rows)])
    i += 1


n = len(rows)
print(f"onnxruntime {ort.__version__}, {path}")
print(f"batch 1:  {per_call(one) * 1e6:.2f} µs per call")
print(f"batch {n}: {per_call(lambda: sess.run(['action'], x)) / n * 1e6:.2f} µs per row")
