//! Automaton-aware networks: how a network sees the temporal goal's automaton state.
//!
//! Every observation carries feature vector `x` and the automaton states, reduced to one
//! joint index `q ∈ 0..S` with [`ObsSpace::joint_automaton_index`] (`S` =
//! [`ObsSpace::joint_automaton_states`], 1 without goals). [`AutoNet`] turns `(x, q)` into
//! outputs in one of four ways, chosen by [`NetworkKind`]:
//!
//! | kind | input | hidden width | parameters | origin |
//! |---|---|---|---|---|
//! | `mask` | `x` | `h·S` per layer, 0/1 mask keeps block `q` | one net | the report (its section 4) |
//! | `onehot` | `[x, onehot(q)]` | `h` | one net | temprl |
//! | `separate` | `x` | `h` | `S` nets, row routed to net `q` | the project the report cites |
//! | `none` | `x` | `h` | one net | baseline: the automaton state is ignored |
//!
//! With `mask`, block `q` of each hidden layer sees only block `q` of the layer before, so the
//! network is `S` networks that share only the output layer's bias; with `separate` they share
//! nothing. `mask` can also share its first hidden layers ([`AutoNet::with_join`]'s
//! `shared`): a trunk of `h` units that every state's rows train, under per-state blocks.
//! With `S = 1`, `mask`, `separate` and `none` are the same network and `onehot` adds one
//! constant input.
//!
//! Cost: `mask` multiplies the hidden layers' work by `S²` (the middle layers) or `S` (the
//! first and last); `separate` costs as `none` per row plus a gather and a scatter.
//!
//! ```
//! use navrl_agents::network::{AutoNet, AutoWorkspace, NetworkKind};
//! use navrl_agents::nn::{Activation, AdamConfig};
//! use navrl_env::{BoxSpace, ObsSpace};
//! use rand::SeedableRng;
//! let space = ObsSpace { features: BoxSpace::uniform(2, -1.0, 1.0), automata: vec![3] };
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let net = AutoNet::new(NetworkKind::Mask, &space, &[8], 4, Activation::Tanh,
//!                        AdamConfig::default(), &mut rng);
//! let mut ws = AutoWorkspace::default();
//! let q = net.forward_one(&mut ws, &[0.5, -0.5], 2);
//! assert_eq!(q.len(), 4);
//! ```

use crate::AgentError;
use crate::checkpoint::{TensorFile, TensorWriter};
use crate::nn::{Activation, Adam, AdamConfig, Join, Mlp, MlpSpec, Workspace, load_mlp, save_mlp};
use navrl_env::{Obs, ObsSpace};
use ndarray::{Array2, ArrayView2, s};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// How a network uses the automaton state (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum NetworkKind {
    /// The report's design: hidden width `hidden × S`, a 0/1 block mask per state.
    #[default]
    Mask,
    /// The automaton state one-hot appended to the features.
    Onehot,
    /// One network per joint automaton state.
    Separate,
    /// Features only.
    None,
}

impl NetworkKind {
    /// The config spelling (`"mask"`, `"onehot"`, `"separate"`, `"none"`).
    pub fn name(self) -> &'static str {
        match self {
            NetworkKind::Mask => "mask",
            NetworkKind::Onehot => "onehot",
            NetworkKind::Separate => "separate",
            NetworkKind::None => "none",
        }
    }
}

/// How a `mask` network's wide layers are initialised (the agents' `mask_init`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum MaskInit {
    /// The initialisation of the full width (PyTorch's `nn.Linear` default, or orthogonal
    /// over the full width): the report's design.
    #[default]
    Dense,
    /// Per block, as the block's own network ([`AutoNet::init_block_fan_in`]).
    Block,
}

impl MaskInit {
    /// Whether this is the default (configs leave it out).
    #[allow(clippy::trivially_copy_pass_by_ref)] // serde's `skip_serializing_if` passes a reference
    pub fn is_dense(&self) -> bool {
        *self == MaskInit::Dense
    }

