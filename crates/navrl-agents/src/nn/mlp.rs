//! [`Mlp`]: a multilayer perceptron with explicit forward and backward passes.
//!
//! Layer `l` computes `z = x·Wᵀ + b` with `W` of shape `[out, in]` (PyTorch's layout, so a
//! saved weight opens in PyTorch as `nn.Linear.weight`), then, on hidden layers, an
//! activation `h = act(z)` and optionally the automaton **block mask**: the layer's units are
//! split into `mask_blocks` equal blocks and every unit outside the row's block is multiplied
//! by 0 (the report's design: one block of `hidden_size` units per automaton state). With
//! `mask_shared = k` the first `k` hidden layers are not masked: a trunk shared by every
//! block, under blocks that are masked as before. The output layer is linear. A second input (a critic's action) can **join** at the input of
//! any layer `k`: layer `k` then reads `[h_{k-1} | extra]` (`[x | extra]` for `k = 0`).
//!
//! Shapes: inputs `[batch, input]`, extra `[batch, join.dim]`, outputs `[batch, output]`.
//! Parameters live in one flat `Vec<f32>` (per layer: weight, then bias), and gradients in a
//! parallel one, so that optimisers, clipping, Polyak averaging and checkpoints are loops over
//! a slice. Activations and gradients live in a [`Workspace`] that the caller keeps: one per
//! batch size in use (acting, training), grown on first use and reused afterwards, so a
//! forward or backward pass allocates nothing of ours (matrixmultiply's packing buffers
//! are its own business).
//!
//! Cost per forward pass: `Σ_l batch·in_l·out_l` multiply-adds; backward about twice that.
//! Batch-1 passes use a plain matrix–vector loop, which beats the general GEMM at that size.
//!
//! **Masked networks compute only the active blocks.** A row in block `q` reads and writes
//! only block `q` of every hidden layer, so the forward and backward passes group the batch's
//! rows by block (a stable counting sort kept in the [`Workspace`]) and multiply each group by
//! its block of each weight matrix: the first layer's block rows, the middle layers' diagonal
//! blocks, the output layer's block columns (its bias is shared by all blocks). With `S`
//! blocks of width `h` that is `h²` per row for a middle layer instead of `(S·h)²`. The
//! result is the dense product with the mask applied, term for term: the products skipped
//! are exact zeros, the remaining ones are summed in the same order, and weights outside a
//! row's block get exactly the zero gradient they got from the dense computation (Adam sees
//! the same gradients). The tests compare both paths bit for bit. A shared layer multiplies
//! each group by the whole layer; its gradients, summed group by group, equal the dense
//! ones to rounding.
//!
//! ```
//! use navrl_agents::nn::{Activation, Mlp, MlpSpec, Workspace};
//! use ndarray::Array2;
//! use rand::SeedableRng;
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let mut net = Mlp::new(&MlpSpec::new(3, &[16, 16], 2, Activation::Tanh), &mut rng);
//! let mut ws = Workspace::default();
//! let x = Array2::<f32>::ones((5, 3));
//! let y = net.forward(&mut ws, x.view(), None, None).to_owned();
//! assert_eq!(y.dim(), (5, 2));
//! net.zero_grad();
//! net.backward(&mut ws, Array2::<f32>::ones((5, 2)).view());
//! assert!(net.grads().iter().any(|g| *g != 0.0));
//! ```

use ndarray::{Array2, ArrayView2, ArrayViewMut2, Axis, s};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// A hidden layer's nonlinearity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// `tanh(z)`: SB3's default for PPO.
    #[default]
    Tanh,
    /// `max(z, 0)`: SB3's default for DQN.
    Relu,
    /// `z` (no nonlinearity).
    Identity,
}

impl Activation {
    #[inline]
    fn apply(self, z: f32) -> f32 {
        match self {
            Activation::Tanh => fast_tanh(z),
            Activation::Relu => z.max(0.0),
            Activation::Identity => z,
        }
    }

    /// The derivative expressed through the output `y = act(z)`.
    #[inline]
    fn derivative_from_output(self, y: f32) -> f32 {
        match self {
            Activation::Tanh => 1.0 - y * y,
            Activation::Relu => {
                if y > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
            Activation::Identity => 1.0,
        }
    }
}

/// `tanh` as a rational function (the 13/6 minimax approximation Eigen uses for `f32`),
/// accurate to a few ULP and several times faster than libm's `tanhf`, which dominated the
/// profile of PPO on CartPole. (Plain multiply-adds: `mul_add` without a target FMA feature
/// becomes a slow library call.)
#[inline]
pub fn fast_tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    let x = x.clamp(-CLAMP, CLAMP);
    if x.abs() < 0.0004 {
        return x;
    }
    let x2 = x * x;
    let p = x2 * -2.760_768_5e-16 + 2.000_188e-13;
    let p = x2 * p + -8.604_672e-11;
    let p = x2 * p + 5.122_297e-8;
    let p = x2 * p + 1.485_722_4e-5;
    let p = x2 * p + 6.372_619_3e-4;
    let p = x2 * p + 4.893_524_6e-3;
    let q = x2 * 1.198_258_4e-6 + 1.185_347_1e-4;
    let q = x2 * q + 2.268_434_6e-3;
    let q = x2 * q + 4.893_525e-3;
    x * p / q
}

