//! Tests of the ONNX graphs: names and shapes, a tiny network computed by hand, and every
//! network variant and head against the agents' own forward passes. The graphs are run by
//! `eval`, a reference evaluator of the dozen ONNX operators the exporter emits (ONNX's
//! semantics, NumPy broadcasting), over the model decoded back from its bytes; the Python
//! test (`python/tests/test_onnx.py`) runs the same files in onnxruntime.

use super::graph::{self, AUTOMATA, FEATURES};
use super::onnx::{FLOAT, GraphProto, INT64, ModelProto, NodeProto, TensorProto};
use navrl_agents::greedy::{GreedyHead, GreedyPolicy};
use navrl_agents::network::{AutoNet, AutoWorkspace, NetworkKind};
use navrl_agents::nn::{Activation, AdamConfig};
use navrl_env::{BoxSpace, ObsSpace};
use prost::Message;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;

/// A tensor of the evaluator: a shape and `f32` or `i64` data (row-major).
#[derive(Debug, Clone, PartialEq)]
enum T {
    F(Vec<usize>, Vec<f32>),
    I(Vec<usize>, Vec<i64>),
}

impl T {
    fn shape(&self) -> &[usize] {
        match self {
            T::F(s, _) | T::I(s, _) => s,
        }
    }
    fn f(&self) -> &[f32] {
        match self {
            T::F(_, d) => d,
            T::I(..) => panic!("expected float"),
        }
    }
    fn i(&self) -> &[i64] {
        match self {
            T::I(_, d) => d,
            T::F(..) => panic!("expected int64"),
        }
    }
    fn as_f64(&self) -> Vec<f64> {
        match self {
            T::F(_, d) => d.iter().map(|x| f64::from(*x)).collect(),
            T::I(_, d) => d.iter().map(|x| *x as f64).collect(),
        }
    }
}

fn strides(shape: &[usize]) -> Vec<usize> {
    let mut s = vec![1; shape.len()];
    for i in (0..shape.len().saturating_sub(1)).rev() {
        s[i] = s[i + 1] * shape[i + 1];
    }
    s
}

/// NumPy broadcasting of `a` and `b`: the result shape and, per output element, the two
/// source indices.
fn broadcast(a: &[usize], b: &[usize]) -> (Vec<usize>, Vec<(usize, usize)>) {
    let r = a.len().max(b.len());
    let pad = |s: &[usize]| {
        let mut v = vec![1; r - s.len()];
        v.extend_from_slice(s);
        v
    };
    let (a, b) = (pad(a), pad(b));
    let out: Vec<usize> = a
        .iter()
        .zip(&b)
        .map(|(x, y)| {
            assert!(x == y || *x == 1 || *y == 1, "broadcast {a:?} {b:?}");
            *x.max(y)
        })
        .collect();
    let (sa, sb, so) = (strides(&a), strides(&b), strides(&out));
    let n: usize = out.iter().product();
    let idx = (0..n)
        .map(|k| {
            let (mut ia, mut ib) = (0, 0);
            for d in 0..r {
                let c = (k / so[d]) % out[d];
                ia += if a[d] == 1 { 0 } else { c * sa[d] };
                ib += if b[d] == 1 { 0 } else { c * sb[d] };
            }
            (ia, ib)
        })
        .collect();
    (out, idx)
}

fn binary(a: &T, b: &T, ff: fn(f32, f32) -> f32, fi: fn(i64, i64) -> i64) -> T {
    let (shape, idx) = broadcast(a.shape(), b.shape());
    match (a, b) {
        (T::F(_, x), T::F(_, y)) => {
            T::F(shape, idx.iter().map(|(i, j)| ff(x[*i], y[*j])).collect())
        }
        (T::I(_, x), T::I(_, y)) => {
            T::I(shape, idx.iter().map(|(i, j)| fi(x[*i], y[*j])).collect())
        }
        _ => panic!("mixed types"),
    }
}

