//! `navrl export RUN_DIR --onnx FILE [--samples N]`: a run folder's actor as an ONNX model,
//! so that a trained policy runs outside navrl (onnxruntime on a robot, in Python, C++, ...).
//!
//! The run is loaded as `navrl eval` loads it ([`crate::evaluate::load_run`]) and its
//! greedy policy ([`navrl_agents::Agent::greedy_policy`]) is written as one graph (ONNX
//! opset 17, IR version 8) whose outputs equal the agent's `act(obs, false)`:
//!
//! | input | type | when |
//! |---|---|---|
//! | `features` | `float32 [batch, n]` | always: the observation's features, as the environment returns them |
//! | `automata` | `int64 [batch, goals]` | when the run has goals: each goal's DFA state |
//!
//! | agent | outputs |
//! |---|---|
//! | Double DQN | `q_values` `float32 [batch, actions]`, `action` `int64 [batch]` (argmax) |
//! | PPO, discrete actions | `logits` `float32 [batch, actions]`, `action` `int64 [batch]` (argmax) |
//! | PPO, box actions | `action` `float32 [batch, dims]`: the mean, clamped to the box |
//! | DDPG / TD3 | `action` `float32 [batch, dims]`: `tanh` output scaled to the box |
//!
//! Every network variant (`mask`, `onehot`, `separate`, `none`) is supported; the
//! automaton preprocessing (joint index, one-hot, masks) is inside the graph (see
//! [`graph`]). The model's metadata (`navrl.*` keys) names the algorithm, network, feature
//! width, automaton sizes and action bounds. Tabular Q-learning/SARSA agents are refused
//! (exit code 2): their policy is a table over discretised features, not a network.
//!
//! With `--samples N`, `FILE.samples.json` holds `N` observations from the run's greedy
//! evaluation episodes (episode `i` as `navrl eval` starts it, every observation including
//! the final one, then `N` picked evenly) and the agent's own outputs for them under the graph's output names (`action`
//! from `act(obs, false)` itself), so that anyone can check a deployed model:
//!
//! ```json
//! { "format": 1, "algorithm": "dqn", "network": "mask", "count": 2,
//!   "inputs":  { "features": [[0.1, 0.5], [0.2, 0.5]], "automata": [[0], [1]] },
//!   "outputs": { "q_values": [[0.3, 0.1], [0.0, 0.9]], "action": [0, 1] } }
//! ```
//!
//! Cost: building and encoding are linear in the parameters (the shipped TD3 actor, 20k
//! parameters, exports in milliseconds); the file is about 4 bytes per parameter plus the
//! masks' `S × width` tables. Both files are written atomically.

pub mod graph;
pub mod onnx;

use crate::error::CliError;
use crate::evaluate::{LoadedRun, load_run};
use crate::metrics::write_atomic;
use crate::runner::{EVAL, episode_seed};
use graph::{AUTOMATA, FEATURES};
use navrl_agents::greedy::{GreedyHead, GreedyPolicy};
use navrl_agents::network::{AutoWorkspace, joint_state};
use navrl_env::{Action, Obs};
use onnx::{ModelProto, OperatorSetIdProto, StringStringEntryProto};
use prost::Message;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// The ONNX operator set the graphs use.
pub const OPSET: i64 = 17;
/// The ONNX IR version of that operator set (ONNX 1.12).
pub const IR_VERSION: i64 = 8;

/// Arguments of `navrl export`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct ExportArgs {
    /// The run folder (as written by `navrl train`).
    pub run_dir: PathBuf,
    /// Where to write the ONNX model.
    #[cfg_attr(feature = "clap", arg(long, value_name = "FILE"))]
    pub onnx: PathBuf,
    /// Also write FILE.samples.json: this many observations from greedy evaluation episodes
    /// and the agent's own outputs for them.
    #[cfg_attr(feature = "clap", arg(long, value_name = "N"))]
    pub samples: Option<usize>,
}

/// What [`write_onnx`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportSummary {
    /// The model file.
    pub path: PathBuf,
    /// Its size in bytes.
    pub bytes: usize,
    /// The agent (`"ppo"`, `"dqn"`, `"ddpg"`, `"td3"`).
    pub algorithm: String,
    /// The network variant (`"mask"`, `"onehot"`, `"separate"`, `"none"`).
    pub network: String,
    /// The graph's input names, in order.
    pub inputs: Vec<String>,
    /// The graph's output names, in order.
    pub outputs: Vec<String>,
    /// Network parameters stored.
    pub parameters: usize,
}

/// Writes the actor of run folder `run_dir` to `out` as an ONNX model (see the module doc).
pub fn write_onnx(run_dir: &Path, out: &Path) -> Result<ExportSummary, CliError> {
    let run = load_run(run_dir, None, None)?;
    write_loaded(&run, run_dir, out)
}