/// A second input joined to the input of layer `layer` (0 = the network's input), `dim`
/// columns wide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Join {
    /// The layer whose input gains the extra columns (0 = the first linear layer, 1 = the
    /// second).
    pub layer: usize,
    /// Width of the extra input.
    pub dim: usize,
}

/// The shape of an [`Mlp`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct MlpSpec {
    /// Width of the input.
    pub input: usize,
    /// Widths of the hidden layers.
    pub hidden: Vec<usize>,
    /// Width of the (linear) output.
    pub output: usize,
    /// The hidden layers' nonlinearity.
    pub activation: Activation,
    /// An optional second input (critics).
    pub join: Option<Join>,
    /// Number of mask blocks each masked hidden layer is split into (1 = no mask). Every
    /// masked hidden width must be a multiple of it.
    pub mask_blocks: usize,
    /// With `mask_blocks > 1`: how many leading hidden layers are shared by every block (not
    /// masked, a trunk that every row trains), fewer than the hidden layers. 0 (the default)
    /// masks every hidden layer.
    #[serde(default)]
    pub mask_shared: usize,
}

impl MlpSpec {
    /// A plain MLP: no join, no mask.
    pub fn new(input: usize, hidden: &[usize], output: usize, activation: Activation) -> Self {
        Self {
            input,
            hidden: hidden.to_vec(),
            output,
            activation,
            join: None,
            mask_blocks: 1,
            mask_shared: 0,
        }
    }

    /// Whether layer `l` is a hidden layer split into mask blocks.
    pub fn is_masked(&self, l: usize) -> bool {
        self.mask_blocks > 1 && l >= self.mask_shared && l < self.hidden.len()
    }

    /// Number of linear layers.
    pub fn n_layers(&self) -> usize {
        self.hidden.len() + 1
    }

    /// Input width of layer `l` (including joined columns).
    pub fn layer_in(&self, l: usize) -> usize {
        let base = if l == 0 {
            self.input
        } else {
            self.hidden[l - 1]
        };
        base + self.join.filter(|j| j.layer == l).map_or(0, |j| j.dim)
    }

    /// Output width of layer `l`.
    pub fn layer_out(&self, l: usize) -> usize {
        if l < self.hidden.len() {
            self.hidden[l]
        } else {
            self.output
        }
    }

    /// Total number of parameters.
    pub fn n_params(&self) -> usize {
        (0..self.n_layers())
            .map(|l| self.layer_out(l) * (self.layer_in(l) + 1))
            .sum()
    }
}

/// Where one layer's parameters sit in the flat vector.
#[derive(Debug, Clone, Copy)]
struct Layout {
    w: usize,
    b: usize,
    n_in: usize,
    n_out: usize,
}

/// A multilayer perceptron (see the module doc).
#[derive(Debug, Clone)]
pub struct Mlp {
    spec: MlpSpec,
    layout: Vec<Layout>,
    params: Vec<f32>,
    grads: Vec<f32>,
    /// The parameter ranges a gradient can reach ([`Mlp::live`]), sorted and disjoint.
    live: Vec<std::ops::Range<usize>>,
}

/// Activations and gradients of one [`Mlp`] for one batch, kept by the caller and reused.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    rows: usize,
    /// Width of the network's own input (`inputs[0]` also holds a join at layer 0).
    input: usize,
    /// Input of each layer, `[cap, in_l]`.
    inputs: Vec<Array2<f32>>,
    /// Output of each layer (after activation and mask), `[cap, out_l]`.
    outs: Vec<Array2<f32>>,
    /// Gradient of the loss with respect to each layer's pre-activation, `[cap, out_l]`.
    dz: Vec<Array2<f32>>,
    /// Gradient with respect to each layer's input, `[cap, in_l]`.
    dinputs: Vec<Array2<f32>>,
    /// The mask block of each row, in the caller's order (empty when unmasked).
    blocks: Vec<usize>,
    /// The network's number of shared (unmasked) leading hidden layers.
    shared: usize,
    /// Masked networks: row `p` of `inputs`, `outs`, `dz` and `dinputs` holds the caller's
    /// row `order[p]`, grouped by block (stable within a block).
    order: Vec<usize>,
    /// Masked networks: block `q` occupies internal rows `starts[q]..starts[q + 1]`.
    starts: Vec<usize>,
    /// Masked networks: the next free internal row of each block while grouping.
    cursor: Vec<usize>,
    /// Masked networks: the output in the caller's row order.
    y: Array2<f32>,
    /// Masked networks: the output gradient in the caller's row order (for the shared
    /// output bias, summed in that order as the dense computation does).
    dout: Array2<f32>,
    /// Masked networks: the input gradient in the caller's row order.
    dx: Array2<f32>,
    /// Masked networks: the joined input's gradient in the caller's row order.
    dextra: Array2<f32>,
}