fn attr(n: &NodeProto, name: &str) -> Option<i64> {
    n.attribute.iter().find(|a| a.name == name).map(|a| a.i)
}

fn tensor(t: &TensorProto) -> T {
    let dims: Vec<usize> = t.dims.iter().map(|d| *d as usize).collect();
    match t.data_type {
        FLOAT => T::F(dims, t.float_data.clone()),
        INT64 => T::I(dims, t.int64_data.clone()),
        other => panic!("data type {other}"),
    }
}

/// Runs `g` on `inputs`; returns every value by name.
fn eval(g: &GraphProto, inputs: Vec<(&str, T)>) -> HashMap<String, T> {
    let mut v: HashMap<String, T> = g
        .initializer
        .iter()
        .map(|t| (t.name.clone(), tensor(t)))
        .collect();
    for (k, t) in inputs {
        v.insert(k.into(), t);
    }
    for n in &g.node {
        let x: Vec<&T> = n.input.iter().map(|i| &v[i]).collect();
        let y = match n.op_type.as_str() {
            "Gemm" => {
                assert_eq!(attr(n, "transB"), Some(1));
                let (a, w, b) = (x[0], x[1], x[2]);
                let (rows, k) = (a.shape()[0], a.shape()[1]);
                let out = w.shape()[0];
                assert_eq!(w.shape()[1], k, "Gemm width");
                let mut d = vec![0.0f32; rows * out];
                for r in 0..rows {
                    for j in 0..out {
                        let dot: f32 = (0..k).map(|c| a.f()[r * k + c] * w.f()[j * k + c]).sum();
                        d[r * out + j] = dot + b.f()[j];
                    }
                }
                T::F(vec![rows, out], d)
            }
            "Tanh" => T::F(
                x[0].shape().to_vec(),
                x[0].f().iter().map(|z| z.tanh()).collect(),
            ),
            "Relu" => T::F(
                x[0].shape().to_vec(),
                x[0].f().iter().map(|z| z.max(0.0)).collect(),
            ),
            "Mul" => binary(x[0], x[1], |a, b| a * b, |a, b| a * b),
            "Add" => binary(x[0], x[1], |a, b| a + b, |a, b| a + b),
            "Min" => binary(x[0], x[1], f32::min, i64::min),
            "Max" => binary(x[0], x[1], f32::max, i64::max),
            "Clip" => {
                let t = binary(x[0], x[1], f32::max, i64::max);
                binary(&t, x[2], f32::min, i64::min)
            }
            "Equal" => {
                let (shape, idx) = broadcast(x[0].shape(), x[1].shape());
                let (a, b) = (x[0].i(), x[1].i());
                T::I(
                    shape,
                    idx.iter().map(|(i, j)| i64::from(a[*i] == b[*j])).collect(),
                )
            }
            "Cast" => {
                assert_eq!(attr(n, "to"), Some(i64::from(FLOAT)));
                T::F(
                    x[0].shape().to_vec(),
                    x[0].as_f64().iter().map(|z| *z as f32).collect(),
                )
            }
            "ReduceSum" => {
                assert_eq!((x[1].i(), attr(n, "keepdims")), (&[1i64][..], Some(0)));
                let (rows, cols) = (x[0].shape()[0], x[0].shape()[1]);
                T::I(
                    vec![rows],
                    (0..rows)
                        .map(|r| x[0].i()[r * cols..(r + 1) * cols].iter().sum())
                        .collect(),
                )
            }
            "Gather" => {
                assert_eq!(attr(n, "axis"), Some(0));
                let width = x[0].shape()[1];
                let rows = x[1].i();
                let d = rows
                    .iter()
                    .flat_map(|r| x[0].f()[*r as usize * width..(*r as usize + 1) * width].to_vec())
                    .collect();
                T::F(vec![rows.len(), width], d)
            }
            "Unsqueeze" | "Squeeze" => {
                let mut shape = x[0].shape().to_vec();
                for a in x[1].i() {
                    if n.op_type == "Unsqueeze" {
                        shape.insert(*a as usize, 1);
                    } else {
                        assert_eq!(shape.remove(*a as usize), 1);
                    }
                }
                match x[0] {
                    T::F(_, d) => T::F(shape, d.clone()),
                    T::I(_, d) => T::I(shape, d.clone()),
                }
            }
            "Expand" => {
                let target: Vec<usize> = x[1].i().iter().map(|d| *d as usize).collect();
                let (shape, idx) = broadcast(x[0].shape(), &target);
                T::I(shape, idx.iter().map(|(i, _)| x[0].i()[*i]).collect())
            }
            "Concat" => {
                assert_eq!(attr(n, "axis"), Some(1));
                let rows = x[0].shape()[0];
                let inner: usize = x[0].shape()[2..].iter().product();
                let mut shape = x[0].shape().to_vec();
                shape[1] = x.iter().map(|t| t.shape()[1]).sum();
                let mut d = Vec::new();
                for r in 0..rows {
                    for t in &x {
                        let w = t.shape()[1] * inner;
                        d.extend_from_slice(&t.f()[r * w..(r + 1) * w]);
                    }
                }
                T::F(shape, d)
            }
            "GatherElements" => {
                assert_eq!(attr(n, "axis"), Some(1));
                let (data, idx) = (x[0], x[1]);
                let (rows, s, w) = (data.shape()[0], data.shape()[1], data.shape()[2]);
                assert_eq!(idx.shape(), [rows, 1, w]);
                let d = (0..rows)
                    .flat_map(|r| (0..w).map(move |c| (r, c)))
                    .map(|(r, c)| data.f()[(r * s + idx.i()[r * w + c] as usize) * w + c])
                    .collect();
                T::F(vec![rows, 1, w], d)
            }
            "ArgMax" => {
                assert_eq!((attr(n, "axis"), attr(n, "keepdims")), (Some(1), Some(0)));
                let (rows, k) = (x[0].shape()[0], x[0].shape()[1]);
                let d = (0..rows)
                    .map(|r| navrl_agents::dist::argmax(&x[0].f()[r * k..(r + 1) * k]) as i64)
                    .collect();
                T::I(vec![rows], d)
            }
            other => panic!("operator {other} not in the evaluator"),
        };
        v.insert(n.output[0].clone(), y);
    }
    v
}

