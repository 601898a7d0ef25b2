//! Checkpoint plumbing shared by the agents: atomic file writes, `safetensors` tensor files
//! (which PyTorch users open with `safetensors.torch.load_file`), and JSON state files.
//!
//! A checkpoint is a folder. Each agent writes `<name>.json` (format version, configuration,
//! spaces, counters, schedule positions, RNG state) and `<name>.safetensors` (weights and
//! optimiser moments, `f32`), optionally more tensor files (a replay memory). Every file is
//! written to a temporary file in the same folder and renamed into place, so a crash leaves
//! the previous checkpoint intact. Loading checks the format version, the spaces, and every
//! tensor's shape, and names the file and the tensor on a mismatch.

use crate::AgentError;
use navrl_env::{ObsSpace, Space};
use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

fn ck_err(path: &Path, message: impl Into<String>) -> AgentError {
    AgentError::Checkpoint {
        path: path.display().to_string(),
        message: message.into(),
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, flushed and
/// synced, then renamed over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), AgentError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .ok_or_else(|| ck_err(path, "not a file path"))?
        .to_string_lossy();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(|e| ck_err(path, format!("write failed: {e}")))
}

/// Serialises `value` as pretty JSON to `path`, atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), AgentError> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| ck_err(path, format!("serialising: {e}")))?;
    write_atomic(path, text.as_bytes())
}

/// Reads JSON from `path`, naming the file, line and column on a parse error.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, AgentError> {
    let text = std::fs::read_to_string(path).map_err(|e| ck_err(path, e.to_string()))?;
    serde_json::from_str(&text).map_err(|e| {
        ck_err(
            path,
            format!("line {} column {}: {e}", e.line(), e.column()),
        )
    })
}

/// The identity every agent's checkpoint JSON starts with: format version, agent name, and
/// the spaces it was trained on (as their `Debug` text).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Identity<'a> {
    /// Format version of the agent's state file.
    pub format: u32,
    /// The agent's name (`"ppo"`, `"dqn"`, `"ddpg"`, `"td3"`).
    pub agent: &'a str,
    /// The observation space.
    pub obs_space: &'a str,
    /// The action space.
    pub action_space: &'a str,
}

/// How a checkpoint names a space it was saved for: its `Debug` text. Saving and
/// [`check_identity`] both use this, so the two sides always agree.
pub fn space_text(space: &impl std::fmt::Debug) -> String {
    format!("{space:?}")
}

/// Checks that a checkpoint's `saved` identity (read from `path`) is that of the agent loading
/// it: state format `format`, name `agent`, built for `obs_space` and `act_space`. The error
/// names the file and both sides when it is not.
pub fn check_identity(
    path: &Path,
    saved: Identity<'_>,
    format: u32,
    agent: &str,
    obs_space: &ObsSpace,
    act_space: &Space,
) -> Result<(), AgentError> {
    if saved.format != format || saved.agent != agent {
        return Err(ck_err(
            path,
            format!(
                "format {} of agent {:?}, expected {format} of {agent:?}",
                saved.format, saved.agent
            ),
        ));
    }
    let (obs, act) = (space_text(obs_space), space_text(act_space));
    if saved.obs_space != obs || saved.action_space != act {
        return Err(ck_err(
            path,
            format!(
                "saved for observation space {} and action space {}, this agent has {obs} and {act}",
                saved.obs_space, saved.action_space
            ),
        ));
    }
    Ok(())
}

/// Collects named `f32` tensors and writes them as one `safetensors` file.
#[derive(Debug, Default)]
pub struct TensorWriter {
    tensors: Vec<(String, Vec<usize>, Vec<u8>)>,
    meta: HashMap<String, String>,
}

impl TensorWriter {
    /// An empty writer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a tensor (`data.len()` must equal the product of `shape`).
    pub fn add(&mut self, name: impl Into<String>, shape: &[usize], data: &[f32]) {
        assert_eq!(shape.iter().product::<usize>(), data.len(), "tensor shape");
        let bytes = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.tensors.push((name.into(), shape.to_vec(), bytes));
    }

    /// Adds a string to the file's metadata.
    pub fn meta(&mut self, key: impl Into<String>, value: impl Into<String>) {
        self.meta.insert(key.into(), value.into());
    }