/// Grows `a` to at least `rows` rows of exactly `cols` columns (allocates only when it must).
fn grow(a: &mut Array2<f32>, rows: usize, cols: usize) {
    if a.nrows() < rows || a.ncols() != cols {
        *a = Array2::zeros((rows.max(a.nrows()), cols));
    }
}

impl Workspace {
    fn ensure(&mut self, spec: &MlpSpec, rows: usize) {
        let fits = self.inputs.len() == spec.n_layers()
            && self
                .inputs
                .iter()
                .enumerate()
                .all(|(l, a)| a.nrows() >= rows && a.ncols() == spec.layer_in(l))
            && self
                .outs
                .iter()
                .enumerate()
                .all(|(l, a)| a.ncols() == spec.layer_out(l));
        if !fits {
            let cap = rows.max(self.inputs.first().map_or(0, Array2::nrows));
            let n = spec.n_layers();
            self.inputs = (0..n)
                .map(|l| Array2::zeros((cap, spec.layer_in(l))))
                .collect();
            self.dinputs = self.inputs.clone();
            self.outs = (0..n)
                .map(|l| Array2::zeros((cap, spec.layer_out(l))))
                .collect();
            self.dz = self.outs.clone();
        }
        self.rows = rows;
        self.input = spec.input;
        self.shared = spec.mask_shared;
    }

    fn masked(&self) -> bool {
        !self.blocks.is_empty()
    }

    /// The last forward pass's output, `[batch, output]`.
    pub fn output(&self) -> ArrayView2<'_, f32> {
        if self.masked() {
            return self.y.slice(s![..self.rows, ..]);
        }
        self.outs
            .last()
            .expect("no forward pass yet")
            .slice(s![..self.rows, ..])
    }

    /// After [`Mlp::backward`]: the gradient with respect to the network's input.
    pub fn input_grad(&self) -> ArrayView2<'_, f32> {
        if self.masked() {
            return self.dx.slice(s![..self.rows, ..]);
        }
        self.dinputs[0].slice(s![..self.rows, ..self.input])
    }

    /// After [`Mlp::backward`]: the gradient with respect to the joined extra input.
    pub fn extra_grad(&self, join: Join) -> ArrayView2<'_, f32> {
        if self.masked() {
            return self.dextra.slice(s![..self.rows, ..join.dim]);
        }
        let d = &self.dinputs[join.layer];
        let start = d.ncols() - join.dim;
        d.slice(s![..self.rows, start..])
    }

    /// The hidden activations of layer `l` from the last forward pass, in the caller's row
    /// order, with the mask applied (a copy: for tests and probes).
    pub fn hidden(&self, l: usize) -> Array2<f32> {
        let src = &self.outs[l];
        if !self.masked() {
            return src.slice(s![..self.rows, ..]).to_owned();
        }
        let size = src.ncols() / (self.starts.len() - 1);
        let mut h = Array2::zeros((self.rows, src.ncols()));
        for (p, &i) in self.order.iter().enumerate() {
            let cols = if l < self.shared {
                0..src.ncols()
            } else {
                self.blocks[i] * size..(self.blocks[i] + 1) * size
            };
            h.slice_mut(s![i, cols.clone()])
                .assign(&src.slice(s![p, cols]));
        }
        h
    }

    /// Groups the rows by block: fills `order` and `starts` from `blocks`.
    fn group_rows(&mut self, n_blocks: usize) {
        self.starts.clear();
        self.starts.resize(n_blocks + 1, 0);
        for &q in &self.blocks {
            self.starts[q + 1] += 1;
        }
        for q in 0..n_blocks {
            self.starts[q + 1] += self.starts[q];
        }
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.starts[..n_blocks]);
        self.order.clear();
        self.order.resize(self.blocks.len(), 0);
        for (i, &q) in self.blocks.iter().enumerate() {
            self.order[self.cursor[q]] = i;
            self.cursor[q] += 1;
        }
    }
}