/// The graph of `policy`, through an encode/decode round trip.
fn decoded(policy: &GreedyPolicy<'_>) -> (GraphProto, graph::Built) {
    let built = graph::build(policy, "test");
    let model = ModelProto {
        ir_version: super::IR_VERSION,
        graph: Some(built.graph.clone()),
        ..ModelProto::default()
    };
    let back = ModelProto::decode(model.encode_to_vec().as_slice()).unwrap();
    assert_eq!(back, model, "prost round trip");
    (back.graph.unwrap(), built)
}

fn dims(v: &super::onnx::ValueInfoProto) -> (i32, Vec<String>) {
    let t = v.r#type.as_ref().unwrap().tensor_type.as_ref().unwrap();
    let d = t
        .shape
        .as_ref()
        .unwrap()
        .dim
        .iter()
        .map(|d| {
            d.dim_param
                .clone()
                .unwrap_or_else(|| d.dim_value.unwrap().to_string())
        })
        .collect();
    (t.elem_type, d)
}

/// A DDPG actor with weights set by hand: 2 features, one ReLU unit, 1 action in [0, 4].
/// z = relu(1·x₀ − 2·x₁ + 0.5) · 3 − 1; a = 0 + (tanh(z) + 1)·0.5·4.
#[test]
fn a_tiny_actor_computes_what_the_hand_does() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let space = ObsSpace::features(BoxSpace::uniform(2, -1.0, 1.0));
    let mut net = AutoNet::new(
        NetworkKind::None,
        &space,
        &[1],
        1,
        Activation::Relu,
        AdamConfig::default(),
        &mut rng,
    );
    net.nets_mut()[0]
        .params_mut()
        .copy_from_slice(&[1.0, -2.0, 0.5, 3.0, -1.0]);
    let policy = GreedyPolicy {
        obs_space: &space,
        head: GreedyHead::TanhScaled {
            net: &net,
            low: &[0.0],
            high: &[4.0],
        },
    };
    let (g, built) = decoded(&policy);
    assert_eq!(built.parameters, 5);
    assert!(!built.has_automata);
    assert_eq!(g.input.len(), 1);
    assert_eq!(dims(&g.input[0]), (FLOAT, vec!["batch".into(), "2".into()]));
    assert_eq!(g.output.len(), 1);
    assert_eq!(
        dims(&g.output[0]),
        (FLOAT, vec!["batch".into(), "1".into()])
    );
    assert_eq!(g.output[0].name, "action");
    let x = T::F(vec![3, 2], vec![0.5, 0.0, 0.0, 1.0, 1.0, 0.25]);
    let out = eval(&g, vec![(FEATURES, x)]);
    // Row 0: relu(1) = 1 → z = 2; row 1: relu(−1.5) = 0 → z = −1; row 2: relu(1) → z = 2.
    let hand = |z: f32| (z.tanh() + 1.0) * 0.5 * 4.0;
    let a = out["action"].f();
    for (got, want) in a.iter().zip([hand(2.0), hand(-1.0), hand(2.0)]) {
        assert!((got - want).abs() < 1e-6, "{a:?}");
    }
    assert!(
        (a[1] - 0.476_811_6).abs() < 1e-6,
        "(tanh(−1) + 1)·2 = {}",
        a[1]
    );
}

