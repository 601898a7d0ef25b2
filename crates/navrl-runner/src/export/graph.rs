//! A [`GreedyPolicy`] as one ONNX graph (opset 17): the inputs, the automaton preprocessing,
//! the network of its [`NetworkKind`], and the head that turns the output into the action.
//!
//! ```text
//! features [batch, n] f32 ─────────────────────────────┐
//! automata [batch, goals] i64 ─ q = clamp(Σ aᵢ·strideᵢ) ─┤  (only when the network uses it)
//!                                                        ├─ network ─ head ─ outputs
//! ```
//!
//! | kind | in the graph |
//! |---|---|
//! | `none` | `Gemm` (`x·Wᵀ + b`) and the activation per layer |
//! | `mask` | the same over the `h·S` wide layers; after each masked hidden activation `Mul` by row `q` of a constant 0/1 block mask (`Gather`); shared layers unmasked |
//! | `onehot` | `Concat(features, onehot(q))` (`Equal` against `0..S`, `Cast`) before the first layer; with `S = 1` the constant column is folded into the first bias |
//! | `separate` | all `S` networks on the batch, stacked `[batch, S, out]`, row `q` picked by `GatherElements` |
//!
//! `q` is the joint automaton index of `navrl_agents::network::joint_state`: mixed radix,
//! first automaton most significant, clamped to `0..S`. Heads: DQN `q_values` and
//! `action = ArgMax` (the first maximum, as `dist::argmax`); PPO discrete `logits` and
//! `action`; PPO continuous `action = Max(Min(mean, high), low)`; DDPG/TD3 `action = low +
//! (Clip(tanh(z), −1, 1) + 1)·0.5·(high − low)`, the agent's own order of operations.
//!
//! The masked and separate graphs compute every automaton state's block (dense), `S²` or `S`
//! times the work of the agent's block-sparse passes, the price of a plain graph. Hidden
//! `tanh` is ONNX's `Tanh` where the agent uses a rational approximation accurate to a few
//! ULP, and sums may be ordered differently, so outputs agree to within 1e-5, not bit for
//! bit (onnxruntime 1.32 on the test runs: at most 1.2e-7 on Q-values and logits, 2e-6 on
//! TD3 actions of ±6.39 rad/s); discrete actions agree exactly unless two outputs tie to
//! within that.

use super::onnx::{
    ATTR_INT, AttributeProto, Dimension, FLOAT, GraphProto, INT64, NodeProto, TensorProto,
    TensorShapeProto, TensorTypeProto, TypeProto, ValueInfoProto,
};
use navrl_agents::greedy::{GreedyHead, GreedyPolicy};
use navrl_agents::network::{AutoNet, NetworkKind};
use navrl_agents::nn::{Activation, Mlp};

/// The graph inputs' and outputs' names.
pub const FEATURES: &str = "features";
/// The automaton-state input's name.
pub const AUTOMATA: &str = "automata";

/// One graph output: its name and what it holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Output {
    /// The name, e.g. `"action"`.
    pub name: &'static str,
    /// Whether it is `int64` (a discrete action) rather than `float32`.
    pub int: bool,
    /// Its width (columns), or `None` for a `[batch]` vector.
    pub width: Option<usize>,
    /// What it is.
    pub doc: String,
}

/// What [`build`] made: the graph and the description of its interface.
#[derive(Debug, Clone)]
pub struct Built {
    /// The graph.
    pub graph: GraphProto,
    /// The outputs, in graph order.
    pub outputs: Vec<Output>,
    /// Whether the graph has the `automata` input.
    pub has_automata: bool,
    /// Number of network parameters stored (weights and biases).
    pub parameters: usize,
}

/// Nodes and constants under construction, with fresh value names.
#[derive(Default)]
struct Builder {
    nodes: Vec<NodeProto>,
    inits: Vec<TensorProto>,
    next: usize,
}

fn attr_int(name: &str, i: i64) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        i,
        r#type: ATTR_INT,
    }
}

impl Builder {
    fn f32s(&mut self, name: String, dims: &[usize], data: Vec<f32>) -> String {
        debug_assert_eq!(dims.iter().product::<usize>(), data.len());
        self.inits.push(TensorProto {
            dims: dims.iter().map(|d| *d as i64).collect(),
            data_type: FLOAT,
            float_data: data,
            name: name.clone(),
            ..TensorProto::default()
        });
        name
    }

    fn i64s(&mut self, name: String, dims: &[usize], data: Vec<i64>) -> String {
        debug_assert_eq!(dims.iter().product::<usize>(), data.len());
        self.inits.push(TensorProto {
            dims: dims.iter().map(|d| *d as i64).collect(),
            data_type: INT64,
            int64_data: data,
            name: name.clone(),
            ..TensorProto::default()
        });
        name
    }

