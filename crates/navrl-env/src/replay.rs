//! Episode replays: what an evaluation stores so that a report can redraw an episode later.
//!
//! An environment describes its static world once with [`Env::scene`](crate::Env::scene)
//! (grid cells or obstacle geometry) and, when asked while recording, its moving parts with
//! [`Env::snapshot`](crate::Env::snapshot) (target, laser beams, moving obstacles). Both
//! default to `None`, and cost nothing unless a recorder calls them.
//!
//! The JSON form of [`EpisodeReplay`] is the file format of `episodes.json` in a run folder.

use crate::{Action, Labels, Pose};
use serde::{Deserialize, Serialize};

/// A cell of a grid world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Column (x of the cell centre).
    pub col: u32,
    /// Row (y of the cell centre).
    pub row: u32,
    /// `"wall"` or a colour name (`"red"`, `"yellow"`, ...).
    pub kind: String,
}

/// The static world an episode happens in, in the environment's own coordinates.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Which environment drew it, e.g. `"sapientino"` or `"diffdrive"`.
    pub env: String,
    /// Bounds of the world: `[min_x, min_y, max_x, max_y]`.
    pub bounds: [f64; 4],
    /// Whether y grows downward (Sapientino's rows) rather than upward (a ROS map).
    pub y_down: bool,
    /// Non-blank cells of a grid world (each spans ±0.5 around its centre).
    pub cells: Vec<Cell>,
    /// Wall segments `[x1, y1, x2, y2]`.
    pub segments: Vec<[f64; 4]>,
    /// Static circular obstacles `[x, y, r]`.
    pub circles: Vec<[f64; 3]>,
    /// The robot's radius, for drawing.
    pub robot_radius: f64,
    /// Laser beam angles relative to the heading, radians, when they are the same at every
    /// step (then snapshots store only [`Snapshot::ranges`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub beam_angles: Vec<f32>,
    /// Named places (a diffdrive map's regions), in map order: what a mission's propositions
    /// name. Absent (older files, worlds without places): none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub regions: Vec<SceneRegion>,
}

/// A named place of a [`Scene`]: a disc or a polygon with its proposition name.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SceneRegion {
    /// The proposition name.
    pub name: String,
    /// A disc `[x, y, r]`; `None` for a polygon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub circle: Option<[f64; 3]>,
    /// A polygon's vertices `[x, y]`, in order; empty for a disc.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub points: Vec<[f64; 2]>,
}

/// The moving parts of a world at one step.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// The current target `[x, y]`, if the task has one.
    pub target: Option<[f64; 2]>,
    /// Laser beams as `(angle relative to the heading, measured range)`, for lasers whose
    /// angles the scene does not list.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub beams: Vec<[f32; 2]>,
    /// Measured ranges of the scene's [`Scene::beam_angles`], in order (the compact form).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ranges: Vec<f32>,
    /// Moving obstacles `[x, y, r]`.
    pub moving: Vec<[f64; 3]>,
}

impl Snapshot {
    /// The beams as `(angle relative to the heading, range)`, from either form.
    pub fn beam_pairs(&self, scene: &Scene) -> Vec<(f64, f64)> {
        let explicit = self
            .beams
            .iter()
            .map(|b| (f64::from(b[0]), f64::from(b[1])));
        let compact = scene
            .beam_angles
            .iter()
            .zip(&self.ranges)
            .map(|(a, r)| (f64::from(*a), f64::from(*r)));
        explicit.chain(compact).collect()
    }
}

/// One recorded step (index 0 is the reset: no action, no reward).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReplayStep {
    /// The agent's pose after the step.
    pub pose: Pose,
    /// The action that led here (`None` at the reset).
    pub action: Option<Action>,
    /// The reward received for it.
    pub reward: f64,
    /// Automaton states after the step.
    pub automata: Vec<u32>,
    /// Labels true after the step.
    pub labels: Labels,
    /// The moving parts, if the environment reports them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snapshot: Option<Snapshot>,
}

/// A whole recorded episode.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeReplay {
    /// The world.
    pub scene: Scene,
    /// The environment's proposition names (indexing [`ReplayStep::labels`]).
    pub propositions: Vec<String>,
    /// The steps, starting with the reset.
    pub steps: Vec<ReplayStep>,
    /// Sum of rewards.
    pub ret: f64,
    /// Whether the task was achieved.
    pub success: Option<bool>,
    /// The seed the episode was reset with, if any.
    pub seed: Option<u64>,
}

impl EpisodeReplay {
    /// Whether proposition `name` holds at the last recorded step (e.g. `"collision"`: the
    /// episode ended in one).
    pub fn ends_with(&self, name: &str) -> bool {
        let index = self.propositions.iter().position(|p| p == name);
        match (index, self.steps.last()) {
            (Some(i), Some(step)) => step.labels.contains(i),
            _ => false,
        }
    }
}