    /// Refuses `block` for a network that is not `mask`: the message for the `mask_init`
    /// field.
    pub fn check(self, network: NetworkKind) -> Result<(), String> {
        if self == MaskInit::Block && network != NetworkKind::Mask {
            return Err(format!(
                "\"block\" initialises the blocks of network = \"mask\"; this agent has \
                 network = \"{}\"",
                network.name()
            ));
        }
        Ok(())
    }
}

/// Test helper for the agents' `mask_init`: `block`'s parameters equal `dense`'s up to
/// `first` and are `factor` times them from there on.
#[cfg(test)]
pub(crate) fn assert_rescaled_after(dense: &[f32], block: &[f32], first: usize, factor: f32) {
    assert_eq!(dense.len(), block.len());
    assert_eq!(dense[..first], block[..first]);
    for (a, c) in dense[first..].iter().zip(&block[first..]) {
        assert!(
            (c - factor * a).abs() <= 1e-6 * a.abs().max(1.0),
            "{a} -> {c}"
        );
    }
}

/// The joint automaton index of `obs` in `space`, checked: an out-of-range state (which the
/// environment must never produce) is clamped with a debug assertion.
pub fn joint_state(space: &ObsSpace, obs: &Obs) -> usize {
    let n = space.joint_automaton_states();
    let q = space.joint_automaton_index(obs);
    debug_assert!(
        q < n,
        "automaton state {:?} outside {:?}",
        obs.automata,
        space.automata
    );
    q.min(n.saturating_sub(1))
}

/// A network over `(features, joint automaton state)` with its Adam state.
#[derive(Debug, Clone)]
pub struct AutoNet {
    kind: NetworkKind,
    n_features: usize,
    n_states: usize,
    nets: Vec<Mlp>,
    adams: Vec<Adam>,
}

/// Scratch buffers for one [`AutoNet`] at one batch size; keep one per use and reuse it.
#[derive(Debug, Clone, Default)]
pub struct AutoWorkspace {
    rows: usize,
    input: Array2<f32>,
    ws: Vec<Workspace>,
    /// `separate`: the batch rows routed to each net.
    route: Vec<Vec<usize>>,
    sub_in: Vec<Array2<f32>>,
    /// `separate` with a joined input: the routed rows of the extra input.
    sub_extra: Vec<Array2<f32>>,
    sub_d: Vec<Array2<f32>>,
    out: Array2<f32>,
    /// `separate`: the joined input's gradient, gathered back into the caller's row order.
    dextra: Array2<f32>,
}

fn grow(a: &mut Array2<f32>, rows: usize, cols: usize) {
    if a.nrows() < rows || a.ncols() != cols {
        *a = Array2::zeros((rows.max(a.nrows()), cols));
    }
}

impl AutoNet {
    /// A network of `kind` for `space`, hidden widths `hidden` (per automaton state for
    /// `mask`), `output` outputs, PyTorch's default initialisation.
    pub fn new<R: Rng + ?Sized>(
        kind: NetworkKind,
        space: &ObsSpace,
        hidden: &[usize],
        output: usize,
        activation: Activation,
        adam: AdamConfig,
        rng: &mut R,
    ) -> Self {
        Self::with_join(kind, space, hidden, output, activation, adam, None, 0, rng)
    }