/// `y[r] = x[r]·Wᵀ + b` for every row, into `out` (rows × n_out). `matvec`: use the
/// matrix–vector loop (batch-1 passes; `x` has one row).
fn linear_forward(
    x: ArrayView2<'_, f32>,
    w: ArrayView2<'_, f32>,
    b: &[f32],
    mut out: ArrayViewMut2<'_, f32>,
    matvec: bool,
) {
    if matvec {
        debug_assert_eq!(x.nrows(), 1);
        // Batch 1: a matrix-vector product over contiguous weight rows.
        let xr = x.row(0);
        let xs = xr.as_slice();
        for (j, o) in out.row_mut(0).iter_mut().enumerate() {
            let wr = w.row(j);
            let acc = match (xs, wr.as_slice()) {
                (Some(xs), Some(ws)) => xs.iter().zip(ws).map(|(a, b)| a * b).sum::<f32>(),
                _ => xr.dot(&wr),
            };
            *o = acc + b[j];
        }
        return;
    }
    for mut row in out.rows_mut() {
        row.as_slice_mut()
            .expect("workspace rows are contiguous")
            .copy_from_slice(b);
    }
    ndarray::linalg::general_mat_mul(1.0, &x, &w.t(), 1.0, &mut out);
}

impl Mlp {
    /// A network with PyTorch's default `nn.Linear` initialisation: weights and biases
    /// uniform in `±1/√fan_in`.
    pub fn new<R: Rng + ?Sized>(spec: &MlpSpec, rng: &mut R) -> Self {
        assert!(spec.mask_blocks >= 1, "mask_blocks must be at least 1");
        assert!(
            spec.mask_blocks == 1 || spec.mask_shared < spec.hidden.len(),
            "{} shared layers leave none of {} hidden layers to mask",
            spec.mask_shared,
            spec.hidden.len()
        );
        assert!(
            (0..spec.hidden.len())
                .all(|l| !spec.is_masked(l) || spec.hidden[l] % spec.mask_blocks == 0),
            "masked hidden widths {:?} not multiples of {} mask blocks",
            &spec.hidden[spec.mask_shared.min(spec.hidden.len())..],
            spec.mask_blocks
        );
        if let Some(j) = spec.join {
            assert!(
                j.layer < spec.n_layers(),
                "join at layer {} of {}",
                j.layer,
                spec.n_layers()
            );
        }
        let mut layout = Vec::with_capacity(spec.n_layers());
        let mut off = 0;
        for l in 0..spec.n_layers() {
            let (n_in, n_out) = (spec.layer_in(l), spec.layer_out(l));
            layout.push(Layout {
                w: off,
                b: off + n_in * n_out,
                n_in,
                n_out,
            });
            off += n_out * (n_in + 1);
        }
        let live = live_ranges(spec, &layout, off);
        let mut net = Self {
            spec: spec.clone(),
            layout,
            params: vec![0.0; off],
            grads: vec![0.0; off],
            live,
        };
        for l in 0..net.layout.len() {
            let Layout { w, n_in, n_out, .. } = net.layout[l];
            let bound = 1.0 / (n_in as f32).sqrt();
            for p in &mut net.params[w..w + n_out * (n_in + 1)] {
                *p = rng.random_range(-bound..bound);
            }
        }
        net
    }

    /// Rescales the default initialisation of every layer that reads a masked layer to the
    /// fan-in of one block: a row reads `h` of the layer's `S·h` inputs (plus a joined input
    /// there), so the default `±1/√(S·h + join)` bound is `√S` times smaller than that of the
    /// `S` separate networks of width `h` the mask stands for. Multiplying those layers'
    /// weights and biases by `√((S·h + join) / (h + join))` gives each block exactly that
    /// network's bound, from the same random draws. No-op without a mask.
    pub fn init_block_fan_in(&mut self) {
        if self.spec.mask_blocks <= 1 {
            return;
        }
        for l in 1..self.layout.len() {
            if !self.spec.is_masked(l - 1) {
                continue;
            }
            let join = self.spec.join.filter(|j| j.layer == l).map_or(0, |j| j.dim);
            let block = self.spec.hidden[l - 1] / self.spec.mask_blocks + join;
            let lay = self.layout[l];
            let c = (lay.n_in as f64 / block as f64).sqrt() as f32;
            for p in &mut self.params[lay.w..lay.b + lay.n_out] {
                *p *= c;
            }
        }
    }

    /// Re-initialises every weight orthogonally (as SB3 and CleanRL do): hidden layers with
    /// `hidden_gain` (√2 for both), the output layer with `output_gain` (0.01 for a policy,
    /// 1 for a value); biases 0.
    pub fn init_orthogonal<R: Rng + ?Sized>(
        &mut self,
        hidden_gain: f64,
        output_gain: f64,
        rng: &mut R,
    ) {
        let last = self.layout.len() - 1;
        for (l, lay) in self.layout.iter().enumerate() {
            let gain = if l == last { output_gain } else { hidden_gain };
            let w = orthogonal(lay.n_out, lay.n_in, gain, rng);
            self.params[lay.w..lay.b].copy_from_slice(&w);
            self.params[lay.b..lay.b + lay.n_out].fill(0.0);
        }
    }

    /// The network's shape.
    pub fn spec(&self) -> &MlpSpec {
        &self.spec
    }