fn space(automata: Vec<usize>) -> ObsSpace {
    ObsSpace {
        features: BoxSpace::uniform(3, -1.0, 1.0),
        automata,
    }
}

fn kinds() -> [NetworkKind; 4] {
    [
        NetworkKind::Mask,
        NetworkKind::Onehot,
        NetworkKind::Separate,
        NetworkKind::None,
    ]
}

/// Random rows: features in [-1, 1], every joint automaton state at least once.
fn rows(space: &ObsSpace, rng: &mut ChaCha8Rng) -> (Vec<Vec<f32>>, Vec<Vec<u32>>) {
    let s = space.joint_automaton_states().max(1);
    let n = (2 * s).max(4);
    let features = (0..n)
        .map(|_| (0..3).map(|_| rng.random_range(-1.0f32..1.0)).collect())
        .collect();
    let automata = (0..n)
        .map(|r| {
            let mut q = r % s;
            let mut a = vec![0u32; space.automata.len()];
            for (i, size) in space.automata.iter().enumerate().rev() {
                a[i] = (q % size) as u32;
                q /= size;
            }
            a
        })
        .collect();
    (features, automata)
}

fn inputs(f: &[Vec<f32>], a: &[Vec<u32>], with_automata: bool) -> Vec<(&'static str, T)> {
    let mut v = vec![(FEATURES, T::F(vec![f.len(), 3], f.concat()))];
    if with_automata {
        let w = a[0].len();
        v.push((
            AUTOMATA,
            T::I(
                vec![a.len(), w],
                a.iter().flatten().map(|x| i64::from(*x)).collect(),
            ),
        ));
    }
    v
}