    /// Like [`AutoNet::new`], with a second input joined at a hidden layer (a critic's
    /// action, see [`Join`]; pass it to [`AutoNet::forward_joined`]) and, for `mask`, the
    /// first `shared` hidden layers shared by every automaton state: `hidden[l]` units wide
    /// and not masked, under masked layers `hidden[l] × S` wide (see [`MlpSpec::mask_shared`];
    /// `shared` must be fewer than the hidden layers, and is ignored by the other kinds and
    /// with one automaton state).
    #[allow(clippy::too_many_arguments)]
    pub fn with_join<R: Rng + ?Sized>(
        kind: NetworkKind,
        space: &ObsSpace,
        hidden: &[usize],
        output: usize,
        activation: Activation,
        adam: AdamConfig,
        join: Option<Join>,
        shared: usize,
        rng: &mut R,
    ) -> Self {
        let n_features = space.features.dim();
        let n_states = space.joint_automaton_states().max(1);
        let (spec, copies) = match kind {
            NetworkKind::Mask => {
                let shared = if n_states > 1 { shared } else { 0 };
                let wide: Vec<usize> = hidden
                    .iter()
                    .enumerate()
                    .map(|(l, h)| if l < shared { *h } else { h * n_states })
                    .collect();
                let mut spec = MlpSpec::new(n_features, &wide, output, activation);
                spec.mask_blocks = n_states;
                spec.mask_shared = shared;
                (spec, 1)
            }
            NetworkKind::Onehot => (
                MlpSpec::new(n_features + n_states, hidden, output, activation),
                1,
            ),
            NetworkKind::Separate => (
                MlpSpec::new(n_features, hidden, output, activation),
                n_states,
            ),
            NetworkKind::None => (MlpSpec::new(n_features, hidden, output, activation), 1),
        };
        let mut spec = spec;
        spec.join = join;
        let nets: Vec<Mlp> = (0..copies).map(|_| Mlp::new(&spec, rng)).collect();
        let adams = nets
            .iter()
            .map(|n| Adam::new(adam, n.params().len()))
            .collect();
        Self {
            kind,
            n_features,
            n_states,
            nets,
            adams,
        }
    }

    /// `mask`: each block initialised as a network of the block's width would be (see
    /// [`Mlp::init_block_fan_in`]); a no-op for the other kinds.
    pub fn init_block_fan_in(&mut self) {
        for n in &mut self.nets {
            n.init_block_fan_in();
        }
    }

    /// Orthogonal initialisation of every net (see [`Mlp::init_orthogonal`]).
    pub fn init_orthogonal<R: Rng + ?Sized>(
        &mut self,
        hidden_gain: f64,
        output_gain: f64,
        rng: &mut R,
    ) {
        for n in &mut self.nets {
            n.init_orthogonal(hidden_gain, output_gain, rng);
        }
    }

    /// The variant.
    pub fn kind(&self) -> NetworkKind {
        self.kind
    }

    /// Number of joint automaton states.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Width of the output.
    pub fn n_outputs(&self) -> usize {
        self.nets[0].spec().output
    }

    /// Total number of parameters.
    pub fn n_params(&self) -> usize {
        self.nets.iter().map(|n| n.params().len()).sum()
    }