    /// All parameters, flat (per layer: weight `[out, in]` row-major, then bias).
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// All parameters, mutably.
    pub fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }

    /// The parameter ranges a gradient can reach, sorted and disjoint: everything for an
    /// unmasked network; with `mask_blocks > 1`, every parameter except the weights between
    /// different blocks of consecutive hidden layers, which always get exact zero gradients
    /// (with `S` blocks that is `1 − 1/S` of each middle layer's weights). Adam and Polyak
    /// averaging skip the rest: Adam leaves a parameter whose gradient was always 0 where it
    /// is, and no pass reads those weights.
    pub fn live(&self) -> &[std::ops::Range<usize>] {
        &self.live
    }

    /// Accumulated gradients, parallel to [`Mlp::params`].
    pub fn grads(&self) -> &[f32] {
        &self.grads
    }

    /// Accumulated gradients, mutably.
    pub fn grads_mut(&mut self) -> &mut [f32] {
        &mut self.grads
    }

    /// Parameters and gradients at once (for optimisers).
    pub fn params_and_grads(&mut self) -> (&mut [f32], &[f32]) {
        (&mut self.params, &self.grads)
    }

    /// [`Mlp::params_and_grads`] with [`Mlp::live`] (for an optimiser that skips the rest).
    pub fn params_grads_live(&mut self) -> (&mut [f32], &[f32], &[std::ops::Range<usize>]) {
        (&mut self.params, &self.grads, &self.live)
    }

    /// Sets every gradient to 0.
    pub fn zero_grad(&mut self) {
        self.grads.fill(0.0);
    }

    /// Named tensors `(name, shape, offset)` in PyTorch's `nn.Sequential` naming
    /// (`layers.{l}.weight`, `layers.{l}.bias`), for checkpoints.
    pub fn tensor_layout(&self) -> Vec<(String, Vec<usize>, usize)> {
        let mut v = Vec::new();
        for (l, lay) in self.layout.iter().enumerate() {
            v.push((
                format!("layers.{l}.weight"),
                vec![lay.n_out, lay.n_in],
                lay.w,
            ));
            v.push((format!("layers.{l}.bias"), vec![lay.n_out], lay.b));
        }
        v
    }

    fn weight(&self, l: usize) -> ArrayView2<'_, f32> {
        let lay = self.layout[l];
        ArrayView2::from_shape((lay.n_out, lay.n_in), &self.params[lay.w..lay.b])
            .expect("layout matches")
    }

    /// Forward pass over a batch. `extra` is the joined input (required iff the spec has a
    /// join); `blocks` gives each row's mask block (required iff `mask_blocks > 1`).
    /// Returns the output, `[batch, output]`.
    pub fn forward<'w>(
        &self,
        ws: &'w mut Workspace,
        x: ArrayView2<'_, f32>,
        extra: Option<ArrayView2<'_, f32>>,
        blocks: Option<&[usize]>,
    ) -> ArrayView2<'w, f32> {
        let n = x.nrows();
        assert_eq!(x.ncols(), self.spec.input, "input width");
        assert_eq!(extra.is_some(), self.spec.join.is_some(), "join input");
        if let (Some(j), Some(e)) = (self.spec.join, extra) {
            assert_eq!(e.dim(), (n, j.dim), "extra input shape");
        }
        ws.ensure(&self.spec, n);
        ws.blocks.clear();
        if self.spec.mask_blocks > 1 {
            let b = blocks.expect("a masked network needs the rows' blocks");
            assert_eq!(b.len(), n, "one block per row");
            assert!(
                b.iter().all(|q| *q < self.spec.mask_blocks),
                "block out of range"
            );
            ws.blocks.extend_from_slice(b);
            self.forward_blocks(ws, x, extra);
            return ws.output();
        }
        let n_layers = self.layout.len();
        for l in 0..n_layers {
            let lay = self.layout[l];
            // Assemble this layer's input.
            {
                let prev = &ws.outs[..l];
                let inp = &mut ws.inputs[l];
                let base = if l == 0 {
                    self.spec.input
                } else {
                    self.spec.hidden[l - 1]
                };
                let src = if l == 0 {
                    x
                } else {
                    prev[l - 1].slice(s![..n, ..])
                };
                inp.slice_mut(s![..n, ..base]).assign(&src);
                if let (Some(j), Some(e)) = (self.spec.join, extra)
                    && j.layer == l
                {
                    inp.slice_mut(s![..n, base..]).assign(&e);
                }
            }
            let b = &self.params[lay.b..lay.b + lay.n_out];
            linear_forward(
                ws.inputs[l].slice(s![..n, ..]),
                self.weight(l),
                b,
                ws.outs[l].slice_mut(s![..n, ..]),
                n == 1,
            );
            if l + 1 < n_layers {
                let act = self.spec.activation;
                ws.outs[l]
                    .slice_mut(s![..n, ..])
                    .mapv_inplace(|z| act.apply(z));
            }
        }
        ws.output()
    }

    /// The columns of layer `l`'s input that block `q` reads (all of the network's input
    /// for the first layer and all of a shared layer's units, the block's units of a masked
    /// previous layer; a joined input is handled separately).
    fn block_in(spec: &MlpSpec, l: usize, q: usize) -> std::ops::Range<usize> {
        if l == 0 {
            0..spec.input
        } else if !spec.is_masked(l - 1) {
            0..spec.hidden[l - 1]
        } else {
            let size = spec.hidden[l - 1] / spec.mask_blocks;
            q * size..(q + 1) * size
        }
    }

    /// The units of layer `l` that block `q` writes (the block's units of a masked hidden
    /// layer, every unit of a shared one, every output of the output layer).
    fn block_out(spec: &MlpSpec, l: usize, q: usize) -> std::ops::Range<usize> {
        if spec.is_masked(l) {
            let size = spec.hidden[l] / spec.mask_blocks;
            q * size..(q + 1) * size
        } else {
            0..spec.layer_out(l)
        }
    }

    /// The masked forward pass: rows grouped by block, each group multiplied by its blocks
    /// of the weights (see the module doc). Internal buffers hold the grouped rows; only
    /// the active block of each hidden row is written.
    fn forward_blocks(
        &self,
        ws: &mut Workspace,
        x: ArrayView2<'_, f32>,
        extra: Option<ArrayView2<'_, f32>>,
    ) {
        let n = x.nrows();
        let n_blocks = self.spec.mask_blocks;
        ws.group_rows(n_blocks);
        let d = self.spec.input;
        for (p, &i) in ws.order.iter().enumerate() {
            ws.inputs[0].slice_mut(s![p, ..d]).assign(&x.row(i));
        }
        if let (Some(j), Some(e)) = (self.spec.join, extra) {
            let base = self.spec.layer_in(j.layer) - j.dim;
            for (p, &i) in ws.order.iter().enumerate() {
                ws.inputs[j.layer]
                    .slice_mut(s![p, base..])
                    .assign(&e.row(i));
            }
        }
        let n_layers = self.layout.len();
        let act = self.spec.activation;
        for l in 0..n_layers {
            let lay = self.layout[l];
            let w = self.weight(l);
            let bias = &self.params[lay.b..lay.b + lay.n_out];
            let join = self.spec.join.filter(|j| j.layer == l);
            for q in 0..n_blocks {
                let rows = ws.starts[q]..ws.starts[q + 1];
                if rows.is_empty() {
                    continue;
                }
                let (units, cols) = (
                    Self::block_out(&self.spec, l, q),
                    Self::block_in(&self.spec, l, q),
                );
                let (prev, rest) = ws.outs.split_at_mut(l);
                let src = if l == 0 {
                    ws.inputs[0].slice(s![rows.clone(), cols.clone()])
                } else {
                    prev[l - 1].slice(s![rows.clone(), cols.clone()])
                };
                let mut out = rest[0].slice_mut(s![rows.clone(), units.clone()]);
                linear_forward(
                    src,
                    w.slice(s![units.clone(), cols]),
                    &bias[units.clone()],
                    out.view_mut(),
                    n == 1,
                );
                if let Some(j) = join {
                    let base = lay.n_in - j.dim;
                    ndarray::linalg::general_mat_mul(
                        1.0,
                        &ws.inputs[l].slice(s![rows.clone(), base..]),
                        &w.slice(s![units.clone(), base..]).t(),
                        1.0,
                        &mut out,
                    );
                }
                if l + 1 < n_layers {
                    out.mapv_inplace(|z| act.apply(z));
                }
            }
        }
        grow(&mut ws.y, n, self.spec.output);
        let last = &ws.outs[n_layers - 1];
        for (p, &i) in ws.order.iter().enumerate() {
            ws.y.row_mut(i).assign(&last.row(p));
        }
    }

    /// Backward pass for the last [`Mlp::forward`] on `ws`: given `dL/d(output)` it
    /// accumulates parameter gradients (call [`Mlp::zero_grad`] first) and leaves the input
    /// gradients in `ws` ([`Workspace::input_grad`], [`Workspace::extra_grad`]).
    pub fn backward(&mut self, ws: &mut Workspace, dout: ArrayView2<'_, f32>) {
        let n = ws.rows;
        assert_eq!(dout.dim(), (n, self.spec.output), "output gradient shape");
        if ws.masked() {
            self.backward_blocks(ws, dout);
            return;
        }
        let n_layers = self.layout.len();
        for l in (0..n_layers).rev() {
            let lay = self.layout[l];
            // dL/dz for this layer.
            if l + 1 == n_layers {
                ws.dz[l].slice_mut(s![..n, ..]).assign(&dout);
            } else {
                let act = self.spec.activation;
                let (dz_lo, _) = ws.dz.split_at_mut(l + 1);
                let mut dz = dz_lo[l].slice_mut(s![..n, ..]);
                dz.assign(&ws.dinputs[l + 1].slice(s![..n, ..lay.n_out]));
                ndarray::Zip::from(&mut dz)
                    .and(ws.outs[l].slice(s![..n, ..]))
                    .for_each(|d, y| *d *= act.derivative_from_output(*y));
            }
            let dz = ws.dz[l].slice(s![..n, ..]);
            // dW += dzᵀ · x, db += Σ_rows dz.
            {
                let (gw, gb) =
                    self.grads[lay.w..lay.b + lay.n_out].split_at_mut(lay.n_in * lay.n_out);
                let mut gw = ArrayViewMut2::from_shape((lay.n_out, lay.n_in), gw).expect("layout");
                ndarray::linalg::general_mat_mul(
                    1.0,
                    &dz.t(),
                    &ws.inputs[l].slice(s![..n, ..]),
                    1.0,
                    &mut gw,
                );
                for (g, col) in gb.iter_mut().zip(dz.axis_iter(Axis(1))) {
                    *g += col.sum();
                }
            }
            // dx = dz · W.
            let w = ArrayView2::from_shape((lay.n_out, lay.n_in), &self.params[lay.w..lay.b])
                .expect("layout");
            ndarray::linalg::general_mat_mul(
                1.0,
                &dz,
                &w,
                0.0,
                &mut ws.dinputs[l].slice_mut(s![..n, ..]),
            );
        }
    }

    /// The masked backward pass, block by block over the grouped rows of the last
    /// [`Mlp::forward_blocks`]. Gradients of weights outside a row's block are not touched
    /// (the dense computation adds exact zeros there).
    fn backward_blocks(&mut self, ws: &mut Workspace, dout: ArrayView2<'_, f32>) {
        let n = ws.rows;
        let n_blocks = self.spec.mask_blocks;
        let n_layers = self.layout.len();
        let act = self.spec.activation;
        let last = n_layers - 1;
        grow(&mut ws.dout, n, self.spec.output);
        ws.dout.slice_mut(s![..n, ..]).assign(&dout);
        for (p, &i) in ws.order.iter().enumerate() {
            ws.dz[last].row_mut(p).assign(&dout.row(i));
        }
        for l in (0..n_layers).rev() {
            let lay = self.layout[l];
            let join = self.spec.join.filter(|j| j.layer == l);
            let (gw, gb) = self.grads[lay.w..lay.b + lay.n_out].split_at_mut(lay.n_in * lay.n_out);
            let mut gw = ArrayViewMut2::from_shape((lay.n_out, lay.n_in), gw).expect("layout");
            let w = ArrayView2::from_shape((lay.n_out, lay.n_in), &self.params[lay.w..lay.b])
                .expect("layout");
            if l == last {
                // The output bias is shared by every block: sum over the caller's rows.
                for (g, col) in gb
                    .iter_mut()
                    .zip(ws.dout.slice(s![..n, ..]).axis_iter(Axis(1)))
                {
                    *g += col.sum();
                }
            }
            for q in 0..n_blocks {
                let rows = ws.starts[q]..ws.starts[q + 1];
                if rows.is_empty() {
                    continue;
                }
                let (units, cols) = (
                    Self::block_out(&self.spec, l, q),
                    Self::block_in(&self.spec, l, q),
                );
                if l != last {
                    // dL/dz of the block's units; the layer above left dL/dh in dinputs.
                    let mut dz = ws.dz[l].slice_mut(s![rows.clone(), units.clone()]);
                    dz.assign(&ws.dinputs[l + 1].slice(s![rows.clone(), units.clone()]));
                    ndarray::Zip::from(&mut dz)
                        .and(ws.outs[l].slice(s![rows.clone(), units.clone()]))
                        .for_each(|d, y| *d *= act.derivative_from_output(*y));
                    for (g, col) in gb[units.clone()].iter_mut().zip(dz.axis_iter(Axis(1))) {
                        *g += col.sum();
                    }
                }
                let dz = ws.dz[l].slice(s![rows.clone(), units.clone()]);
                let src = if l == 0 {
                    ws.inputs[0].slice(s![rows.clone(), cols.clone()])
                } else {
                    ws.outs[l - 1].slice(s![rows.clone(), cols.clone()])
                };
                // dW += dzᵀ · x on the block.
                ndarray::linalg::general_mat_mul(
                    1.0,
                    &dz.t(),
                    &src,
                    1.0,
                    &mut gw.slice_mut(s![units.clone(), cols.clone()]),
                );
                // dx = dz · W on the block.
                ndarray::linalg::general_mat_mul(
                    1.0,
                    &dz,
                    &w.slice(s![units.clone(), cols.clone()]),
                    0.0,
                    &mut ws.dinputs[l].slice_mut(s![rows.clone(), cols]),
                );
                if let Some(j) = join {
                    let base = lay.n_in - j.dim;
                    let e = ws.inputs[l].slice(s![rows.clone(), base..]);
                    ndarray::linalg::general_mat_mul(
                        1.0,
                        &dz.t(),
                        &e,
                        1.0,
                        &mut gw.slice_mut(s![units.clone(), base..]),
                    );
                    ndarray::linalg::general_mat_mul(
                        1.0,
                        &dz,
                        &w.slice(s![units.clone(), base..]),
                        0.0,
                        &mut ws.dinputs[l].slice_mut(s![rows.clone(), base..]),
                    );
                }
            }
        }
        grow(&mut ws.dx, n, self.spec.input);
        for (p, &i) in ws.order.iter().enumerate() {
            ws.dx
                .row_mut(i)
                .assign(&ws.dinputs[0].slice(s![p, ..self.spec.input]));
        }
        if let Some(j) = self.spec.join {
            grow(&mut ws.dextra, n, j.dim);
            let d = &ws.dinputs[j.layer];
            let base = d.ncols() - j.dim;
            for (p, &i) in ws.order.iter().enumerate() {
                ws.dextra.row_mut(i).assign(&d.slice(s![p, base..]));
            }
        }
    }

    /// Copies all parameters from `other` (same spec).
    pub fn copy_from(&mut self, other: &Mlp) {
        assert_eq!(self.spec, other.spec, "copy between different networks");
        self.params.copy_from_slice(&other.params);
    }

    /// Polyak averaging: `self ← τ·other + (1−τ)·self`.
    pub fn polyak_from(&mut self, other: &Mlp, tau: f32) {
        assert_eq!(self.spec, other.spec, "averaging different networks");
        for r in &self.live {
            for (p, q) in self.params[r.clone()]
                .iter_mut()
                .zip(&other.params[r.clone()])
            {
                *p = tau * q + (1.0 - tau) * *p;
            }
        }
    }
}