/// Every network variant, with no goal, one goal and two goals, with the Q-value, logit,
/// Gaussian and DDPG/TD3 (tanh scaled) heads: the graph's outputs equal the agent's forward pass (to the tanh
/// approximation's few ULP) and its actions exactly.
#[test]
fn every_variant_and_head_matches_the_agents_forward_pass() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for automata in [vec![], vec![3], vec![2, 3]] {
        let space = space(automata);
        for kind in kinds() {
            for act in [Activation::Tanh, Activation::Relu] {
                let net = AutoNet::new(
                    kind,
                    &space,
                    &[5, 4],
                    4,
                    act,
                    AdamConfig::default(),
                    &mut rng,
                );
                let (f, a) = rows(&space, &mut rng);
                let mut ws = AutoWorkspace::default();
                let want: Vec<Vec<f32>> = f
                    .iter()
                    .zip(&a)
                    .map(|(x, q)| net.forward_one(&mut ws, x, space.joint_index(q)).to_vec())
                    .collect();
                let (low, high) = ([-0.1f32, -0.2, -0.3, -0.4], [0.1f32, 0.2, 0.3, 0.4]);
                for head in [
                    GreedyHead::QValues(&net),
                    GreedyHead::Logits(&net),
                    GreedyHead::GaussianMean {
                        net: &net,
                        low: &low,
                        high: &high,
                    },
                    GreedyHead::TanhScaled {
                        net: &net,
                        low: &low,
                        high: &high,
                    },
                ] {
                    let what = format!("{kind:?} {act:?} {:?} {head:?}", space.automata);
                    let policy = GreedyPolicy {
                        obs_space: &space,
                        head,
                    };
                    let (g, built) = decoded(&policy);
                    let names: Vec<&str> = g.input.iter().map(|i| i.name.as_str()).collect();
                    let goals = !space.automata.is_empty();
                    assert_eq!(
                        names,
                        if goals {
                            vec![FEATURES, AUTOMATA]
                        } else {
                            vec![FEATURES]
                        }
                    );
                    if goals {
                        assert_eq!(
                            dims(&g.input[1]),
                            (
                                INT64,
                                vec!["batch".into(), space.automata.len().to_string()]
                            )
                        );
                    }
                    assert_eq!(built.parameters, net.n_params());
                    let out = eval(&g, inputs(&f, &a, goals));
                    let flat: Vec<f32> = want.concat();
                    let check = |name: &str, want: &[f32]| {
                        let got = out[name].f();
                        assert_eq!(out[name].shape(), [f.len(), 4], "{what}");
                        for (x, y) in got.iter().zip(want) {
                            assert!((x - y).abs() < 1e-5, "{what} {name}: {got:?} vs {want:?}");
                        }
                    };
                    match head {
                        GreedyHead::QValues(_) | GreedyHead::Logits(_) => {
                            let raw = if matches!(head, GreedyHead::QValues(_)) {
                                "q_values"
                            } else {
                                "logits"
                            };
                            assert_eq!(
                                g.output.iter().map(|o| o.name.as_str()).collect::<Vec<_>>(),
                                [raw, "action"]
                            );
                            assert_eq!(dims(&g.output[1]), (INT64, vec!["batch".into()]));
                            check(raw, &flat);
                            let actions: Vec<i64> = want
                                .iter()
                                .map(|r| navrl_agents::dist::argmax(r) as i64)
                                .collect();
                            assert_eq!(out["action"].i(), actions, "{what}");
                        }
                        GreedyHead::GaussianMean { .. } => {
                            let clamped: Vec<f32> = want
                                .iter()
                                .flat_map(|r| {
                                    r.iter()
                                        .zip(low.iter().zip(&high))
                                        .map(|(m, (l, h))| m.clamp(*l, *h))
                                })
                                .collect();
                            check("action", &clamped);
                        }
                        GreedyHead::TanhScaled { .. } => {
                            assert_eq!(
                                g.output.iter().map(|o| o.name.as_str()).collect::<Vec<_>>(),
                                ["action"]
                            );
                            let scaled: Vec<f32> = want
                                .iter()
                                .flat_map(|r| {
                                    r.iter().zip(low.iter().zip(&high)).map(|(z, (l, h))| {
                                        l + (z.tanh().clamp(-1.0, 1.0) + 1.0) * 0.5 * (h - l)
                                    })
                                })
                                .collect();
                            check("action", &scaled);
                        }
                    }
                }
            }
        }
    }
}

