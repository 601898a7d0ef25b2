"""ONNX parity: `navrl export --onnx FILE --samples N` run in onnxruntime.

Trains tiny runs with the `navrl` binary (PPO on Sapientino's grid and unicycle, Double DQN
with one and two goals, some trained until they solve the task, PPO with box actions and TD3
on the navigation world; every network variant at least once), exports each with recorded
samples, and checks that onnxruntime's outputs equal the agent's own: floats to 1e-5,
discrete actions exactly.

The binary is $NAVRL_BIN, by default target/release/navrl of this checkout (build it with
`cargo build --release`); the tests are skipped, saying so, when it is missing.
"""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

ort = pytest.importorskip("onnxruntime", reason="onnxruntime is not installed (pip install -r python/requirements-onnx.txt)")

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = pathlib.Path(os.environ.get("NAVRL_BIN", ROOT / "target" / "release" / "navrl"))

pytestmark = pytest.mark.skipif(
    not BIN.is_file(),
    reason=f"the navrl binary {BIN} is missing: run `cargo build --release` or set NAVRL_BIN",
)

SAPIENTINO = """
[environment]
map = "report-map1"
commands = "{commands}"

[[goals]]
formula = "<!red*; red>end"
reward = 1.0
"""

SECOND_GOAL = """
[[goals]]
formula = "<!yellow*; yellow>end"
reward = 1.0
"""

NAVIGATION = """
[environment]
kind = "diffdrive"
map = "train"
max_steps = 60
"""

NAV_GOAL = """
[[goals]]
formula = "F kitchen"
logic = "ltlf"
reward = 1.0
"""

TRAINING = """
[training]
seed = 1
episodes = {episodes}
max_steps = {max_steps}
eval_every = {episodes}
eval_episodes = 1

[evaluation]
episodes = 4
noise = false
"""


def toml_value(v):
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    return json.dumps(v)


def agent(algorithm, **keys):
    lines = "\n".join(f"{k} = {toml_value(v)}" for k, v in keys.items())
    return f"\n[agent]\nalgorithm = \"{algorithm}\"\n\n[agent.{algorithm}]\n{lines}\n"


def training(episodes=8, max_steps=40):
    return TRAINING.format(episodes=episodes, max_steps=max_steps)


DQN = dict(learning_starts=50, batch_size=16, train_freq=1, target_update_interval=50,
           epsilon={"initial": 1.0, "final_value": 0.05, "duration": 2000})

SHIPPED_DQN = (ROOT / "configs" / "one-colour-grid-dqn.toml").read_text()


def shipped_dqn(network, formula=None):
    """The shipped one-colour grid DQN config with another network (and formula)."""
    text = SHIPPED_DQN.replace("[agent.dqn]\n", f"[agent.dqn]\nnetwork = \"{network}\"\n")
    return text.replace("<!red*; red>end", formula) if formula else text


# name -> (config text, expected network, discrete actions?, training episodes or None)
RUNS = {
    "ppo-mask": (SAPIENTINO.format(commands="grid")
                 + agent("ppo", n_steps=64, batch_size=16, hidden=[8, 8]) + training(),
                 "mask", True, None),
    "ppo-unicycle-separate": (SAPIENTINO.format(commands="continuous") + SECOND_GOAL
                              + agent("ppo", network="separate", n_steps=64, batch_size=16, hidden=[8])
                              + training(), "separate", True, None),
    "dqn-onehot-two-goals": (SAPIENTINO.format(commands="grid") + SECOND_GOAL
                             + agent("dqn", network="onehot", hidden=[8], **DQN) + training(30),
                             "onehot", True, None),
    # Shipped configs trained until they solve the task (150-300 episodes, about a second
    # each), so that the samples hold the later automaton states too.
    "dqn-mask-trained": (shipped_dqn("mask"), "mask", True, 150),
    "dqn-onehot-trained": (shipped_dqn("onehot"), "onehot", True, 150),
    "dqn-separate-two-colours": (shipped_dqn("separate", "<!red*; red; !yellow*; yellow>end"),
                                 "separate", True, 300),
    "ppo-nav-none": (NAVIGATION + NAV_GOAL
                     + agent("ppo", network="none", n_steps=64, batch_size=16, hidden=[16])
                     + training(8, 60), "none", False, None),
    "td3-nav": (NAVIGATION + agent("ddpg", actor_hidden=[32, 32], critic_hidden=[32, 32], batch_size=16,
                                   learning_starts=50, twin_critics=True, policy_delay=2, target_noise=0.2)
                + training(6, 60), "none", False, None),
    "td3-nav-mask-crm": (NAVIGATION + NAV_GOAL
                         + agent("ddpg", network="mask", crm=True, actor_hidden=[16, 16],
                                 critic_hidden=[16, 16], batch_size=16, learning_starts=50,
                                 twin_critics=True, policy_delay=2, target_noise=0.2)
                         + training(6, 60), "mask", False, None),
}