/// The greedy policy of a loaded run, or the error for agents without one.
fn policy<'a>(run: &'a LoadedRun, run_dir: &Path) -> Result<GreedyPolicy<'a>, CliError> {
    run.agent.greedy_policy().ok_or_else(|| {
        CliError::input(anyhow::anyhow!(
            "{}: a {} agent is a table over discretised features, not a network; navrl export \
             writes the networks of PPO, DQN and DDPG/TD3",
            run_dir.display(),
            run.agent.name()
        ))
    })
}

fn network_name(policy: &GreedyPolicy<'_>) -> String {
    let kind = match policy.head {
        GreedyHead::QValues(n)
        | GreedyHead::Logits(n)
        | GreedyHead::GaussianMean { net: n, .. }
        | GreedyHead::TanhScaled { net: n, .. } => n.kind(),
    };
    kind.name().into()
}

/// The model of a loaded run's actor.
pub fn model(run: &LoadedRun, run_dir: &Path) -> Result<(ModelProto, ExportSummary), CliError> {
    let policy = policy(run, run_dir)?;
    let algorithm = run.agent.name().to_string();
    let network = network_name(&policy);
    let name = run_dir
        .file_name()
        .map_or_else(|| "policy".into(), |n| n.to_string_lossy().into_owned());
    let built = graph::build(&policy, &name);
    let space = policy.obs_space;
    let mut meta = vec![
        ("navrl.algorithm", algorithm.clone()),
        ("navrl.network", network.clone()),
        ("navrl.features", space.features.dim().to_string()),
        ("navrl.automata", json!(space.automata).to_string()),
        ("navrl.run", name.clone()),
        (
            "navrl.formulas",
            json!(
                run.src
                    .config
                    .goals
                    .iter()
                    .map(|g| &g.formula)
                    .collect::<Vec<_>>()
            )
            .to_string(),
        ),
    ];
    if let GreedyHead::GaussianMean { low, high, .. } | GreedyHead::TanhScaled { low, high, .. } =
        policy.head
    {
        meta.push(("navrl.action_low", json!(low).to_string()));
        meta.push(("navrl.action_high", json!(high).to_string()));
    }
    let inputs: Vec<String> = built.graph.input.iter().map(|i| i.name.clone()).collect();
    let outputs: Vec<String> = built.outputs.iter().map(|o| o.name.to_string()).collect();
    let doc = format!(
        "navrl {algorithm} actor ({network} network) of run {name}: inputs {}; outputs {}. \
         The outputs equal the agent's greedy act().",
        inputs.join(", "),
        outputs.join(", ")
    );
    let model = ModelProto {
        ir_version: IR_VERSION,
        opset_import: vec![OperatorSetIdProto {
            domain: String::new(),
            version: OPSET,
        }],
        producer_name: "navrl".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        domain: String::new(),
        model_version: 1,
        doc_string: doc,
        graph: Some(built.graph),
        metadata_props: meta
            .into_iter()
            .map(|(k, v)| StringStringEntryProto {
                key: k.into(),
                value: v,
            })
            .collect(),
    };
    let summary = ExportSummary {
        path: PathBuf::new(),
        bytes: model.encoded_len(),
        algorithm,
        network,
        inputs,
        outputs,
        parameters: built.parameters,
    };
    Ok((model, summary))
}

/// [`write_onnx`] for a run already loaded.
pub fn write_loaded(
    run: &LoadedRun,
    run_dir: &Path,
    out: &Path,
) -> Result<ExportSummary, CliError> {
    let (model, mut summary) = model(run, run_dir)?;
    let bytes = model.encode_to_vec();
    write_atomic(out, &bytes).map_err(|e| {
        CliError::input(anyhow::anyhow!(
            "{}: cannot write the model: {e}",
            out.display()
        ))
    })?;
    summary.path = out.to_path_buf();
    summary.bytes = bytes.len();
    Ok(summary)
}

/// `n` observations from the greedy evaluation episodes of `run` (episode `i` started as
/// `navrl eval` starts it; every observation recorded, the final one included; at least
/// `min(n, 5)` episodes, more until `n` were seen), `n` of them picked evenly.
pub fn record_observations(run: &mut LoadedRun, n: usize) -> Result<Vec<Obs>, CliError> {
    let cfg = &run.src.config;
    let (seed, max_steps) = (cfg.eval_seed(), cfg.training.max_steps);
    let mut pool = Vec::new();
    let mut episode = 0;
    while episode < n.min(5) || pool.len() < n {
        let (mut obs, _) = run
            .env
            .reset_episode(episode, episode_seed(seed, EVAL, episode as u64));
        for _ in 0..max_steps {
            let action = run.agent.act(&obs, false);
            let step = run.env.step(&action);
            let done = step.done();
            pool.push(std::mem::replace(&mut obs, step.obs));
            if done {
                break;
            }
        }
        // The final observation too: after a goal's last step it holds the accepting state.
        pool.push(obs);
        episode += 1;
    }
    let len = pool.len();
    Ok((0..n).map(|j| pool[j * len / n].clone()).collect())
}