/// Masks and per-state networks really select by automaton state: a graph for `mask`,
/// `onehot` and `separate` gives different outputs for the same features in different
/// states, `none` the same; out-of-range states are clamped as the agents clamp them.
#[test]
fn the_automaton_state_selects_and_is_clamped() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let space = space(vec![2, 2]);
    for kind in kinds() {
        let net = AutoNet::new(
            kind,
            &space,
            &[4],
            2,
            Activation::Tanh,
            AdamConfig::default(),
            &mut rng,
        );
        let policy = GreedyPolicy {
            obs_space: &space,
            head: GreedyHead::QValues(&net),
        };
        let (g, _) = decoded(&policy);
        let f = vec![vec![0.3, -0.2, 0.9]; 3];
        let a = vec![vec![0, 0], vec![1, 1], vec![5, 7]];
        let out = eval(&g, inputs(&f, &a, true));
        let q = out["q_values"].f();
        assert_eq!(
            kind == NetworkKind::None,
            q[0..2] == q[2..4],
            "{kind:?} {q:?}"
        );
        // [5, 7] has joint index 17, clamped to the last state, 3 = [1, 1].
        assert_eq!(q[2..4], q[4..6], "{kind:?}");
        let uses = g.node.iter().any(|n| n.input.iter().any(|i| i == AUTOMATA));
        assert_eq!(uses, kind != NetworkKind::None, "{kind:?}");
    }
}

/// A TD3 actor with the `mask` network and two goals, as the agent builds it: the graph's
/// `action` equals the agent's greedy `act` on rows of every joint automaton state, and the
/// automaton state changes the action for the same features; with every hidden layer
/// masked and with a shared first layer.
#[test]
fn a_td3_mask_actor_with_goals_exports_its_greedy_actions() {
    for shared in [0, 1] {
        td3_mask_actor_exports_its_greedy_actions(shared);
    }
}

fn td3_mask_actor_exports_its_greedy_actions(shared_layers: usize) {
    use navrl_agents::Agent;
    use navrl_agents::ddpg::{Ddpg, DdpgConfig};
    use navrl_env::{Action, Obs, Space};
    let space = space(vec![2, 3]);
    let act_space = Space::Box(BoxSpace::new(vec![-6.39, -1.0], vec![6.39, 3.0]));
    let cfg = DdpgConfig {
        actor_hidden: vec![8, 8],
        critic_hidden: vec![8, 8],
        network: NetworkKind::Mask,
        shared_layers,
        crm: true,
        ..DdpgConfig::td3()
    };
    let mut agent = Ddpg::new(cfg, &space, &act_space, 4).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut f, a) = rows(&space, &mut rng);
    // The same features in the first two rows (joint states 0 and 1).
    f[1] = f[0].clone();
    let want: Vec<Vec<f32>> = f
        .iter()
        .zip(&a)
        .map(|(x, q)| {
            let obs = Obs {
                features: x.clone(),
                automata: q.clone(),
            };
            match agent.act(&obs, false) {
                Action::Continuous(v) => v,
                other @ Action::Discrete(_) => panic!("{other:?}"),
            }
        })
        .collect();
    assert_ne!(
        want[0], want[1],
        "the mask should select by automaton state"
    );
    let policy = agent.greedy_policy().unwrap();
    let (g, built) = decoded(&policy);
    assert!(built.has_automata);
    assert_eq!(built.parameters, agent.actor_net().n_params());
    assert!(g.node.iter().any(|n| n.input.iter().any(|i| i == AUTOMATA)));
    let out = eval(&g, inputs(&f, &a, true));
    assert_eq!(out["action"].shape(), [f.len(), 2]);
    let got = out["action"].f();
    for (x, y) in got.iter().zip(want.concat()) {
        assert!((x - y).abs() < 1e-4, "{got:?} vs {want:?}");
    }
}