    /// Adds `op(inputs)` writing `output` (a fresh name when `None`); returns the output.
    fn op(
        &mut self,
        op: &str,
        inputs: &[&str],
        attrs: Vec<AttributeProto>,
        output: Option<&str>,
    ) -> String {
        self.next += 1;
        let out = output.map_or_else(
            || format!("{}_{}", op.to_lowercase(), self.next),
            str::to_string,
        );
        self.nodes.push(NodeProto {
            input: inputs.iter().map(|s| (*s).to_string()).collect(),
            output: vec![out.clone()],
            name: format!("{op}_{}", self.next),
            op_type: op.into(),
            attribute: attrs,
            ..NodeProto::default()
        });
        out
    }

    /// One linear layer `x·Wᵀ + b` of `net` (weights in PyTorch's `[out, in]` layout).
    fn linear(&mut self, prefix: &str, net: &Mlp, l: usize, x: &str, out: Option<&str>) -> String {
        let (w, b) = layer(net, l);
        let spec = net.spec();
        let (n_out, n_in) = (spec.layer_out(l), spec.layer_in(l));
        let w = self.f32s(
            format!("{prefix}.layers.{l}.weight"),
            &[n_out, n_in],
            w.to_vec(),
        );
        let b = self.f32s(format!("{prefix}.layers.{l}.bias"), &[n_out], b.to_vec());
        self.linear_with(&w, &b, x, out)
    }

    fn linear_with(&mut self, w: &str, b: &str, x: &str, out: Option<&str>) -> String {
        self.op("Gemm", &[x, w, b], vec![attr_int("transB", 1)], out)
    }

    fn activation(&mut self, act: Activation, x: String) -> String {
        match act {
            Activation::Tanh => self.op("Tanh", &[&x], vec![], None),
            Activation::Relu => self.op("Relu", &[&x], vec![], None),
            Activation::Identity => x,
        }
    }

    /// The whole MLP on `x`; `masks[l]`, when given, multiplies hidden layer `l` after its
    /// activation; `first` replaces layer 0's weight and bias constants.
    fn mlp(
        &mut self,
        prefix: &str,
        net: &Mlp,
        x: &str,
        masks: Option<&[Option<String>]>,
        first: Option<(String, String)>,
        out: Option<&str>,
    ) -> String {
        let spec = net.spec();
        let last = spec.n_layers() - 1;
        let mut h = x.to_string();
        for l in 0..=last {
            let name = if l == last { out } else { None };
            h = match (&first, l) {
                (Some((w, b)), 0) => self.linear_with(w, b, &h, name),
                _ => self.linear(prefix, net, l, &h, name),
            };
            if l < last {
                h = self.activation(spec.activation, h);
                if let Some(Some(m)) = masks.map(|m| &m[l]) {
                    h = self.op("Mul", &[&h, m], vec![], None);
                }
            }
        }
        h
    }
}

/// Layer `l`'s weight (`[out, in]`, row-major) and bias of `net`.
fn layer(net: &Mlp, l: usize) -> (&[f32], &[f32]) {
    let layout = net.tensor_layout();
    let (_, ws, wo) = &layout[2 * l];
    let (_, bs, bo) = &layout[2 * l + 1];
    let p = net.params();
    (&p[*wo..*wo + ws[0] * ws[1]], &p[*bo..*bo + bs[0]])
}

fn tensor_info(name: &str, elem: i32, width: Option<usize>, doc: String) -> ValueInfoProto {
    let mut dim = vec![Dimension {
        dim_value: None,
        dim_param: Some("batch".into()),
    }];
    if let Some(w) = width {
        dim.push(Dimension {
            dim_value: Some(w as i64),
            dim_param: None,
        });
    }
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto {
            tensor_type: Some(TensorTypeProto {
                elem_type: elem,
                shape: Some(TensorShapeProto { dim }),
            }),
        }),
        doc_string: doc,
    }
}

/// The joint automaton index `q` of every row, `[batch]` int64.
fn joint_index(b: &mut Builder, sizes: &[usize]) -> String {
    let mut strides = vec![1i64; sizes.len()];
    for i in (0..sizes.len().saturating_sub(1)).rev() {
        strides[i] = strides[i + 1] * sizes[i + 1] as i64;
    }
    let n_states: usize = sizes.iter().product();
    let strides = b.i64s("automata.strides".into(), &[sizes.len()], strides);
    let axes = b.i64s("automata.axes".into(), &[1], vec![1]);
    let hi = b.i64s("automata.last".into(), &[], vec![n_states as i64 - 1]);
    let lo = b.i64s("automata.first".into(), &[], vec![0]);
    let scaled = b.op("Mul", &[AUTOMATA, &strides], vec![], None);
    let q = b.op(
        "ReduceSum",
        &[&scaled, &axes],
        vec![attr_int("keepdims", 0)],
        None,
    );
    let q = b.op("Min", &[&q, &hi], vec![], None);
    b.op("Max", &[&q, &lo], vec![], Some("joint_state"))
}