/// The agent's outputs for `observations`, under the graph's output names: the raw network
/// outputs from the policy's own network and `action` from `act(obs, false)`.
pub fn agent_outputs(run: &mut LoadedRun, observations: &[Obs]) -> Result<Value, CliError> {
    let actions: Vec<Value> = observations
        .iter()
        .map(|o| match run.agent.act(o, false) {
            Action::Discrete(a) => json!(a),
            Action::Continuous(v) => json!(v),
        })
        .collect();
    let policy = policy(run, Path::new("the run"))?;
    let raw = match policy.head {
        GreedyHead::QValues(net) | GreedyHead::Logits(net) => {
            let mut ws = AutoWorkspace::default();
            let rows: Vec<Value> = observations
                .iter()
                .map(|o| {
                    let q = joint_state(policy.obs_space, o);
                    json!(net.forward_one(&mut ws, &o.features, q))
                })
                .collect();
            let name = if matches!(policy.head, GreedyHead::QValues(_)) {
                "q_values"
            } else {
                "logits"
            };
            Some((name, rows))
        }
        _ => None,
    };
    let mut out = serde_json::Map::new();
    if let Some((name, rows)) = raw {
        out.insert(name.into(), Value::Array(rows));
    }
    out.insert("action".into(), Value::Array(actions));
    Ok(Value::Object(out))
}

/// Writes `out` (a `.samples.json`, see the module doc) with `n` recorded observations and
/// the agent's outputs for them; returns how many.
pub fn write_samples(
    run: &mut LoadedRun,
    run_dir: &Path,
    out: &Path,
    n: usize,
) -> Result<usize, CliError> {
    if n == 0 {
        return Err(CliError::input(anyhow::anyhow!(
            "--samples must be at least 1"
        )));
    }
    let policy = policy(run, run_dir)?;
    let (algorithm, network) = (run.agent.name().to_string(), network_name(&policy));
    let has_automata = !policy.obs_space.automata.is_empty();
    let observations = record_observations(run, n)?;
    let outputs = agent_outputs(run, &observations)?;
    let mut inputs = serde_json::Map::new();
    inputs.insert(
        FEATURES.into(),
        json!(observations.iter().map(|o| &o.features).collect::<Vec<_>>()),
    );
    if has_automata {
        inputs.insert(
            AUTOMATA.into(),
            json!(observations.iter().map(|o| &o.automata).collect::<Vec<_>>()),
        );
    }
    let doc = json!({
        "format": 1,
        "algorithm": algorithm,
        "network": network,
        "count": n,
        "inputs": inputs,
        "outputs": outputs,
    });
    let text = serde_json::to_string(&doc).map_err(anyhow::Error::from)?;
    write_atomic(out, text.as_bytes()).map_err(|e| {
        CliError::input(anyhow::anyhow!(
            "{}: cannot write the samples: {e}",
            out.display()
        ))
    })?;
    Ok(n)
}

/// The samples file beside model `onnx`: `FILE.samples.json`.
pub fn samples_path(onnx: &Path) -> PathBuf {
    let mut s = onnx.as_os_str().to_owned();
    s.push(".samples.json");
    PathBuf::from(s)
}

/// Runs `navrl export`: writes the model (and the samples), prints what was written.
pub fn run(args: &ExportArgs) -> Result<ExportSummary, CliError> {
    if args.samples == Some(0) {
        return Err(CliError::input(anyhow::anyhow!(
            "--samples must be at least 1"
        )));
    }
    let mut run = load_run(&args.run_dir, None, None)?;
    let summary = write_loaded(&run, &args.run_dir, &args.onnx)?;
    println!(
        "{} ({} network, {} parameters) -> {} ({} bytes)",
        summary.algorithm,
        summary.network,
        summary.parameters,
        summary.path.display(),
        summary.bytes
    );
    println!(
        "inputs: {}; outputs: {}",
        summary.inputs.join(", "),
        summary.outputs.join(", ")
    );
    if let Some(n) = args.samples {
        let path = samples_path(&args.onnx);
        write_samples(&mut run, &args.run_dir, &path, n)?;
        println!("{n} samples -> {}", path.display());
    }
    Ok(summary)
}

#[cfg(test)]
mod tests;