    /// Writes the file atomically.
    pub fn write(&self, path: &Path) -> Result<(), AgentError> {
        let views = self
            .tensors
            .iter()
            .map(|(n, s, b)| {
                TensorView::new(Dtype::F32, s.clone(), b)
                    .map(|v| (n.clone(), v))
                    .map_err(|e| ck_err(path, format!("tensor {n}: {e}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let meta = (!self.meta.is_empty()).then(|| self.meta.clone());
        let bytes = safetensors::serialize(views, meta)
            .map_err(|e| ck_err(path, format!("serialising: {e}")))?;
        write_atomic(path, &canonical_header(bytes))
    }
}

/// `bytes` (a serialised safetensors file) with its metadata keys in sorted order.
/// `safetensors::serialize` takes the metadata as a `HashMap`, whose iteration order differs
/// from process to process, so the same tensors would give different files (a checkpoint
/// written by another process, a Ray worker say, would not be byte-identical). Sorting keeps
/// the header's length, so the data offsets stay valid; anything unexpected leaves `bytes`
/// as they are.
fn canonical_header(mut bytes: Vec<u8>) -> Vec<u8> {
    let Some(n) = bytes
        .get(..8)
        .and_then(|b| <[u8; 8]>::try_from(b).ok())
        .map(|b| u64::from_le_bytes(b) as usize)
    else {
        return bytes;
    };
    let Some(Ok(serde_json::Value::Object(header))) = bytes
        .get(8..8 + n)
        .map(serde_json::from_slice::<serde_json::Value>)
    else {
        return bytes;
    };
    let mut sorted = serde_json::Map::new();
    if let Some(serde_json::Value::Object(meta)) = header.get("__metadata__") {
        let meta: std::collections::BTreeMap<&String, &serde_json::Value> = meta.iter().collect();
        let Ok(v) = serde_json::to_value(meta) else {
            return bytes;
        };
        sorted.insert("__metadata__".into(), v);
    }
    for (k, v) in header {
        if k != "__metadata__" {
            sorted.insert(k, v);
        }
    }
    match serde_json::to_vec(&serde_json::Value::Object(sorted)) {
        Ok(text) if text.len() <= n => {
            bytes[8..8 + text.len()].copy_from_slice(&text);
            bytes[8 + text.len()..8 + n].fill(b' ');
            bytes
        }
        _ => bytes,
    }
}

/// A `safetensors` file read back, with checked access by name and shape.
#[derive(Debug)]
pub struct TensorFile {
    path: String,
    bytes: Vec<u8>,
}

impl TensorFile {
    /// Reads and validates the file's header.
    pub fn read(path: &Path) -> Result<Self, AgentError> {
        let bytes = std::fs::read(path).map_err(|e| ck_err(path, e.to_string()))?;
        SafeTensors::deserialize(&bytes).map_err(|e| ck_err(path, format!("invalid: {e}")))?;
        Ok(Self {
            path: path.display().to_string(),
            bytes,
        })
    }

    fn err(&self, message: String) -> AgentError {
        AgentError::Checkpoint {
            path: self.path.clone(),
            message,
        }
    }

    /// Copies tensor `name` into `out`, checking its dtype and that its shape is `shape`.
    pub fn read_into(
        &self,
        name: &str,
        shape: &[usize],
        out: &mut [f32],
    ) -> Result<(), AgentError> {
        let st = SafeTensors::deserialize(&self.bytes).map_err(|e| self.err(e.to_string()))?;
        let t = st
            .tensor(name)
            .map_err(|_| self.err(format!("tensor {name} missing")))?;
        if t.dtype() != Dtype::F32 {
            return Err(self.err(format!(
                "tensor {name}: dtype {:?}, expected F32",
                t.dtype()
            )));
        }
        if t.shape() != shape {
            return Err(self.err(format!(
                "tensor {name}: shape {:?}, expected {shape:?}",
                t.shape()
            )));
        }
        assert_eq!(out.len(), shape.iter().product::<usize>(), "output length");
        for (o, c) in out.iter_mut().zip(t.data().chunks_exact(4)) {
            *o = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
        }
        Ok(())
    }

    /// Tensor `name` as a new vector (shape checked).
    pub fn get(&self, name: &str, shape: &[usize]) -> Result<Vec<f32>, AgentError> {
        let mut v = vec![0.0; shape.iter().product()];
        self.read_into(name, shape, &mut v)?;
        Ok(v)
    }

    /// The shape of tensor `name`, if present.
    pub fn shape(&self, name: &str) -> Option<Vec<usize>> {
        let st = SafeTensors::deserialize(&self.bytes).ok()?;
        st.tensor(name).ok().map(|t| t.shape().to_vec())
    }

    /// The file's metadata strings.
    pub fn metadata(&self) -> HashMap<String, String> {
        SafeTensors::read_metadata(&self.bytes)
            .ok()
            .and_then(|(_, m)| m.metadata().clone())
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_tensors_and_metadata_give_the_same_bytes() {
        let dir = std::env::temp_dir().join(format!("navrl-ck-canon-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let keys: Vec<String> = (0..12).map(|i| format!("key{i}")).collect();
        let write = |order: &mut dyn Iterator<Item = &String>, name: &str| {
            let mut w = TensorWriter::new();
            w.add("b", &[2], &[1.0, 2.0]);
            w.add("a", &[1, 3], &[3.0, 4.0, 5.0]);
            for k in order {
                w.meta(k.clone(), format!("v-{k}"));
            }
            let p = dir.join(name);
            w.write(&p).unwrap();
            std::fs::read(p).unwrap()
        };
        let one = write(&mut keys.iter(), "one.safetensors");
        let two = write(&mut keys.iter().rev(), "two.safetensors");
        assert_eq!(one, two);
        let f = TensorFile::read(&dir.join("two.safetensors")).unwrap();
        assert_eq!(f.metadata().len(), 12);
        assert_eq!(f.metadata()["key7"], "v-key7");
        std::fs::remove_dir_all(&dir).ok();
    }
}