/// [`Mlp::live`] for a network of `spec` with `layout` and `total` parameters.
fn live_ranges(spec: &MlpSpec, layout: &[Layout], total: usize) -> Vec<std::ops::Range<usize>> {
    let blocks = spec.mask_blocks;
    if blocks <= 1 {
        return std::iter::once(0..total).collect();
    }
    let mut out: Vec<std::ops::Range<usize>> = Vec::new();
    let mut push = |r: std::ops::Range<usize>| {
        if r.is_empty() {
            return;
        }
        match out.last_mut() {
            Some(last) if last.end == r.start => last.end = r.end,
            _ => out.push(r),
        }
    };
    for (l, lay) in layout.iter().enumerate() {
        // Only a masked hidden layer after a masked hidden layer has weights between blocks.
        if l == 0 || !spec.is_masked(l) || !spec.is_masked(l - 1) {
            push(lay.w..lay.b + lay.n_out);
            continue;
        }
        let size_in = spec.hidden[l - 1] / blocks;
        let size_out = spec.hidden[l] / blocks;
        let base = spec.hidden[l - 1];
        for u in 0..lay.n_out {
            let q = u / size_out;
            let row = lay.w + u * lay.n_in;
            push(row + q * size_in..row + (q + 1) * size_in);
            // A joined input (a critic's action) feeds every block.
            push(row + base..row + lay.n_in);
        }
        push(lay.b..lay.b + lay.n_out);
    }
    out
}

