//! Small environments for the agents' unit tests.

use navrl_env::{Action, BoxSpace, Env, Info, Obs, ObsSpace, Space, Step};

/// A corridor of `len` cells that must be walked to the far end (automaton state 0 → 1) and
/// back to the start (terminates with reward 1). The feature is the position; the automaton
/// state says which leg the agent is on, so a policy that ignores it cannot be optimal.
#[derive(Debug, Clone)]
pub struct ThereAndBack {
    pub len: usize,
    pos: usize,
    q: u32,
}

impl ThereAndBack {
    pub fn new(len: usize) -> Self {
        Self { len, pos: 0, q: 0 }
    }
    fn obs(&self) -> Obs {
        Obs {
            features: vec![self.pos as f32 / (self.len - 1) as f32],
            automata: vec![self.q],
        }
    }
}

impl Env for ThereAndBack {
    fn observation_space(&self) -> ObsSpace {
        ObsSpace {
            features: BoxSpace::uniform(1, 0.0, 1.0),
            automata: vec![2],
        }
    }
    fn action_space(&self) -> Space {
        Space::Discrete { n: 2 }
    }
    fn reset(&mut self, _seed: Option<u64>) -> (Obs, Info) {
        self.pos = 0;
        self.q = 0;
        (self.obs(), Info::default())
    }
    fn step(&mut self, action: &Action) -> Step {
        if matches!(action, Action::Discrete(1)) {
            self.pos = (self.pos + 1).min(self.len - 1);
        } else {
            self.pos = self.pos.saturating_sub(1);
        }
        let mut reward = 0.0;
        let mut terminated = false;
        if self.q == 0 && self.pos + 1 == self.len {
            self.q = 1;
            reward = 0.2;
        } else if self.q == 1 && self.pos == 0 {
            terminated = true;
            reward = 1.0;
        }
        Step {
            obs: self.obs(),
            reward,
            terminated,
            truncated: false,
            info: Info {
                success: Some(terminated),
                ..Info::default()
            },
        }
    }
}

/// Never terminates and pays 1 per step; one constant feature. Under a time limit the
/// value of the state is `1/(1−γ)` only if truncation is bootstrapped.
#[derive(Debug, Clone, Default)]
pub struct Forever;

impl Env for Forever {
    fn observation_space(&self) -> ObsSpace {
        ObsSpace::features(BoxSpace::uniform(1, 0.0, 1.0))
    }
    fn action_space(&self) -> Space {
        Space::Discrete { n: 2 }
    }
    fn reset(&mut self, _seed: Option<u64>) -> (Obs, Info) {
        (Obs::features(vec![0.5]), Info::default())
    }
    fn step(&mut self, _action: &Action) -> Step {
        Step {
            obs: Obs::features(vec![0.5]),
            reward: 1.0,
            terminated: false,
            truncated: false,
            info: Info::default(),
        }
    }
}

/// One-step episodes: observe `x` uniform in [-1, 1], act `a` in [-1, 1], reward `−(a−x)²`.
#[derive(Debug, Clone)]
pub struct Imitate {
    x: f32,
    rng: rand_chacha::ChaCha8Rng,
}

impl Default for Imitate {
    fn default() -> Self {
        use rand::SeedableRng;
        Self {
            x: 0.0,
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(0),
        }
    }
}

impl Env for Imitate {
    fn observation_space(&self) -> ObsSpace {
        ObsSpace::features(BoxSpace::uniform(1, -1.0, 1.0))
    }
    fn action_space(&self) -> Space {
        Space::Box(BoxSpace::uniform(1, -1.0, 1.0))
    }
    fn reset(&mut self, seed: Option<u64>) -> (Obs, Info) {
        use rand::{Rng, SeedableRng};
        if let Some(s) = seed {
            self.rng = rand_chacha::ChaCha8Rng::seed_from_u64(s);
        }
        self.x = self.rng.random_range(-1.0..1.0);
        (Obs::features(vec![self.x]), Info::default())
    }
    fn step(&mut self, action: &Action) -> Step {
        let a = action.as_continuous().map_or(0.0, |v| v[0]);
        Step {
            obs: Obs::features(vec![self.x]),
            reward: -f64::from((a - self.x).powi(2)),
            terminated: true,
            truncated: false,
            info: Info::default(),
        }
    }
}