/// The network of `net` on the features (and `q`), writing value `out`.
fn auto_net(b: &mut Builder, net: &AutoNet, q: Option<&str>, out: &str) -> String {
    let nets = net.nets();
    let s = net.n_states();
    match (net.kind(), q) {
        (NetworkKind::Mask, Some(q)) if s > 1 => {
            let spec = nets[0].spec();
            let masks: Vec<Option<String>> = spec
                .hidden
                .iter()
                .enumerate()
                .map(|(l, &width)| {
                    if !spec.is_masked(l) {
                        // A shared layer: every state reads all of it.
                        return None;
                    }
                    let size = width / s;
                    let table: Vec<f32> = (0..s)
                        .flat_map(|row| {
                            (0..width).map(move |j| f32::from(u8::from(j / size == row)))
                        })
                        .collect();
                    let t = b.f32s(format!("actor.mask.{l}"), &[s, width], table);
                    Some(b.op("Gather", &[&t, q], vec![attr_int("axis", 0)], None))
                })
                .collect();
            b.mlp("actor.0", &nets[0], FEATURES, Some(&masks), None, Some(out))
        }
        (NetworkKind::Onehot, _) => {
            let n = nets[0].spec().input - s;
            match q {
                Some(q) if s > 1 => {
                    let states = b.i64s("automata.states".into(), &[s], (0..s as i64).collect());
                    let axes = b.i64s("automata.unsqueeze".into(), &[1], vec![1]);
                    let col = b.op("Unsqueeze", &[q, &axes], vec![], None);
                    let eq = b.op("Equal", &[&col, &states], vec![], None);
                    let hot = b.op("Cast", &[&eq], vec![attr_int("to", i64::from(FLOAT))], None);
                    let x = b.op("Concat", &[FEATURES, &hot], vec![attr_int("axis", 1)], None);
                    b.mlp("actor.0", &nets[0], &x, None, None, Some(out))
                }
                _ => {
                    // One automaton state: the one-hot column is the constant 1, folded
                    // into the first layer's bias.
                    let (w, bias) = layer(&nets[0], 0);
                    let n_out = nets[0].spec().layer_out(0);
                    let width = n + 1;
                    let wf: Vec<f32> = (0..n_out)
                        .flat_map(|r| w[r * width..r * width + n].to_vec())
                        .collect();
                    let bf: Vec<f32> = (0..n_out).map(|r| bias[r] + w[r * width + n]).collect();
                    let wn = b.f32s("actor.0.layers.0.weight".into(), &[n_out, n], wf);
                    let bn = b.f32s("actor.0.layers.0.bias".into(), &[n_out], bf);
                    b.mlp(
                        "actor.0",
                        &nets[0],
                        FEATURES,
                        None,
                        Some((wn, bn)),
                        Some(out),
                    )
                }
            }
        }
        (NetworkKind::Separate, Some(q)) if s > 1 => {
            let width = net.n_outputs();
            let axis1 = b.i64s("separate.axis1".into(), &[1], vec![1]);
            let stacked: Vec<String> = nets
                .iter()
                .enumerate()
                .map(|(i, m)| {
                    let y = b.mlp(&format!("actor.{i}"), m, FEATURES, None, None, None);
                    b.op("Unsqueeze", &[&y, &axis1], vec![], None)
                })
                .collect();
            let refs: Vec<&str> = stacked.iter().map(String::as_str).collect();
            let all = b.op("Concat", &refs, vec![attr_int("axis", 1)], None);
            let axes12 = b.i64s("separate.axes12".into(), &[2], vec![1, 2]);
            let shape = b.i64s("separate.shape".into(), &[3], vec![1, 1, width as i64]);
            let idx = b.op("Unsqueeze", &[q, &axes12], vec![], None);
            let idx = b.op("Expand", &[&idx, &shape], vec![], None);
            let picked = b.op(
                "GatherElements",
                &[&all, &idx],
                vec![attr_int("axis", 1)],
                None,
            );
            b.op("Squeeze", &[&picked, &axis1], vec![], Some(out))
        }
        // `none`, and every kind with one automaton state: one plain network.
        _ => b.mlp("actor.0", &nets[0], FEATURES, None, None, Some(out)),
    }
}

/// Whether `net` reads the automaton state (and so needs `q`).
fn uses_automata(net: &AutoNet) -> bool {
    net.n_states() > 1 && net.kind() != NetworkKind::None
}

