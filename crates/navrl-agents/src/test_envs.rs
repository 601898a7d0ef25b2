//! Small environments for the agents' unit tests.

use navrl_env::{Action, BoxSpace, Env, Info, Obs, ObsSpace, Space, Step};

/// A corridor of `len` cells that must be walked to the far end (automaton state 0 → 1) and
/// back to the start (terminates with reward 1). The feature is the position; the automaton
/// state says which leg the agent is on, so a policy that ignores it cannot be optimal.
#[derive(Debug, Clone)]
pub struct ThereAndBack {
    pub len: usize,
    /// Report the other automaton state's outcome in `info.counterfactuals` (as the
    /// temporal-goal wrapper does when asked).
    pub counterfactuals: bool,
    pos: usize,
    q: u32,
}

impl ThereAndBack {
    pub fn new(len: usize) -> Self {
        Self {
            len,
            counterfactuals: false,
            pos: 0,
            q: 0,
        }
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
        let (q, reward, terminated) = self.automaton(self.q);
        let mut info = Info {
            success: Some(terminated),
            ..Info::default()
        };
        if self.counterfactuals {
            info.counterfactuals = (0..2)
                .map(|from| {
                    let (to, r, t) = self.automaton(from);
                    navrl_env::env::Counterfactual {
                        automata: vec![from],
                        next_automata: vec![to],
                        reward: r,
                        terminated: t,
                    }
                })
                .collect();
        }
        self.q = q;
        Step {
            obs: self.obs(),
            reward,
            terminated,
            truncated: false,
            info,
        }
    }
}

impl ThereAndBack {
    /// The automaton's move from state `from` at the current position.
    fn automaton(&self, from: u32) -> (u32, f64, bool) {
        if from == 0 && self.pos + 1 == self.len {
            (1, 0.2, false)
        } else if from == 1 && self.pos == 0 {
            (1, 1.0, true)
        } else {
            (from, 0.0, false)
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

/// [`ThereAndBack`] with a box action: the position `x ∈ [0, 1]` moves by `0.25·a` for
/// `a ∈ [-1, 1]`; reaching `x ≥ 0.9` moves the automaton 0 → 1 (reward 0.2), and then
/// `x ≤ 0.1` ends the episode with reward 1. Counterfactuals as [`ThereAndBack`]'s.
#[derive(Debug, Clone, Default)]
pub struct Shuttle {
    /// Report both automaton states' outcomes in `info.counterfactuals`.
    pub counterfactuals: bool,
    x: f32,
    q: u32,
}

impl Shuttle {
    /// A shuttle that reports counterfactuals (for CRM).
    pub fn with_counterfactuals() -> Self {
        Self {
            counterfactuals: true,
            ..Self::default()
        }
    }

    fn obs(&self) -> Obs {
        Obs {
            features: vec![self.x],
            automata: vec![self.q],
        }
    }

    fn automaton(&self, from: u32) -> (u32, f64, bool) {
        if from == 0 && self.x >= 0.9 {
            (1, 0.2, false)
        } else if from == 1 && self.x <= 0.1 {
            (1, 1.0, true)
        } else {
            (from, 0.0, false)
        }
    }
}

impl Env for Shuttle {
    fn observation_space(&self) -> ObsSpace {
        ObsSpace {
            features: BoxSpace::uniform(1, 0.0, 1.0),
            automata: vec![2],
        }
    }
    fn action_space(&self) -> Space {
        Space::Box(BoxSpace::uniform(1, -1.0, 1.0))
    }
    fn reset(&mut self, _seed: Option<u64>) -> (Obs, Info) {
        self.x = 0.3;
        self.q = 0;
        (self.obs(), Info::default())
    }
    fn step(&mut self, action: &Action) -> Step {
        let a = action
            .as_continuous()
            .map_or(0.0, |v| v[0])
            .clamp(-1.0, 1.0);
        self.x = (self.x + 0.25 * a).clamp(0.0, 1.0);
        let (q, reward, terminated) = self.automaton(self.q);
        let mut info = Info {
            success: Some(terminated),
            ..Info::default()
        };
        if self.counterfactuals {
            info.counterfactuals = (0..2)
                .map(|from| {
                    let (to, r, t) = self.automaton(from);
                    navrl_env::env::Counterfactual {
                        automata: vec![from],
                        next_automata: vec![to],
                        reward: r,
                        terminated: t,
                    }
                })
                .collect();
        }
        self.q = q;
        Step {
            obs: self.obs(),
            reward,
            terminated,
            truncated: false,
            info,
        }
    }
}
