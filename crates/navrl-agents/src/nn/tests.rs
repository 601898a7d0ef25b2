//! Gradient checks (finite differences and a stored PyTorch run), initialisation, Adam,
//! clipping and save/load.

use super::*;
use crate::checkpoint::{TensorFile, TensorWriter};
use ndarray::{Array2, ArrayView2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

fn random(rows: usize, cols: usize, r: &mut ChaCha8Rng) -> Array2<f32> {
    Array2::from_shape_fn((rows, cols), |_| r.random_range(-1.0..1.0))
}

/// `L = Σ c·y` in f64.
fn loss(
    net: &Mlp,
    x: ArrayView2<'_, f32>,
    e: Option<ArrayView2<'_, f32>>,
    blocks: Option<&[usize]>,
    c: &Array2<f32>,
) -> f64 {
    let mut ws = Workspace::default();
    let y = net.forward(&mut ws, x, e, blocks);
    y.iter()
        .zip(c.iter())
        .map(|(a, b)| f64::from(*a) * f64::from(*b))
        .sum()
}

/// Checks every parameter gradient and the input (and extra input) gradients of `spec`
/// against central differences.
fn check_spec(spec: &MlpSpec, batch: usize, seed: u64) {
    let mut r = rng(seed);
    let mut net = Mlp::new(spec, &mut r);
    let x = random(batch, spec.input, &mut r);
    let e = spec.join.map(|j| random(batch, j.dim, &mut r));
    let blocks: Vec<usize> = (0..batch).map(|i| i % spec.mask_blocks).collect();
    let bl = (spec.mask_blocks > 1).then_some(blocks.as_slice());
    let c = random(batch, spec.output, &mut r);
    let mut ws = Workspace::default();
    net.forward(&mut ws, x.view(), e.as_ref().map(|a| a.view()), bl);
    net.zero_grad();
    net.backward(&mut ws, c.view());
    let analytic = net.grads().to_vec();
    let h = 1e-2f32;
    let tol = |a: f64| 3e-3 * (1.0 + a.abs());
    for (i, &ana) in analytic.iter().enumerate() {
        let orig = net.params()[i];
        net.params_mut()[i] = orig + h;
        let up = loss(&net, x.view(), e.as_ref().map(|a| a.view()), bl, &c);
        net.params_mut()[i] = orig - h;
        let down = loss(&net, x.view(), e.as_ref().map(|a| a.view()), bl, &c);
        net.params_mut()[i] = orig;
        let num = (up - down) / (2.0 * f64::from(h));
        let ana = f64::from(ana);
        assert!(
            (num - ana).abs() < tol(ana),
            "{spec:?}: param {i}: numeric {num} analytic {ana}"
        );
    }
    let xg = ws.input_grad().to_owned();
    for idx in 0..x.len() {
        let (row, col) = (idx / spec.input, idx % spec.input);
        let mut xp = x.clone();
        xp[[row, col]] += h;
        let up = loss(&net, xp.view(), e.as_ref().map(|a| a.view()), bl, &c);
        xp[[row, col]] -= 2.0 * h;
        let down = loss(&net, xp.view(), e.as_ref().map(|a| a.view()), bl, &c);
        let num = (up - down) / (2.0 * f64::from(h));
        let ana = f64::from(xg[[row, col]]);
        assert!(
            (num - ana).abs() < tol(ana),
            "input grad {row},{col}: {num} vs {ana}"
        );
    }
    if let (Some(j), Some(e)) = (spec.join, e.as_ref()) {
        let eg = ws.extra_grad(j).to_owned();
        for row in 0..batch {
            for col in 0..j.dim {
                let mut ep = e.clone();
                ep[[row, col]] += h;
                let up = loss(&net, x.view(), Some(ep.view()), bl, &c);
                ep[[row, col]] -= 2.0 * h;
                let down = loss(&net, x.view(), Some(ep.view()), bl, &c);
                let num = (up - down) / (2.0 * f64::from(h));
                let ana = f64::from(eg[[row, col]]);
                assert!(
                    (num - ana).abs() < tol(ana),
                    "extra grad {row},{col}: {num} vs {ana}"
                );
            }
        }
    }
}

#[test]
fn linear_layer_matches_finite_differences() {
    check_spec(&MlpSpec::new(4, &[], 3, Activation::Identity), 5, 1);
}

#[test]
fn tanh_layers_match_finite_differences() {
    check_spec(&MlpSpec::new(3, &[7, 5], 2, Activation::Tanh), 4, 2);
}

#[test]
fn relu_layers_match_finite_differences() {
    check_spec(&MlpSpec::new(3, &[6, 6], 2, Activation::Relu), 4, 3);
}

#[test]
fn masked_layers_match_finite_differences() {
    let mut spec = MlpSpec::new(3, &[6, 9], 2, Activation::Tanh);
    spec.mask_blocks = 3;
    check_spec(&spec, 6, 4);
}

#[test]
fn joined_input_matches_finite_differences() {
    let mut spec = MlpSpec::new(4, &[6, 5], 1, Activation::Tanh);
    spec.join = Some(Join { layer: 1, dim: 2 });
    check_spec(&spec, 3, 5);
}

#[test]
fn input_join_matches_finite_differences() {
    // The action joined at the first layer, as SB3's critics take it; plain and masked.
    let mut spec = MlpSpec::new(4, &[6, 5], 1, Activation::Tanh);
    spec.join = Some(Join { layer: 0, dim: 2 });
    check_spec(&spec, 3, 21);
    let mut masked = MlpSpec::new(3, &[6, 9], 2, Activation::Tanh);
    masked.join = Some(Join { layer: 0, dim: 2 });
    masked.mask_blocks = 3;
    check_spec(&masked, 6, 22);
    compare_block_and_dense(&masked, 10, 23, false);
}

#[test]
fn input_join_equals_concatenated_input() {
    // Joining at layer 0 is the plain network on `[x | extra]`, the same parameters.
    let mut spec = MlpSpec::new(3, &[8, 8], 1, Activation::Relu);
    spec.join = Some(Join { layer: 0, dim: 2 });
    let mut r = rng(24);
    let joined = Mlp::new(&spec, &mut r);
    let mut plain = Mlp::new(&MlpSpec::new(5, &[8, 8], 1, Activation::Relu), &mut r);
    plain.params_mut().copy_from_slice(joined.params());
    let (x, e) = (random(7, 3, &mut r), random(7, 2, &mut r));
    let xe = ndarray::concatenate(ndarray::Axis(1), &[x.view(), e.view()]).unwrap();
    let (mut w1, mut w2) = (Workspace::default(), Workspace::default());
    let a = joined
        .forward(&mut w1, x.view(), Some(e.view()), None)
        .to_owned();
    let b = plain.forward(&mut w2, xe.view(), None, None).to_owned();
    assert_eq!(a, b);
}

#[test]
fn mask_zeroes_other_blocks_and_their_gradients() {
    let mut spec = MlpSpec::new(2, &[4, 4], 1, Activation::Tanh);
    spec.mask_blocks = 2;
    let mut r = rng(6);
    let mut net = Mlp::new(&spec, &mut r);
    let mut ws = Workspace::default();
    let x = random(1, 2, &mut r);
    net.forward(&mut ws, x.view(), None, Some(&[1]));
    let h0 = ws.hidden(0);
    assert_eq!(&h0.as_slice().unwrap()[..2], &[0.0, 0.0]);
    assert!(h0[[0, 2]] != 0.0 && h0[[0, 3]] != 0.0);
    net.zero_grad();
    net.backward(&mut ws, Array2::ones((1, 1)).view());
    // Layer 0's weights into units 0 and 1 (rows 0, 1 of W, 2 inputs each) get no gradient.
    assert!(net.grads()[..4].iter().all(|g| *g == 0.0));
    assert!(net.grads()[4..8].iter().any(|g| *g != 0.0));
}

/// What the dense reference computes: output, parameter gradients, input and extra-input
/// gradients.
struct DenseOut {
    y: Array2<f32>,
    grads: Vec<f32>,
    x_grad: Array2<f32>,
    extra_grad: Option<Array2<f32>>,
}

/// The masked network as `Mlp` computed it before the block path: full dense products,
/// the 0/1 mask multiplied into every hidden layer's output and into its `dL/dz` (the same
/// ndarray calls in the same order, so the comparison below can be exact).
fn dense_masked_reference(
    net: &Mlp,
    x: ArrayView2<'_, f32>,
    extra: Option<ArrayView2<'_, f32>>,
    blocks: &[usize],
    dout: ArrayView2<'_, f32>,
) -> DenseOut {
    use ndarray::linalg::general_mat_mul;
    use ndarray::{Axis, s};
    let spec = net.spec();
    let n = x.nrows();
    let n_layers = spec.n_layers();
    let act = |z: f32| match spec.activation {
        Activation::Tanh => fast_tanh(z),
        Activation::Relu => z.max(0.0),
        Activation::Identity => z,
    };
    let dact = |y: f32| match spec.activation {
        Activation::Tanh => 1.0 - y * y,
        Activation::Relu => f32::from(u8::from(y > 0.0)),
        Activation::Identity => 1.0,
    };
    let mask = |a: &mut Array2<f32>| {
        let size = a.ncols() / spec.mask_blocks;
        for (mut row, q) in a.rows_mut().into_iter().zip(blocks) {
            let row = row.as_slice_mut().unwrap();
            row[..q * size].fill(0.0);
            row[(q + 1) * size..].fill(0.0);
        }
    };
    let mut offsets = Vec::new();
    let mut off = 0;
    for l in 0..n_layers {
        let (i, o) = (spec.layer_in(l), spec.layer_out(l));
        offsets.push((off, off + i * o, i, o));
        off += o * (i + 1);
    }
    let p = net.params();
    let weight = |l: usize| {
        let (w, b, i, o) = offsets[l];
        ArrayView2::from_shape((o, i), &p[w..b]).unwrap()
    };
    let mut inputs: Vec<Array2<f32>> = Vec::new();
    let mut outs: Vec<Array2<f32>> = Vec::new();
    for l in 0..n_layers {
        let (_, b, i, o) = offsets[l];
        let mut inp = Array2::<f32>::zeros((n, i));
        let base = if l == 0 {
            spec.input
        } else {
            spec.hidden[l - 1]
        };
        if l == 0 {
            inp.slice_mut(s![.., ..base]).assign(&x);
        } else {
            inp.slice_mut(s![.., ..base]).assign(&outs[l - 1]);
        }
        if let (Some(j), Some(e)) = (spec.join, extra)
            && j.layer == l
        {
            inp.slice_mut(s![.., base..]).assign(&e);
        }
        let mut out = Array2::<f32>::zeros((n, o));
        if n == 1 {
            for j in 0..o {
                let acc: f32 = inp
                    .row(0)
                    .iter()
                    .zip(weight(l).row(j))
                    .map(|(a, b)| a * b)
                    .sum();
                out[[0, j]] = acc + p[b + j];
            }
        } else {
            for mut row in out.rows_mut() {
                row.as_slice_mut().unwrap().copy_from_slice(&p[b..b + o]);
            }
            general_mat_mul(1.0, &inp, &weight(l).t(), 1.0, &mut out);
        }
        if l + 1 < n_layers {
            out.mapv_inplace(act);
            if spec.is_masked(l) {
                mask(&mut out);
            }
        }
        inputs.push(inp);
        outs.push(out);
    }
    let mut grads = vec![0.0f32; p.len()];
    let mut dinputs: Vec<Array2<f32>> = vec![Array2::zeros((0, 0)); n_layers];
    for l in (0..n_layers).rev() {
        let (w, b, i, o) = offsets[l];
        let mut dz = if l + 1 == n_layers {
            dout.to_owned()
        } else {
            let mut dz = dinputs[l + 1].slice(s![.., ..o]).to_owned();
            ndarray::Zip::from(&mut dz)
                .and(&outs[l])
                .for_each(|d, y| *d *= dact(*y));
            if spec.is_masked(l) {
                mask(&mut dz);
            }
            dz
        };
        let dz = dz.view_mut();
        let (gw, gb) = grads[w..b + o].split_at_mut(i * o);
        let mut gw = ndarray::ArrayViewMut2::from_shape((o, i), gw).unwrap();
        general_mat_mul(1.0, &dz.t(), &inputs[l], 1.0, &mut gw);
        for (g, col) in gb.iter_mut().zip(dz.axis_iter(Axis(1))) {
            *g += col.sum();
        }
        let mut dx = Array2::<f32>::zeros((n, i));
        general_mat_mul(1.0, &dz, &weight(l), 0.0, &mut dx);
        dinputs[l] = dx;
    }
    let extra_grad = spec.join.map(|j| {
        let d = &dinputs[j.layer];
        d.slice(s![.., d.ncols() - j.dim..]).to_owned()
    });
    DenseOut {
        y: outs.pop().unwrap(),
        grads,
        x_grad: dinputs[0].slice(s![.., ..spec.input]).to_owned(),
        extra_grad,
    }
}

/// Runs the block path and the dense reference on the same random batch; `exact` asks for
/// bit-identical results, otherwise a relative tolerance of 1e-5.
fn compare_block_and_dense(spec: &MlpSpec, batch: usize, seed: u64, exact: bool) {
    let mut r = rng(seed);
    let mut net = Mlp::new(spec, &mut r);
    let x = random(batch, spec.input, &mut r);
    let e = spec.join.map(|j| random(batch, j.dim, &mut r));
    let blocks: Vec<usize> = (0..batch)
        .map(|_| r.random_range(0..spec.mask_blocks))
        .collect();
    let dout = random(batch, spec.output, &mut r);
    let want = dense_masked_reference(
        &net,
        x.view(),
        e.as_ref().map(|a| a.view()),
        &blocks,
        dout.view(),
    );
    let mut ws = Workspace::default();
    // Twice through one workspace: a reused workspace gives the same numbers.
    for _ in 0..2 {
        let y = net
            .forward(
                &mut ws,
                x.view(),
                e.as_ref().map(|a| a.view()),
                Some(&blocks),
            )
            .to_owned();
        net.zero_grad();
        net.backward(&mut ws, dout.view());
        let same = |a: f32, b: f32, what: &str| {
            if exact {
                assert!(a == b, "{what}: {a} vs {b}");
            } else {
                assert!(
                    (a - b).abs() <= 1e-5 * (1.0 + b.abs()),
                    "{what}: {a} vs {b}"
                );
            }
        };
        for (a, b) in y.iter().zip(&want.y) {
            same(*a, *b, "output");
        }
        for (i, (a, b)) in net.grads().iter().zip(&want.grads).enumerate() {
            same(*a, *b, &format!("grad {i}"));
        }
        for (a, b) in ws.input_grad().iter().zip(&want.x_grad) {
            same(*a, *b, "input grad");
        }
        if let (Some(j), Some(eg)) = (spec.join, want.extra_grad.as_ref()) {
            for (a, b) in ws.extra_grad(j).iter().zip(eg) {
                same(*a, *b, "extra grad");
            }
        }
        // Weights outside every row's block get exactly zero gradient, as before.
        let zero_w = want.grads.iter().filter(|g| **g == 0.0).count();
        assert_eq!(zero_w, net.grads().iter().filter(|g| **g == 0.0).count());
    }
}

#[test]
fn block_path_equals_dense_masked_computation_bit_for_bit() {
    // The three-colour networks: 10 features, 5 automaton states × 64 units, PPO's tanh policy (6
    // actions) and value head, DQN's ReLU Q-net; training batches and batch-1 acting.
    for (act, output) in [
        (Activation::Tanh, 6),
        (Activation::Tanh, 1),
        (Activation::Relu, 6),
    ] {
        let mut spec = MlpSpec::new(10, &[320, 320], output, act);
        spec.mask_blocks = 5;
        for (batch, seed) in [(64, 11), (1, 12), (7, 13)] {
            compare_block_and_dense(&spec, batch, seed, true);
        }
    }
}

#[test]
fn block_path_equals_dense_masked_computation_with_join_and_odd_sizes() {
    let mut spec = MlpSpec::new(4, &[9, 6, 12], 2, Activation::Tanh);
    spec.mask_blocks = 3;
    compare_block_and_dense(&spec, 10, 14, true);
    // A joined input adds a second product per block (summed separately): equal to
    // rounding, not bit for bit.
    spec.join = Some(Join { layer: 2, dim: 3 });
    compare_block_and_dense(&spec, 10, 15, false);
    compare_block_and_dense(&spec, 1, 16, false);
    // Only one block in use.
    let mut one = MlpSpec::new(3, &[8], 2, Activation::Relu);
    one.mask_blocks = 4;
    compare_block_and_dense(&one, 1, 17, true);
}

#[test]
fn block_path_with_a_shared_trunk_equals_the_dense_computation_masked_above_it() {
    // One or two shared layers (widths need not divide by the blocks), then masked ones;
    // the shared layers' gradients are summed group by group, so equal to rounding.
    for (hidden, shared, join) in [
        (vec![7, 6], 1, None),
        (vec![5, 9, 6], 1, Some(Join { layer: 1, dim: 2 })),
        (vec![5, 7, 9], 2, Some(Join { layer: 0, dim: 3 })),
        (vec![10, 12, 6], 1, Some(Join { layer: 2, dim: 1 })),
    ] {
        let mut spec = MlpSpec::new(4, &hidden, 3, Activation::Tanh);
        spec.mask_blocks = 3;
        spec.mask_shared = shared;
        spec.join = join;
        for (batch, seed) in [(12, 21), (1, 22), (5, 23)] {
            compare_block_and_dense(&spec, batch, seed, false);
        }
    }
}

#[test]
fn a_shared_trunk_learns_from_every_block_and_the_blocks_above_it_stay_apart() {
    let mut spec = MlpSpec::new(3, &[4, 6], 2, Activation::Tanh);
    spec.mask_blocks = 2;
    spec.mask_shared = 1;
    let mut r = rng(31);
    let mut net = Mlp::new(&spec, &mut r);
    let x = random(1, 3, &mut r);
    let mut ws = Workspace::default();
    // A row of block 1 alone: every trunk weight gets a gradient; block 0's units of the
    // masked layer get none.
    net.forward(&mut ws, x.view(), None, Some(&[1]));
    net.zero_grad();
    net.backward(&mut ws, Array2::ones((1, 2)).view());
    let g = net.grads();
    let trunk = 4 * (3 + 1);
    assert!(g[..trunk].iter().all(|v| *v != 0.0), "{:?}", &g[..trunk]);
    let masked_w = &g[trunk..trunk + 6 * 4];
    assert!(masked_w[..3 * 4].iter().all(|v| *v == 0.0));
    assert!(masked_w[3 * 4..].iter().all(|v| *v != 0.0));
    // The probe copy shows the whole trunk and block 1 of the masked layer.
    let h0 = ws.hidden(0);
    assert!(h0.iter().all(|v| *v != 0.0));
    let h1 = ws.hidden(1);
    assert!(h1.row(0).iter().take(3).all(|v| *v == 0.0));
    // The live ranges: the trunk and the first masked layer are live whole (its input is
    // the whole trunk), nothing is dead.
    let all = 0..net.params().len();
    assert_eq!(net.live(), std::slice::from_ref(&all));
}

#[test]
fn block_fan_in_init_gives_each_block_the_bound_of_its_own_network() {
    let mut spec = MlpSpec::new(3, &[12, 12], 2, Activation::Relu);
    spec.mask_blocks = 3;
    spec.join = Some(Join { layer: 1, dim: 2 });
    let dense = Mlp::new(&spec, &mut rng(41));
    let mut block = dense.clone();
    block.init_block_fan_in();
    let (p, q) = (dense.params(), block.params());
    let layout = dense.tensor_layout();
    let max = |v: &[f32]| v.iter().fold(0.0f32, |m, x| m.max(x.abs()));
    for (l, fan_in, block_fan_in) in [(0, 3, 3), (1, 14, 6), (2, 12, 4)] {
        let (_, shape, w) = &layout[2 * l];
        let (_, bshape, b) = &layout[2 * l + 1];
        let end = b + bshape[0];
        let c = (fan_in as f32 / block_fan_in as f32).sqrt();
        for (x, y) in p[*w..end].iter().zip(&q[*w..end]) {
            assert!((x * c - y).abs() <= 1e-6 * y.abs().max(1.0), "layer {l}");
        }
        // The same draws, now within ±1/√(block fan-in) and filling it.
        let bound = 1.0 / (block_fan_in as f32).sqrt();
        let m = max(&q[*w..*w + shape[0] * shape[1]]);
        assert!(
            m <= bound + 1e-6 && m > 0.8 * bound,
            "layer {l}: {m} vs {bound}"
        );
    }
    // Without a mask nothing changes.
    let plain = Mlp::new(&MlpSpec::new(3, &[4], 2, Activation::Relu), &mut rng(42));
    let mut same = plain.clone();
    same.init_block_fan_in();
    assert_eq!(plain.params(), same.params());
}

#[test]
#[should_panic(expected = "leave none")]
fn sharing_every_hidden_layer_is_refused() {
    let mut spec = MlpSpec::new(3, &[4], 2, Activation::Tanh);
    spec.mask_blocks = 2;
    spec.mask_shared = 1;
    Mlp::new(&spec, &mut rng(1));
}

#[test]
fn batch_one_path_equals_batched_path() {
    let mut r = rng(7);
    let net = Mlp::new(&MlpSpec::new(5, &[16, 16], 3, Activation::Relu), &mut r);
    let x = random(4, 5, &mut r);
    let mut ws = Workspace::default();
    let all = net.forward(&mut ws, x.view(), None, None).to_owned();
    let mut ws1 = Workspace::default();
    for i in 0..4 {
        let one = net.forward(&mut ws1, x.slice(ndarray::s![i..=i, ..]), None, None);
        for (a, b) in one.iter().zip(all.row(i)) {
            assert!((a - b).abs() < 1e-5);
        }
    }
}

#[derive(serde::Deserialize)]
struct TorchCase {
    name: String,
    input: usize,
    hidden: Vec<usize>,
    output: usize,
    activation: String,
    join_dim: usize,
    blocks: usize,
    params: Vec<f64>,
    x: Vec<f64>,
    extra: Vec<f64>,
    block_of_row: Vec<usize>,
    coef: Vec<f64>,
    y: Vec<f64>,
    grads: Vec<f64>,
    x_grad: Vec<f64>,
    extra_grad: Vec<f64>,
}

#[derive(serde::Deserialize)]
struct TorchFixture {
    cases: Vec<TorchCase>,
}

fn mat(v: &[f64], cols: usize) -> Array2<f32> {
    Array2::from_shape_vec(
        (v.len() / cols, cols),
        v.iter().map(|x| *x as f32).collect(),
    )
    .unwrap()
}

fn close(a: f32, b: f64, what: &str) {
    assert!(
        (f64::from(a) - b).abs() < 1e-4 * (1.0 + b.abs()),
        "{what}: navrl {a} torch {b}"
    );
}

#[test]
fn whole_network_gradients_match_pytorch() {
    let fx: TorchFixture =
        serde_json::from_str(include_str!("../../tests/fixtures/torch_mlp.json")).unwrap();
    assert_eq!(fx.cases.len(), 2);
    for c in &fx.cases {
        let act = if c.activation == "tanh" {
            Activation::Tanh
        } else {
            Activation::Relu
        };
        let mut spec = MlpSpec::new(c.input, &c.hidden, c.output, act);
        spec.mask_blocks = c.blocks;
        if c.join_dim > 0 {
            spec.join = Some(Join {
                layer: 1,
                dim: c.join_dim,
            });
        }
        let mut net = Mlp::new(&spec, &mut rng(0));
        assert_eq!(net.params().len(), c.params.len(), "{}", c.name);
        for (p, v) in net.params_mut().iter_mut().zip(&c.params) {
            *p = *v as f32;
        }
        let x = mat(&c.x, c.input);
        let e = (c.join_dim > 0).then(|| mat(&c.extra, c.join_dim));
        let bl = (c.blocks > 1).then_some(c.block_of_row.as_slice());
        let mut ws = Workspace::default();
        let y = net
            .forward(&mut ws, x.view(), e.as_ref().map(|a| a.view()), bl)
            .to_owned();
        for (a, b) in y.iter().zip(&c.y) {
            close(*a, *b, &format!("{} output", c.name));
        }
        net.zero_grad();
        net.backward(&mut ws, mat(&c.coef, c.output).view());
        for (i, (a, b)) in net.grads().iter().zip(&c.grads).enumerate() {
            close(*a, *b, &format!("{} grad {i}", c.name));
        }
        for (a, b) in ws.input_grad().iter().zip(&c.x_grad) {
            close(*a, *b, &format!("{} input grad", c.name));
        }
        if let Some(j) = spec.join {
            for (a, b) in ws.extra_grad(j).iter().zip(&c.extra_grad) {
                close(*a, *b, &format!("{} extra grad", c.name));
            }
        }
    }
}

#[test]
fn orthogonal_rows_or_columns_are_orthonormal_times_gain() {
    for (rows, cols) in [(8, 3), (3, 8), (5, 5)] {
        let g = 2f64.sqrt();
        let w = orthogonal(rows, cols, g, &mut rng(8));
        let w = Array2::from_shape_vec((rows, cols), w).unwrap();
        let gram = if rows >= cols {
            w.t().dot(&w)
        } else {
            w.dot(&w.t())
        };
        for ((i, j), v) in gram.indexed_iter() {
            let want = if i == j { 2.0 } else { 0.0 };
            assert!((v - want).abs() < 1e-4, "{rows}x{cols} [{i},{j}] = {v}");
        }
    }
}

#[test]
fn adam_matches_pytorch_formula() {
    let cfg = AdamConfig {
        beta1: 0.9,
        beta2: 0.99,
        eps: 1e-5,
    };
    let mut p = vec![0.5f32];
    let mut adam = Adam::new(cfg, 1);
    let (lr, g1, g2) = (0.01f64, 0.2f64, -0.1f64);
    adam.step(&mut p, &[g1 as f32], lr);
    adam.step(&mut p, &[g2 as f32], lr);
    // By hand, in f64.
    let mut want = 0.5f64;
    let (mut m, mut v) = (0.0, 0.0);
    for (t, g) in [(1, g1), (2, g2)] {
        m = 0.9 * m + 0.1 * g;
        v = 0.99 * v + 0.01 * g * g;
        let denom = v.sqrt() / (1.0 - 0.99f64.powi(t)).sqrt() + 1e-5;
        want -= lr / (1.0 - 0.9f64.powi(t)) * m / denom;
    }
    assert!((f64::from(p[0]) - want).abs() < 1e-6, "{} vs {want}", p[0]);
    assert_eq!(adam.steps(), 2);
}

#[test]
fn clipping_scales_to_the_global_norm() {
    let mut a = vec![3.0f32, 0.0];
    let mut b = vec![4.0f32];
    let n = clip_grad_norm(&mut [&mut a, &mut b], 1.0);
    assert!((n - 5.0).abs() < 1e-9);
    let after = (a[0] * a[0] + b[0] * b[0]).sqrt();
    assert!((after - 1.0).abs() < 1e-5);
    let mut c = vec![0.1f32];
    clip_grad_norm(&mut [&mut c], 1.0);
    assert_eq!(c[0], 0.1);
}

#[test]
fn save_and_load_round_trip_weights_and_moments() {
    let spec = MlpSpec::new(3, &[4], 2, Activation::Tanh);
    let mut net = Mlp::new(&spec, &mut rng(9));
    let mut adam = Adam::new(AdamConfig::default(), net.params().len());
    net.grads_mut().fill(0.3);
    let (p, g) = net.params_and_grads();
    adam.step(p, g, 1e-3);
    let dir = std::env::temp_dir().join(format!("navrl-nn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("net.safetensors");
    let mut w = TensorWriter::new();
    save_mlp(&mut w, "q", &net, Some(&adam));
    w.write(&path).unwrap();
    let mut other = Mlp::new(&spec, &mut rng(10));
    let mut adam2 = Adam::new(AdamConfig::default(), other.params().len());
    let f = TensorFile::read(&path).unwrap();
    assert_eq!(f.shape("q.layers.0.weight"), Some(vec![4, 3]));
    load_mlp(&f, "q", &mut other, Some(&mut adam2)).unwrap();
    assert_eq!(other.params(), net.params());
    assert_eq!(adam2.moments(), adam.moments());
    assert_eq!(adam2.steps(), 1);
    // A network of another shape is refused with the tensor's name.
    let mut wrong = Mlp::new(&MlpSpec::new(3, &[5], 2, Activation::Tanh), &mut rng(0));
    let err = load_mlp(&f, "q", &mut wrong, None).unwrap_err().to_string();
    assert!(
        err.contains("q.layers.0.weight") && err.contains("shape"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn fast_tanh_is_accurate() {
    let mut worst = 0.0f64;
    for i in -20_000..=20_000 {
        let x = i as f32 * 1e-3;
        let err = (f64::from(fast_tanh(x)) - f64::from(x).tanh()).abs();
        worst = worst.max(err);
    }
    assert!(worst < 1e-6, "max error {worst}");
    assert_eq!(fast_tanh(100.0), fast_tanh(7.905_311));
    assert!(fast_tanh(100.0) <= 1.0 && fast_tanh(-100.0) >= -1.0);
}

#[test]
fn live_ranges_hold_every_gradient_a_masked_net_can_get() {
    for (hidden, blocks, join, shared) in [
        (vec![6, 6, 6], 3, Some(Join { layer: 1, dim: 2 }), 0),
        (vec![8, 8], 4, Some(Join { layer: 0, dim: 1 }), 0),
        (vec![4], 2, None, 0),
        (vec![5, 5], 1, None, 0),
        (vec![5, 6, 6], 3, Some(Join { layer: 1, dim: 2 }), 1),
    ] {
        let mut spec = MlpSpec::new(3, &hidden, 2, Activation::Relu);
        spec.mask_blocks = blocks;
        spec.join = join;
        spec.mask_shared = shared;
        let mut r = rng(11);
        let mut net = Mlp::new(&spec, &mut r);
        let total = net.params().len();
        let live = net.live().to_vec();
        // Sorted, disjoint, inside the parameters.
        assert!(live.windows(2).all(|w| w[0].end < w[1].start), "{live:?}");
        assert!(live.last().unwrap().end <= total);
        let n_live: usize = live.iter().map(ExactSizeIterator::len).sum();
        // Dead: the cross-block weights of each masked layer after a masked layer.
        let dead: usize = (shared + 1..hidden.len())
            .map(|l| hidden[l] * hidden[l - 1] * (blocks - 1) / blocks)
            .sum();
        assert_eq!(n_live, total - dead, "{hidden:?} / {blocks}");
        // Every gradient of a batch over all blocks falls in the live ranges.
        let batch = 4 * blocks;
        let x = random(batch, 3, &mut r);
        let e = join.map(|j| random(batch, j.dim, &mut r));
        let b: Vec<usize> = (0..batch).map(|i| i % blocks).collect();
        let mut ws = Workspace::default();
        net.forward(
            &mut ws,
            x.view(),
            e.as_ref().map(|a| a.view()),
            (blocks > 1).then_some(b.as_slice()),
        );
        net.zero_grad();
        net.backward(&mut ws, random(batch, 2, &mut r).view());
        for (i, g) in net.grads().iter().enumerate() {
            if !live.iter().any(|rg| rg.contains(&i)) {
                assert_eq!(*g, 0.0, "parameter {i} outside the live ranges");
            }
        }
    }
}

#[test]
fn adam_on_ranges_matches_the_full_step_where_the_rest_never_had_a_gradient() {
    let n = 10;
    let mut full = Adam::new(AdamConfig::default(), n);
    let mut part = Adam::new(AdamConfig::default(), n);
    let mut p1: Vec<f32> = (0..n).map(|i| i as f32 * 0.1).collect();
    let mut p2 = p1.clone();
    let ranges = [1..3, 6..9];
    for t in 0..5 {
        let g: Vec<f32> = (0..n)
            .map(|i| {
                if ranges.iter().any(|r| r.contains(&i)) {
                    (i + t) as f32 * 0.01 - 0.03
                } else {
                    0.0
                }
            })
            .collect();
        full.step(&mut p1, &g, 1e-2);
        part.step_ranges(&mut p2, &g, 1e-2, &ranges);
    }
    assert_eq!(p1, p2);
    assert_eq!(full.moments(), part.moments());
    assert_eq!(full.steps(), part.steps());
}