/// A `rows × cols` matrix (row-major) with orthonormal rows or columns, times `gain`, as
/// `torch.nn.init.orthogonal_`: QR of a standard normal matrix (the taller orientation),
/// with the signs fixed so that R's diagonal is positive. Modified Gram–Schmidt in `f64`.
pub fn orthogonal<R: Rng + ?Sized>(rows: usize, cols: usize, gain: f64, rng: &mut R) -> Vec<f32> {
    // Work on a tall m×n matrix (m ≥ n), stored column by column.
    let (m, n) = if rows >= cols {
        (rows, cols)
    } else {
        (cols, rows)
    };
    let mut a: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..m).map(|_| StandardNormal.sample(rng)).collect())
        .collect();
    for j in 0..n {
        for k in 0..j {
            let (done, rest) = a.split_at_mut(j);
            let dot: f64 = done[k].iter().zip(&rest[0]).map(|(x, y)| x * y).sum();
            for (x, q) in rest[0].iter_mut().zip(&done[k]) {
                *x -= dot * q;
            }
        }
        let norm = a[j].iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-300);
        for x in &mut a[j] {
            *x /= norm;
        }
    }
    let mut out = vec![0.0f32; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            // Tall case: Q is rows×cols with column c = a[c]; wide case: the transpose.
            let v = if rows >= cols { a[c][r] } else { a[r][c] };
            out[r * cols + c] = (gain * v) as f32;
        }
    }
    out
}
