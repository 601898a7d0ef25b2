//! Tiny environments with known optimal behaviour, for tests of wrappers and learners.

use crate::{Action, BoxSpace, Env, Info, Labels, Obs, ObsSpace, Space, Step};

/// A one-dimensional corridor of `len` cells. The agent starts in cell 0; action 1 moves
/// right, action 0 moves left (clamped at 0). Reaching cell `len - 1` terminates with reward
/// 1; every other step pays 0. The feature is the cell index. Labels: proposition `"end"`
/// holds in the last cell, proposition `"start"` in cell 0.
///
/// The optimal policy always moves right and takes `len - 1` steps.
#[derive(Debug, Clone)]
pub struct Corridor {
    len: usize,
    pos: usize,
}

impl Corridor {
    /// A corridor of `len >= 2` cells.
    pub fn new(len: usize) -> Self {
        assert!(len >= 2, "a corridor needs at least two cells");
        Self { len, pos: 0 }
    }

    fn labels(&self) -> Labels {
        let mut l = Labels::EMPTY;
        if self.pos == 0 {
            l.insert(1);
        }
        if self.pos + 1 == self.len {
            l.insert(0);
        }
        l
    }
}

impl Env for Corridor {
    fn observation_space(&self) -> ObsSpace {
        ObsSpace::features(BoxSpace::uniform(1, 0.0, (self.len - 1) as f32))
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: 2 }
    }

    fn propositions(&self) -> Vec<String> {
        vec!["end".into(), "start".into()]
    }

    fn reset(&mut self, _seed: Option<u64>) -> (Obs, Info) {
        self.pos = 0;
        let info = Info {
            labels: self.labels(),
            ..Info::default()
        };
        (Obs::features(vec![0.0]), info)
    }

    fn step(&mut self, action: &Action) -> Step {
        match action {
            Action::Discrete(1) => self.pos = (self.pos + 1).min(self.len - 1),
            _ => self.pos = self.pos.saturating_sub(1),
        }
        let terminated = self.pos + 1 == self.len;
        Step {
            obs: Obs::features(vec![self.pos as f32]),
            reward: if terminated { 1.0 } else { 0.0 },
            terminated,
            truncated: false,
            info: Info {
                labels: self.labels(),
                success: Some(terminated),
                ..Info::default()
            },
        }
    }
}