/// The graph of `policy` (see the module doc). `name` is the graph's name.
pub fn build(policy: &GreedyPolicy<'_>, name: &str) -> Built {
    let space = policy.obs_space;
    let n = space.features.dim();
    let goals = space.automata.len();
    let mut b = Builder::default();
    let auto = match policy.head {
        GreedyHead::QValues(net)
        | GreedyHead::Logits(net)
        | GreedyHead::GaussianMean { net, .. }
        | GreedyHead::TanhScaled { net, .. } => net,
    };
    let q = uses_automata(auto).then(|| joint_index(&mut b, &space.automata));
    let action_doc = |what: &str| format!("the greedy action: {what}");
    let (outputs, parameters) = match policy.head {
        GreedyHead::QValues(net) | GreedyHead::Logits(net) => {
            let (raw, doc) = if matches!(policy.head, GreedyHead::QValues(_)) {
                (
                    "q_values",
                    "Q(s, a) for every action (Double DQN's online network)",
                )
            } else {
                ("logits", "the categorical policy's logits (PPO's actor)")
            };
            auto_net(&mut b, net, q.as_deref(), raw);
            b.op(
                "ArgMax",
                &[raw],
                vec![attr_int("axis", 1), attr_int("keepdims", 0)],
                Some("action"),
            );
            let k = net.n_outputs();
            (
                vec![
                    Output {
                        name: raw,
                        int: false,
                        width: Some(k),
                        doc: doc.into(),
                    },
                    Output {
                        name: "action",
                        int: true,
                        width: None,
                        doc: action_doc(&format!(
                            "the index of the largest of the {k} {raw} (the first on ties)"
                        )),
                    },
                ],
                net.n_params(),
            )
        }
        GreedyHead::GaussianMean { net, low, high } => {
            let mean = auto_net(&mut b, net, q.as_deref(), "mean");
            let k = low.len();
            let hi = b.f32s("action.high".into(), &[k], high.to_vec());
            let lo = b.f32s("action.low".into(), &[k], low.to_vec());
            let m = b.op("Min", &[&mean, &hi], vec![], None);
            b.op("Max", &[&m, &lo], vec![], Some("action"));
            (
                vec![Output {
                    name: "action",
                    int: false,
                    width: Some(k),
                    doc: action_doc("the Gaussian policy's mean clamped to the action box"),
                }],
                net.n_params(),
            )
        }
        GreedyHead::TanhScaled { net, low, high } => {
            let z = auto_net(&mut b, net, q.as_deref(), "actor_output");
            let k = low.len();
            let u = b.op("Tanh", &[&z], vec![], None);
            let minus = b.f32s("action.unit_low".into(), &[], vec![-1.0]);
            let plus = b.f32s("action.unit_high".into(), &[], vec![1.0]);
            let half = b.f32s("action.half".into(), &[], vec![0.5]);
            let range: Vec<f32> = low.iter().zip(high).map(|(l, h)| h - l).collect();
            let range = b.f32s("action.range".into(), &[k], range);
            let lo = b.f32s("action.low".into(), &[k], low.to_vec());
            let u = b.op("Clip", &[&u, &minus, &plus], vec![], None);
            let u = b.op("Add", &[&u, &plus], vec![], None);
            let u = b.op("Mul", &[&u, &half], vec![], None);
            let u = b.op("Mul", &[&u, &range], vec![], None);
            b.op("Add", &[&u, &lo], vec![], Some("action"));
            (
                vec![Output {
                    name: "action",
                    int: false,
                    width: Some(k),
                    doc: action_doc(
                        "low + (tanh(actor(features, automata)) + 1)/2 * (high - low), in \
                         environment units",
                    ),
                }],
                net.n_params(),
            )
        }
    };
    let mut input = vec![tensor_info(
        FEATURES,
        FLOAT,
        Some(n),
        format!("the observation's {n} features, as the environment returns them"),
    )];
    let has_automata = goals > 0;
    if has_automata {
        let used = if q.is_some() {
            ""
        } else {
            " (not read by this network)"
        };
        input.push(tensor_info(
            AUTOMATA,
            INT64,
            Some(goals),
            format!(
                "each goal's DFA state, in config order (sizes {:?}){used}",
                space.automata
            ),
        ));
    }
    let output = outputs
        .iter()
        .map(|o| {
            tensor_info(
                o.name,
                if o.int { INT64 } else { FLOAT },
                o.width,
                o.doc.clone(),
            )
        })
        .collect();
    Built {
        graph: GraphProto {
            node: b.nodes,
            name: name.into(),
            initializer: b.inits,
            doc_string: String::new(),
            input,
            output,
        },
        outputs,
        has_automata,
        parameters,
    }
}