    /// Forward pass over a batch: `features` is `[batch, n_features]`, `states[i]` the joint
    /// automaton state of row `i`. Returns `[batch, outputs]`.
    pub fn forward<'w>(
        &self,
        ws: &'w mut AutoWorkspace,
        features: ArrayView2<'_, f32>,
        states: &[usize],
    ) -> ArrayView2<'w, f32> {
        self.forward_joined(ws, features, None, states)
    }

    /// [`AutoNet::forward`] with the joined input `extra` (`[batch, join.dim]`; required iff
    /// the net was built [`AutoNet::with_join`]).
    pub fn forward_joined<'w>(
        &self,
        ws: &'w mut AutoWorkspace,
        features: ArrayView2<'_, f32>,
        extra: Option<ArrayView2<'_, f32>>,
        states: &[usize],
    ) -> ArrayView2<'w, f32> {
        let n = features.nrows();
        assert_eq!(features.ncols(), self.n_features, "feature width");
        assert_eq!(states.len(), n, "one automaton state per row");
        assert!(
            states.iter().all(|q| *q < self.n_states),
            "automaton state out of range"
        );
        ws.rows = n;
        if ws.ws.len() != self.nets.len() {
            ws.ws = vec![Workspace::default(); self.nets.len()];
        }
        let out_dim = self.n_outputs();
        match self.kind {
            NetworkKind::None => {
                self.nets[0].forward(&mut ws.ws[0], features, extra, None);
            }
            NetworkKind::Mask => {
                let blocks = (self.n_states > 1).then_some(states);
                self.nets[0].forward(&mut ws.ws[0], features, extra, blocks);
            }
            NetworkKind::Onehot => {
                grow(&mut ws.input, n, self.n_features + self.n_states);
                let mut inp = ws.input.slice_mut(s![..n, ..]);
                inp.fill(0.0);
                inp.slice_mut(s![.., ..self.n_features]).assign(&features);
                for (i, q) in states.iter().enumerate() {
                    inp[[i, self.n_features + q]] = 1.0;
                }
                self.nets[0].forward(&mut ws.ws[0], ws.input.slice(s![..n, ..]), extra, None);
            }
            NetworkKind::Separate => {
                ws.route.resize_with(self.n_states, Vec::new);
                ws.sub_in
                    .resize_with(self.n_states, || Array2::zeros((0, 0)));
                ws.sub_extra
                    .resize_with(self.n_states, || Array2::zeros((0, 0)));
                for r in &mut ws.route {
                    r.clear();
                }
                for (i, q) in states.iter().enumerate() {
                    ws.route[*q].push(i);
                }
                grow(&mut ws.out, n, out_dim);
                for q in 0..self.n_states {
                    let k = ws.route[q].len();
                    if k == 0 {
                        continue;
                    }
                    grow(&mut ws.sub_in[q], k, self.n_features);
                    for (j, &i) in ws.route[q].iter().enumerate() {
                        ws.sub_in[q].row_mut(j).assign(&features.row(i));
                    }
                    if let Some(e) = extra {
                        grow(&mut ws.sub_extra[q], k, e.ncols());
                        for (j, &i) in ws.route[q].iter().enumerate() {
                            ws.sub_extra[q].row_mut(j).assign(&e.row(i));
                        }
                    }
                    let y = self.nets[q].forward(
                        &mut ws.ws[q],
                        ws.sub_in[q].slice(s![..k, ..]),
                        extra.map(|_| ws.sub_extra[q].slice(s![..k, ..])),
                        None,
                    );
                    for (j, &i) in ws.route[q].iter().enumerate() {
                        ws.out.row_mut(i).assign(&y.row(j));
                    }
                }
                return ws.out.slice(s![..n, ..]);
            }
        }
        ws.ws[0].output()
    }

    /// Forward pass for one observation; returns the output row.
    pub fn forward_one<'w>(
        &self,
        ws: &'w mut AutoWorkspace,
        features: &[f32],
        state: usize,
    ) -> &'w [f32] {
        let x = ArrayView2::from_shape((1, features.len()), features).expect("one row");
        let y = self.forward(ws, x, &[state]);
        let y = y.to_slice().expect("contiguous output");
        // Re-borrow with the workspace's lifetime.
        y
    }

    /// Backward pass for the last [`AutoNet::forward`] on `ws`, accumulating gradients.
    pub fn backward(&mut self, ws: &mut AutoWorkspace, dout: ArrayView2<'_, f32>) {
        let n = ws.rows;
        assert_eq!(dout.nrows(), n, "gradient rows");
        if self.kind != NetworkKind::Separate {
            self.nets[0].backward(&mut ws.ws[0], dout);
            return;
        }
        ws.sub_d
            .resize_with(self.n_states, || Array2::zeros((0, 0)));
        let out_dim = self.n_outputs();
        for q in 0..self.n_states {
            let k = ws.route[q].len();
            if k == 0 {
                continue;
            }
            grow(&mut ws.sub_d[q], k, out_dim);
            for (j, &i) in ws.route[q].iter().enumerate() {
                ws.sub_d[q].row_mut(j).assign(&dout.row(i));
            }
            self.nets[q].backward(&mut ws.ws[q], ws.sub_d[q].slice(s![..k, ..]));
        }
    }

    /// After [`AutoNet::backward`]: the gradient with respect to the joined input, in the
    /// rows of the last forward pass (panics if the net has no join).
    pub fn extra_grad<'w>(&self, ws: &'w mut AutoWorkspace) -> ArrayView2<'w, f32> {
        let join = self.nets[0].spec().join.expect("a net with a joined input");
        let n = ws.rows;
        if self.kind != NetworkKind::Separate {
            return ws.ws[0].extra_grad(join);
        }
        grow(&mut ws.dextra, n, join.dim);
        for q in 0..self.n_states {
            if ws.route[q].is_empty() {
                continue;
            }
            let g = ws.ws[q].extra_grad(join);
            for (j, &i) in ws.route[q].iter().enumerate() {
                ws.dextra.row_mut(i).assign(&g.row(j));
            }
        }
        ws.dextra.slice(s![..n, ..])
    }

    /// Sets all gradients to 0.
    pub fn zero_grad(&mut self) {
        for n in &mut self.nets {
            n.zero_grad();
        }
    }

    /// Sum of squared gradients (for global norm clipping across networks).
    pub fn grad_sq_norm(&self) -> f64 {
        // Gradients outside a net's live ranges are always 0.
        self.nets
            .iter()
            .flat_map(|n| n.live().iter().flat_map(|r| &n.grads()[r.clone()]))
            .map(|g| f64::from(*g) * f64::from(*g))
            .sum()
    }

    /// Multiplies all gradients by `c`.
    pub fn scale_grads(&mut self, c: f32) {
        for n in &mut self.nets {
            for g in n.grads_mut() {
                *g *= c;
            }
        }
    }

    /// One Adam step of every net with learning rate `lr`.
    pub fn adam_step(&mut self, lr: f64) {
        for (n, a) in self.nets.iter_mut().zip(&mut self.adams) {
            let (p, g, live) = n.params_grads_live();
            a.step_ranges(p, g, lr, live);
        }
    }

    /// Whether every parameter is finite.
    pub fn params_finite(&self) -> bool {
        self.nets
            .iter()
            .all(|n| n.params().iter().all(|p| p.is_finite()))
    }

    /// Copies the parameters of `other` (same shape), e.g. into a target network.
    pub fn copy_from(&mut self, other: &AutoNet) {
        for (a, b) in self.nets.iter_mut().zip(&other.nets) {
            a.copy_from(b);
        }
    }

    /// `self ← τ·other + (1−τ)·self` (Polyak averaging of a target network).
    pub fn polyak_from(&mut self, other: &AutoNet, tau: f32) {
        for (a, b) in self.nets.iter_mut().zip(&other.nets) {
            a.polyak_from(b, tau);
        }
    }

    /// Adds the weights (and, with `with_adam`, the Adam moments) under `prefix`
    /// (`prefix.{net}.layers.{l}.weight`).
    pub fn save(&self, w: &mut TensorWriter, prefix: &str, with_adam: bool) {
        for (i, (n, a)) in self.nets.iter().zip(&self.adams).enumerate() {
            save_mlp(w, &format!("{prefix}.{i}"), n, with_adam.then_some(a));
        }
    }

    /// Reads what [`AutoNet::save`] wrote, checking shapes.
    pub fn load(
        &mut self,
        f: &TensorFile,
        prefix: &str,
        with_adam: bool,
    ) -> Result<(), AgentError> {
        for (i, (n, a)) in self.nets.iter_mut().zip(&mut self.adams).enumerate() {
            load_mlp(
                f,
                &format!("{prefix}.{i}"),
                n,
                if with_adam { Some(a) } else { None },
            )?;
        }
        Ok(())
    }

    /// The underlying networks (one, or one per state for `separate`).
    pub fn nets(&self) -> &[Mlp] {
        &self.nets
    }

    /// The underlying networks, mutably (tests set weights by hand).
    pub fn nets_mut(&mut self) -> &mut [Mlp] {
        &mut self.nets
    }

    /// Like [`AutoNet::save`], but a single network is written under `prefix` itself (as a
    /// plain [`Mlp`] would be, so checkpoints of automaton-blind agents keep their names);
    /// `separate` nets under `prefix.{q}`.
    pub fn save_flat(&self, w: &mut TensorWriter, prefix: &str, with_adam: bool) {
        if self.nets.len() == 1 {
            save_mlp(
                w,
                prefix,
                &self.nets[0],
                with_adam.then_some(&self.adams[0]),
            );
        } else {
            self.save(w, prefix, with_adam);
        }
    }

    /// Reads what [`AutoNet::save_flat`] wrote.
    pub fn load_flat(
        &mut self,
        f: &TensorFile,
        prefix: &str,
        with_adam: bool,
    ) -> Result<(), AgentError> {
        if self.nets.len() == 1 {
            let adam = if with_adam {
                Some(&mut self.adams[0])
            } else {
                None
            };
            load_mlp(f, prefix, &mut self.nets[0], adam)
        } else {
            self.load(f, prefix, with_adam)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use navrl_env::BoxSpace;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn space() -> ObsSpace {
        ObsSpace {
            features: BoxSpace::uniform(3, -1.0, 1.0),
            automata: vec![2, 2],
        }
    }

    fn all_kinds() -> [NetworkKind; 4] {
        [
            NetworkKind::Mask,
            NetworkKind::Onehot,
            NetworkKind::Separate,
            NetworkKind::None,
        ]
    }

    /// The batched forward equals row-by-row forwards, and the gradients of a batch equal
    /// the sum of the rows' gradients, for every kind.
    #[test]
    fn batches_agree_with_single_rows_for_every_kind() {
        for kind in all_kinds() {
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            let mut net = AutoNet::new(
                kind,
                &space(),
                &[6, 6],
                2,
                Activation::Tanh,
                AdamConfig::default(),
                &mut rng,
            );
            let x = Array2::from_shape_fn((5, 3), |_| rng.random_range(-1.0f32..1.0));
            let states = [0, 3, 1, 3, 2];
            let mut ws = AutoWorkspace::default();
            let y = net.forward(&mut ws, x.view(), &states).to_owned();
            net.zero_grad();
            net.backward(&mut ws, Array2::ones((5, 2)).view());
            let batch_grads: Vec<f32> =
                net.nets().iter().flat_map(|n| n.grads().to_vec()).collect();
            net.zero_grad();
            let mut ws1 = AutoWorkspace::default();
            for (i, &q) in states.iter().enumerate() {
                let row = net
                    .forward_one(&mut ws1, x.row(i).as_slice().unwrap(), q)
                    .to_vec();
                for (a, b) in row.iter().zip(y.row(i)) {
                    assert!((a - b).abs() < 1e-5, "{kind:?} row {i}");
                }
                net.backward(&mut ws1, Array2::ones((1, 2)).view());
            }
            let summed: Vec<f32> = net.nets().iter().flat_map(|n| n.grads().to_vec()).collect();
            for (a, b) in batch_grads.iter().zip(&summed) {
                assert!((a - b).abs() < 1e-4, "{kind:?}");
            }
        }
    }

    /// With `mask` and `separate`, rows of one automaton state leave other states' private
    /// parameters untouched; with `none` the automaton state changes nothing.
    #[test]
    fn states_are_isolated_where_the_design_says() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let x = [0.3f32, -0.2, 0.9];
        for kind in all_kinds() {
            let net = AutoNet::new(
                kind,
                &space(),
                &[4],
                2,
                Activation::Tanh,
                AdamConfig::default(),
                &mut rng,
            );
            let mut ws = AutoWorkspace::default();
            let a = net.forward_one(&mut ws, &x, 0).to_vec();
            let b = net.forward_one(&mut ws, &x, 3).to_vec();
            assert_eq!(kind == NetworkKind::None, a == b, "{kind:?}");
        }
        let mut net = AutoNet::new(
            NetworkKind::Separate,
            &space(),
            &[4],
            2,
            Activation::Tanh,
            AdamConfig::default(),
            &mut rng,
        );
        let mut ws = AutoWorkspace::default();
        net.forward(&mut ws, ArrayView2::from_shape((1, 3), &x).unwrap(), &[2]);
        net.zero_grad();
        net.backward(&mut ws, Array2::ones((1, 2)).view());
        for (q, n) in net.nets().iter().enumerate() {
            assert_eq!(q == 2, n.grads().iter().any(|g| *g != 0.0));
        }
    }

    #[test]
    fn kinds_parse_from_lowercase_names() {
        #[derive(Deserialize)]
        struct C {
            network: NetworkKind,
        }
        let c: C = toml::from_str("network = \"separate\"").unwrap();
        assert_eq!(c.network, NetworkKind::Separate);
        let err = toml::from_str::<C>("network = \"masked\"")
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("masked") && err.contains("onehot"), "{err}");
    }
}