SAMPLES = 64


def navrl(*args):
    p = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True)
    return p


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """Every run of RUNS trained and exported once: name -> (model path, samples)."""
    d = tmp_path_factory.mktemp("onnx")
    out = {}
    for name, (body, _, _, episodes) in RUNS.items():
        run = d / name
        cfg = d / f"{name}.toml"
        cfg.write_text(body)
        more = ["--episodes", episodes] if episodes else []
        p = navrl("train", cfg, *more, "--out", run)
        assert p.returncode == 0, f"{name}: {p.stdout}{p.stderr}"
        model = d / f"{name}.onnx"
        p = navrl("export", run, "--onnx", model, "--samples", SAMPLES)
        assert p.returncode == 0, f"{name}: {p.stdout}{p.stderr}"
        samples = json.loads(pathlib.Path(f"{model}.samples.json").read_text())
        out[name] = (model, samples)
    return out


def feeds(samples):
    f = {"features": np.asarray(samples["inputs"]["features"], dtype=np.float32)}
    if "automata" in samples["inputs"]:
        f["automata"] = np.asarray(samples["inputs"]["automata"], dtype=np.int64)
    return f


@pytest.mark.parametrize("name", list(RUNS))
def test_onnxruntime_matches_the_agent(exported, name):
    model, samples = exported[name]
    _, network, discrete, _ = RUNS[name]
    assert samples["count"] == SAMPLES and samples["network"] == network
    sess = ort.InferenceSession(str(model), providers=["CPUExecutionProvider"])
    inputs = {i.name: i for i in sess.get_inputs()}
    x = feeds(samples)
    assert set(inputs) == set(x)
    assert inputs["features"].type == "tensor(float)"
    assert inputs["features"].shape == ["batch", x["features"].shape[1]]
    if "automata" in inputs:
        assert inputs["automata"].type == "tensor(int64)"
    names = [o.name for o in sess.get_outputs()]
    assert sorted(names) == sorted(samples["outputs"]), (names, list(samples["outputs"]))
    got = dict(zip(names, sess.run(None, x)))
    for k, want in samples["outputs"].items():
        if k == "action" and discrete:
            assert got[k].dtype == np.int64
            np.testing.assert_array_equal(got[k], np.asarray(want, dtype=np.int64), err_msg=f"{name} {k}")
        else:
            np.testing.assert_allclose(got[k], np.asarray(want, dtype=np.float32), rtol=0, atol=1e-5,
                                       err_msg=f"{name} {k}")
    # The batch dimension is free: one row at a time gives the same outputs.
    for r in (0, SAMPLES - 1):
        one = sess.run(None, {k: v[r:r + 1] for k, v in x.items()})
        for k, v in zip(names, one):
            np.testing.assert_allclose(v[0], got[k][r], rtol=0, atol=1e-6)


@pytest.mark.parametrize("name,states", [("dqn-mask-trained", 2), ("dqn-onehot-trained", 2),
                                         ("dqn-separate-two-colours", 3)])
def test_samples_reach_automaton_states_beyond_the_initial_one(exported, name, states):
    """The trained agents solve their task, so the parity above covered later DFA states."""
    _, samples = exported[name]
    seen = {tuple(a) for a in samples["inputs"]["automata"]}
    assert len(seen) >= states, seen


def test_metadata_names_the_agent_and_the_action_box(exported):
    model, samples = exported["td3-nav"]
    meta = ort.InferenceSession(str(model), providers=["CPUExecutionProvider"]).get_modelmeta()
    props = meta.custom_metadata_map
    assert props["navrl.algorithm"] == "td3" and props["navrl.network"] == "none"
    assert json.loads(props["navrl.action_high"]) == pytest.approx([6.39, 6.39])
    assert json.loads(props["navrl.automata"]) == []
    assert meta.producer_name == "navrl"
    action = np.asarray(samples["outputs"]["action"])
    assert (np.abs(action) <= 6.39 + 1e-6).all()


def test_the_onnx_checker_accepts_every_model(exported):
    onnx = pytest.importorskip("onnx", reason="the onnx package (model checker) is not installed")
    for model, _ in exported.values():
        onnx.checker.check_model(onnx.load(str(model)), full_check=True)
