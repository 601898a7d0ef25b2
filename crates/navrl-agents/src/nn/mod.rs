//! # nn: the networks the agents need, written out by hand
//!
//! Multilayer perceptrons ([`Mlp`]) of linear layers with tanh or ReLU, the automaton block
//! mask, an input joined at a later layer (critics), [`Adam`], global gradient-norm clipping
//! ([`clip_grad_norm`]), orthogonal initialisation ([`orthogonal`]), and save/load of weights
//! and optimiser state as `safetensors` ([`save_mlp`], [`load_mlp`]).
//!
//! Why by hand: the agents need nothing but small MLPs, and for those a framework's per-call
//! overhead dominates (issue 4 measured a batch-64 update of an 8-64-64-5 net at 657 µs in
//! PyTorch and about 170 µs hand-written on `matrixmultiply`). Forward and backward passes
//! are explicit; every layer is checked against finite differences in the tests, and a
//! whole network's gradients against a stored PyTorch computation
//! (`tests/fixtures/torch_mlp.json`).
//!
//! Limits: `f32` only, dense layers only, one thread.

mod adam;
mod mlp;

pub use adam::{Adam, AdamConfig, clip_grad_norm};
pub use mlp::{Activation, Join, Mlp, MlpSpec, Workspace, fast_tanh, orthogonal};

use crate::AgentError;
use crate::checkpoint::{TensorFile, TensorWriter};

/// Adds `net`'s tensors under `prefix.` (e.g. `actor.layers.0.weight`) and, when given, its
/// Adam moments (`prefix.adam.m`, `prefix.adam.v`, and `prefix.adam.t` in the metadata).
pub fn save_mlp(w: &mut TensorWriter, prefix: &str, net: &Mlp, adam: Option<&Adam>) {
    for (name, shape, off) in net.tensor_layout() {
        let len = shape.iter().product::<usize>();
        w.add(
            format!("{prefix}.{name}"),
            &shape,
            &net.params()[off..off + len],
        );
    }
    if let Some(a) = adam {
        let (m, v) = a.moments();
        w.add(format!("{prefix}.adam.m"), &[m.len()], m);
        w.add(format!("{prefix}.adam.v"), &[v.len()], v);
        w.meta(format!("{prefix}.adam.t"), a.steps().to_string());
    }
}

/// Reads what [`save_mlp`] wrote into `net` (and `adam`), checking every shape.
pub fn load_mlp(
    f: &TensorFile,
    prefix: &str,
    net: &mut Mlp,
    adam: Option<&mut Adam>,
) -> Result<(), AgentError> {
    for (name, shape, off) in net.tensor_layout() {
        let len = shape.iter().product::<usize>();
        f.read_into(
            &format!("{prefix}.{name}"),
            &shape,
            &mut net.params_mut()[off..off + len],
        )?;
    }
    if let Some(a) = adam {
        let n = net.params().len();
        let m = f.get(&format!("{prefix}.adam.m"), &[n])?;
        let v = f.get(&format!("{prefix}.adam.v"), &[n])?;
        let key = format!("{prefix}.adam.t");
        let t = f
            .metadata()
            .get(&key)
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| AgentError::Checkpoint {
                path: String::new(),
                message: format!("metadata {key} missing"),
            })?;
        a.restore(&m, &v, t);
    }
    Ok(())
}

#[cfg(test)]
mod tests;
