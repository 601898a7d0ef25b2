//! Writes the fixture run folders under `crates/navrl-report/fixtures/` (committed; rerun
//! after a format change): two seeds of a Sapientino three-colour run and one differential-
//! drive navigation run, with hand-written controllers standing in for trained agents so
//! the episodes look like real ones (unicycle and wheel dynamics, beeps, a DFA, laser
//! beams), and a differential-drive mission run (the real world in mission mode: named
//! places, a DFA over them, two episodes). Seeded, so the files are identical on every run.
//!
//! `cargo run -p navrl-report --example make_fixtures` writes the fixtures;
//! `cargo run -p navrl-report --example make_fixtures -- big DIR STEPS` writes a large
//! synthetic run (one row per episode, about 20 steps an episode) for the load-time bench.

use navrl_env::replay::{Cell, EpisodeReplay, ReplayStep, Scene, Snapshot};
use navrl_env::{Action, Labels, Pose};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn write(dir: &Path, name: &str, text: &str) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join(name), text).unwrap();
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    // Box-Muller, enough for fixture noise.
    let u: f64 = rng.random_range(1e-12..1.0);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

// ---------------------------------------------------------------- Sapientino

/// report-map3: blue at (7, 0), red at (0, 2), yellow at (4, 3); 8 × 4.
fn sapientino_scene() -> Scene {
    let cells = [(7, 0, "blue"), (0, 2, "red"), (4, 3, "yellow")]
        .iter()
        .map(|&(col, row, kind)| Cell {
            col,
            row,
            kind: kind.into(),
        })
        .collect();
    Scene {
        env: "sapientino".into(),
        bounds: [-0.5, -0.5, 7.5, 3.5],
        y_down: true,
        cells,
        segments: vec![],
        circles: vec![],
        robot_radius: 0.25,
        beam_angles: vec![],
        regions: vec![],
    }
}

const COLOURS: [&str; 3] = ["red", "yellow", "blue"];

const FORMULA: &str = "<!red*; red; !yellow*; yellow; !blue*; blue>end";

/// The goal's minimal DFA, compiled by navrl-logic over one-colour beeps.
fn sapientino_dfa() -> navrl_logic::Dfa {
    navrl_logic::Config::new(navrl_logic::Logic::Ldlf)
        .alphabet(navrl_logic::Alphabet::AtMostOne)
        .compile(FORMULA)
        .expect("the three-colour formula compiles")
}

/// `automata.json`: one goal, with navrl-logic's JSON export as its `dfa`.
fn automata_json() -> String {
    let dfa: serde_json::Value = serde_json::from_str(&sapientino_dfa().to_json()).unwrap();
    let v = serde_json::json!([{
        "name": "three colours",
        "formula": FORMULA,
        "alphabet": "AtMostOne",
        "dfa": dfa,
    }]);
    serde_json::to_string_pretty(&v).unwrap()
}

/// Drives gym-sapientino's continuous command set (0 left, 1 forward, 2 right, 3 backward,
/// 4 beep, 5 no-op; 10° turns, acceleration 0.2, speed in [0, 0.4]) to the cells in `plan`.
fn sapientino_episode(plan: &[(i32, i32)], seed: u64) -> EpisodeReplay {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut x, mut y, mut th, mut v) = (0.0f64, 0.0f64, PI / 2.0, 0.0f64);
    let dfa = sapientino_dfa();
    let mut q = dfa.initial();
    let mut steps = vec![ReplayStep {
        pose: Pose { x, y, theta: th },
        action: None,
        reward: 0.0,
        automata: vec![q],
        labels: Labels::EMPTY,
        snapshot: None,
    }];
    let colour_at = |cx: i32, cy: i32| match (cx, cy) {
        (7, 0) => Some(2),
        (0, 2) => Some(0),
        (4, 3) => Some(1),
        _ => None,
    };
    let mut ret = 0.0;
    let mut goal = 0;
    let turn = 10f64.to_radians();
    while steps.len() <= 400 && goal < plan.len() {
        let (tx, ty) = (f64::from(plan[goal].0), f64::from(plan[goal].1));
        let here = (x.round() as i32, y.round() as i32) == plan[goal];
        let want = (-(ty - y)).atan2(tx - x);
        let mut diff = want - th;
        while diff > PI {
            diff -= 2.0 * PI;
        }
        while diff < -PI {
            diff += 2.0 * PI;
        }
        let dist = ((tx - x).powi(2) + (ty - y).powi(2)).sqrt();
        // An occasional hesitation, as a greedy but imperfect policy has.
        let action = if rng.random::<f64>() < 0.04 {
            5
        } else if here && v == 0.0 {
            4
        } else if here || (dist < 0.45 && v > 0.2) || (diff.abs() > 0.5 && v > 0.0) {
            3
        } else if diff.abs() > turn * 0.6 && dist > 0.3 {
            if diff > 0.0 { 0 } else { 2 }
        } else {
            1
        };
        match action {
            0 => th += turn,
            2 => th -= turn,
            1 => v = (v + 0.2).min(0.4),
            3 => v = (v - 0.2).max(0.0),
            _ => {}
        }
        x = (x + v * th.cos()).clamp(0.0, 7.0);
        y = (y - v * th.sin()).clamp(0.0, 3.0);
        let mut labels = Labels::EMPTY;
        let mut beeped: Vec<&str> = Vec::new();
        if action == 4 {
            if let Some(c) = colour_at(x.round() as i32, y.round() as i32) {
                labels = Labels::single(c);
                beeped.push(COLOURS[c]);
            }
            goal += 1;
        }
        // The temporal goal steps on every step, beep or not.
        let nq = dfa.step(q, &dfa.letter(&beeped).unwrap());
        let closer = dfa.distance_to_accept(nq) < dfa.distance_to_accept(q)
            && dfa.distance_to_accept(nq).is_some();
        let reward = if closer { 500.0 / 3.0 } else { 0.0 };
        q = nq;
        ret += reward;
        steps.push(ReplayStep {
            pose: Pose {
                x,
                y,
                theta: th.rem_euclid(2.0 * PI),
            },
            action: Some(Action::Discrete(action)),
            reward,
            automata: vec![q],
            labels,
            snapshot: None,
        });
        if dfa.is_accepting(q) {
            break;
        }
    }
    EpisodeReplay {
        scene: sapientino_scene(),
        propositions: COLOURS.iter().map(|s| (*s).to_string()).collect(),
        steps,
        ret,
        success: Some(dfa.is_accepting(q)),
        seed: Some(seed),
    }
}

fn sapientino_run(dir: &Path, seed: u64, episodes: usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let config = format!(
        "# navrl run configuration (resolved)\nseed = {seed}\n\n[env]\nname = \"sapientino\"\nmap = \"report-map3\"\ncommands = \"continuous\"\nmax_steps = 400\nmax_velocity = 0.4\nacceleration = 0.2\nangular_speed = 10.0\n\n[goal]\nformula = \"<!red*; red; !yellow*; yellow; !blue*; blue>end\"\ntg_reward = 500.0\ngoal_reward_reduction_rate = 1.0\n\n[agent]\nalgorithm = \"dqn\"\ndouble = true\nhidden_size = 32\nautomaton_input = \"mask\"\ngamma = 0.99\nlr = 0.0005\nbatch_size = 64\nbuffer_size = 100000\ntarget_update = 1000\n\n[agent.epsilon]\nstart = 1.0\nend = 0.05\ndecay_steps = 150000\n\n[train]\nepisodes = {episodes}\neval_every = 100\neval_episodes = 50\n"
    );
    write(dir, "config.toml", &config);
    let mut csv = String::from(
        "episode,global_step,return,length,success,epsilon,loss,lr,automaton_state,wall_time\n",
    );
    let mut step = 0u64;
    let mut wall = 0.0;
    let mid = episodes as f64 * if seed == 1 { 0.42 } else { 0.5 };
    for e in 1..=episodes {
        let p = sigmoid((e as f64 - mid) / (episodes as f64 * 0.08));
        // Stages reached: each colour is an independent-ish hurdle that learning removes.
        let mut stage = 0;
        for k in 0..3 {
            let pk =
                sigmoid((e as f64 - mid * (0.55 + 0.25 * k as f64)) / (episodes as f64 * 0.07));
            if stage == k && rng.random::<f64>() < pk.max(0.03) {
                stage += 1;
            }
        }
        let success = stage == 3;
        let length = if success {
            (75.0 + 260.0 * (1.0 - p) + 12.0 * gauss(&mut rng)).clamp(40.0, 399.0) as u64
        } else {
            400
        };
        step += length;
        let eps = (1.0 - 0.95 * step as f64 / 150_000.0).max(0.05);
        let ret = 500.0 / 3.0 * stage as f64;
        let loss = if step < 2000 {
            String::new()
        } else {
            format!(
                "{:.4}",
                (40.0 * (-(step as f64) / 60_000.0).exp() + 3.0 + 6.0 * p * (1.0 - p))
                    * (1.0 + 0.25 * gauss(&mut rng)).abs()
            )
        };
        let lr = 0.0005 * (1.0 - 0.5 * e as f64 / episodes as f64);
        wall += length as f64 * 0.0009 * (1.0 + 0.1 * rng.random::<f64>());
        writeln!(
            csv,
            "{e},{step},{ret:.2},{length},{success},{eps:.4},{loss},{lr:.6},{stage},{wall:.3}"
        )
        .unwrap();
    }
    write(dir, "metrics.csv", &csv);
    let eps = [
        sapientino_episode(&[(0, 2), (4, 3), (7, 0)], 1000 + seed),
        // An out-of-order beep on yellow first: the DFA stays in q0 (the `!red*` loop).
        sapientino_episode(&[(4, 3), (0, 2), (4, 3), (7, 0)], 2000 + seed),
    ];
    let lengths: Vec<f64> = eps.iter().map(|e| (e.steps.len() - 1) as f64).collect();
    let eval = serde_json::json!({
        "episodes": 50,
        "success_rate": if seed == 1 { 0.96 } else { 0.9 },
        "mean_return": if seed == 1 { 486.67 } else { 473.33 },
        "mean_length": lengths.iter().sum::<f64>() / lengths.len() as f64 + 4.2,
        "std_return": if seed == 1 { 45.1 } else { 61.0 },
        "checkpoint": format!("checkpoints/episode-{episodes}"),
        "automaton_states_reached": { "q0": 0, "q1": 1, "q2": if seed == 1 { 1 } else { 4 }, "q3": if seed == 1 { 48 } else { 45 } },
    });
    write(
        dir,
        "eval.json",
        &serde_json::to_string_pretty(&eval).unwrap(),
    );
    write(dir, "episodes.json", &serde_json::to_string(&eps).unwrap());
    write(dir, "automata.json", &automata_json());
}

// ---------------------------------------------------------------- navigation

struct World {
    segments: Vec<[f64; 4]>,
    circles: Vec<[f64; 3]>,
}

/// Distance along a ray from (x, y) in direction (dx, dy) to the first segment or circle.
fn cast(w: &World, moving: &[[f64; 3]], x: f64, y: f64, dx: f64, dy: f64, max: f64) -> f64 {
    let mut best = max;
    for s in &w.segments {
        let (ex, ey) = (s[2] - s[0], s[3] - s[1]);
        let den = dx * ey - dy * ex;
        if den.abs() < 1e-12 {
            continue;
        }
        let t = ((s[0] - x) * ey - (s[1] - y) * ex) / den;
        let u = ((s[0] - x) * dy - (s[1] - y) * dx) / den;
        if t > 0.0 && (0.0..=1.0).contains(&u) {
            best = best.min(t);
        }
    }
    for c in w.circles.iter().chain(moving) {
        let (fx, fy) = (x - c[0], y - c[1]);
        let b = fx * dx + fy * dy;
        let disc = b * b - (fx * fx + fy * fy - c[2] * c[2]);
        if disc >= 0.0 {
            let t = -b - disc.sqrt();
            if t > 0.0 {
                best = best.min(t);
            }
        }
    }
    best
}

fn nav_episode(seed: u64) -> EpisodeReplay {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut segments = vec![
        [-2.0, -2.0, 2.0, -2.0],
        [2.0, -2.0, 2.0, 2.0],
        [2.0, 2.0, -2.0, 2.0],
        [-2.0, 2.0, -2.0, -2.0],
    ];
    segments.push([-0.6, 0.4, 0.9, 0.4]);
    segments.push([0.9, 0.4, 0.9, 1.1]);
    let world = World {
        segments,
        circles: vec![[-1.1, -0.7, 0.25], [1.0, -1.1, 0.3], [-1.3, 1.2, 0.2]],
    };
    let targets = [[1.4, 1.5], [-1.5, -1.5]];
    let (mut x, mut y, mut th) = (-1.5f64, 0.0f64, 0.0f64);
    let r = 0.105; // TurtleBot3 Burger
    let beams: Vec<f64> = (0..24).map(|k| -PI + k as f64 * 2.0 * PI / 24.0).collect();
    let moving_at = |t: usize| vec![[0.2 + 0.6 * (t as f64 * 0.05).sin(), -0.5, 0.15]];
    let snap = |x: f64, y: f64, th: f64, t: usize, target: [f64; 2]| {
        let moving = moving_at(t);
        Snapshot {
            target: Some(target),
            beams: beams
                .iter()
                .map(|&a| {
                    [
                        a as f32,
                        cast(&world, &moving, x, y, (th + a).cos(), (th + a).sin(), 3.5) as f32,
                    ]
                })
                .collect(),
            ranges: vec![],
            moving,
        }
    };
    let mut steps = vec![ReplayStep {
        pose: Pose { x, y, theta: th },
        action: None,
        reward: 0.0,
        automata: vec![],
        labels: Labels::EMPTY,
        snapshot: Some(snap(x, y, th, 0, targets[0])),
    }];
    let mut goal = 0;
    let mut ret = 0.0;
    let dt = 0.1;
    let mut success = false;
    for t in 1..=500 {
        let target = targets[goal];
        let d0 = ((target[0] - x).powi(2) + (target[1] - y).powi(2)).sqrt();
        // Potential field: attraction to the target, repulsion from close laser hits.
        let moving = moving_at(t);
        let (mut fx, mut fy) = ((target[0] - x) / d0, (target[1] - y) / d0);
        for &a in &beams {
            let (dx, dy) = ((th + a).cos(), (th + a).sin());
            let d = cast(&world, &moving, x, y, dx, dy, 3.5);
            if d < 0.6 {
                let push = (0.6 - d) / 0.6;
                fx -= dx * push * 0.9;
                fy -= dy * push * 0.9;
            }
        }
        let want = fy.atan2(fx);
        let mut diff = want - th;
        while diff > PI {
            diff -= 2.0 * PI;
        }
        while diff < -PI {
            diff += 2.0 * PI;
        }
        let v = 0.22 * (1.0 - diff.abs() / PI).powi(2) + 0.01 * gauss(&mut rng);
        let w = (2.2 * diff).clamp(-2.84, 2.84);
        // Wheel speeds (rad/s, wheel radius 0.033 m, separation 0.16 m): the agent's action.
        let (wl, wr) = ((v - w * 0.08) / 0.033, (v + w * 0.08) / 0.033);
        th = (th + w * dt).rem_euclid(2.0 * PI);
        x += v * th.cos() * dt;
        y += v * th.sin() * dt;
        let d1 = ((target[0] - x).powi(2) + (target[1] - y).powi(2)).sqrt();
        let mut reward = 5.0 * (d0 - d1);
        let mut labels = Labels::EMPTY;
        let next_target = if d1 < 0.2 {
            reward += 100.0;
            labels = Labels::single(0);
            goal += 1;
            targets.get(goal).copied()
        } else {
            Some(target)
        };
        ret += reward;
        let s = snap(x, y, th, t, next_target.unwrap_or(target));
        steps.push(ReplayStep {
            pose: Pose { x, y, theta: th },
            action: Some(Action::Continuous(vec![wl as f32, wr as f32])),
            reward,
            automata: vec![],
            labels,
            snapshot: Some(s),
        });
        if next_target.is_none() {
            success = true;
            break;
        }
    }
    EpisodeReplay {
        scene: Scene {
            env: "diffdrive".into(),
            bounds: [-2.0, -2.0, 2.0, 2.0],
            y_down: false,
            cells: vec![],
            segments: world.segments.clone(),
            circles: world.circles.clone(),
            robot_radius: r,
            // The fixture keeps the explicit (angle, range) beam form; real runs write the
            // compact one (angles here, ranges per step), and the page reads both.
            beam_angles: vec![],
            regions: vec![],
        },
        propositions: vec!["at_target".into(), "collision".into()],
        steps,
        ret,
        success: Some(success),
        seed: Some(seed),
    }
}

fn nav_run(dir: &Path) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    write(
        dir,
        "config.toml",
        "# navrl run configuration (resolved)\nseed = 7\n\n[env]\nname = \"diffdrive\"\nmap = \"room-with-wall\"\nlaser_beams = 24\nlaser_range = 3.5\ncontrol_period = 0.1\nmax_steps = 500\nmoving_obstacles = 1\n\n[reward]\nkind = \"distance\"\nbeta1 = 5.0\nr_found = 100.0\nr_crash = -100.0\n\n[agent]\nalgorithm = \"ddpg\"\nactor_hidden = [400, 300]\ncritic_hidden = [400, 300]\ngamma = 0.99\ntau = 0.005\nactor_lr = 0.0001\ncritic_lr = 0.001\nbatch_size = 128\nbuffer_size = 1000000\n\n[agent.noise]\nkind = \"ornstein-uhlenbeck\"\nsigma = 0.2\ntheta = 0.15\n\n[train]\nepisodes = 800\n",
    );
    let mut csv = String::from(
        "episode,global_step,return,length,success,collision,actor_loss,critic_loss,noise_sigma,wall_time\n",
    );
    let (mut step, mut wall) = (0u64, 0.0);
    for e in 1..=800u64 {
        let p = sigmoid((e as f64 - 380.0) / 70.0);
        let success = rng.random::<f64>() < 0.02 + 0.85 * p;
        let collision = !success && rng.random::<f64>() < 0.8 - 0.5 * p;
        let length = if success {
            (120.0 + 200.0 * (1.0 - p) + 25.0 * gauss(&mut rng)).clamp(40.0, 499.0) as u64
        } else if collision {
            rng.random_range(15..250)
        } else {
            500
        };
        step += length;
        let ret = if success {
            100.0 + 15.0 + 3.0 * gauss(&mut rng)
        } else if collision {
            -100.0 + 6.0 * gauss(&mut rng)
        } else {
            4.0 * gauss(&mut rng)
        };
        let (al, cl) = if step < 5000 {
            (String::new(), String::new())
        } else {
            (
                format!("{:.3}", -(20.0 + 50.0 * p) + 3.0 * gauss(&mut rng)),
                format!(
                    "{:.3}",
                    (30.0 * (1.0 - p) + 8.0) * (1.0 + 0.3 * gauss(&mut rng)).abs()
                ),
            )
        };
        let sigma = 0.2 * (1.0 - 0.75 * e as f64 / 800.0);
        wall += length as f64 * 0.004;
        writeln!(
            csv,
            "{e},{step},{ret:.3},{length},{success},{collision},{al},{cl},{sigma:.4},{wall:.2}"
        )
        .unwrap();
    }
    write(dir, "metrics.csv", &csv);
    let ep = nav_episode(11);
    let eval = serde_json::json!({
        "episodes": 40,
        "success_rate": 0.875,
        "mean_return": 97.4,
        "mean_length": (ep.steps.len() - 1) as f64 + 12.5,
        "collision_rate": 0.075,
        "timeout_rate": 0.05,
        "per_map": [
            { "map": "room-with-wall", "episodes": 20, "success_rate": 0.9, "mean_return": 101.2, "mean_length": 214.0, "collisions": 1 },
            { "map": "corridor", "episodes": 10, "success_rate": 0.8, "mean_return": 88.0, "mean_length": 260.5, "collisions": 2 },
            { "map": "open", "episodes": 10, "success_rate": 0.9, "mean_return": 99.1, "mean_length": 151.3, "collisions": 0 },
        ],
    });
    write(
        dir,
        "eval.json",
        &serde_json::to_string_pretty(&eval).unwrap(),
    );
    write(dir, "episodes.json", &serde_json::to_string(&[ep]).unwrap());
}

/// A large synthetic run for the bench: `steps` global steps in episodes of about 20.
fn big_run(dir: &Path, steps: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut csv =
        String::from("episode,global_step,return,length,success,epsilon,loss,lr,wall_time\n");
    let (mut step, mut e, mut wall) = (0u64, 0u64, 0.0);
    while step < steps {
        e += 1;
        let p = sigmoid((step as f64 - steps as f64 * 0.4) / (steps as f64 * 0.08));
        let length = rng.random_range(5..36);
        step += length;
        let success = rng.random::<f64>() < p;
        let ret = if success {
            1.0 - 0.01 * length as f64
        } else {
            -0.01 * length as f64
        } + 0.05 * gauss(&mut rng);
        let eps = (1.0 - step as f64 / (steps as f64 * 0.5)).max(0.05);
        let loss =
            0.5 * (-(step as f64) / (steps as f64 * 0.3)).exp() + 0.02 * gauss(&mut rng).abs();
        wall += length as f64 * 2e-5;
        writeln!(
            csv,
            "{e},{step},{ret:.4},{length},{success},{eps:.4},{loss:.5},0.0003,{wall:.3}"
        )
        .unwrap();
    }
    write(dir, "metrics.csv", &csv);
    write(
        dir,
        "config.toml",
        &format!("seed = 3\n[train]\nsteps = {steps}\n"),
    );
    let src = fixtures().join("sapientino-3colors-seed1");
    for f in ["episodes.json", "automata.json", "eval.json"] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    println!("{}: {e} episodes, {step} steps", dir.display());
}

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

// ---------------------------------------------------------------- Diffdrive mission

/// A 5 m × 4 m walled room with a box and three named places: a polygon, a disc, and a
/// hazard disc above the straight way from the kitchen to the charger.
const MISSION_MAP: &str = "name = \"two-places-and-a-hazard\"\n\
    bounds = [[0.0, 0.0], [5.0, 4.0]]\nwalls = true\n\
    [[rect]]\nmin = [2.8, 0.8]\nmax = [3.4, 1.4]\n\
    [[regions]]\nname = \"kitchen\"\npoints = [[0.4, 0.4], [1.4, 0.4], [1.4, 1.4], [0.4, 1.4]]\n\
    [[regions]]\nname = \"charger\"\ncenter = [4.3, 3.3]\nradius = 0.3\n\
    [[regions]]\nname = \"hazard\"\ncenter = [2.5, 3.0]\nradius = 0.45\n";

const MISSION: &str = "F (kitchen & F charger) & G !hazard";

/// The mission's DFA as a run's `automata.json` compiles it (LTLf over every letter).
fn mission_dfa() -> navrl_logic::Dfa {
    navrl_logic::Config::new(navrl_logic::Logic::Ltlf)
        .alphabet(navrl_logic::Alphabet::All)
        .compile(MISSION)
        .expect("the mission compiles")
}

/// One mission episode on the real diffdrive world (mission mode, noise off) from `start`,
/// driven by a proportional controller through `waypoints`, with the DFA stepped on the
/// world's labels; it ends on acceptance, on a violation, on a collision or after 400 steps.
fn mission_episode(start: Pose, waypoints: &[[f64; 2]], seed: u64) -> EpisodeReplay {
    use navrl_env::Env;
    use navrl_env::diffdrive::task::EpisodeSpec;
    use navrl_env::diffdrive::{DiffDrive, DiffDriveConfig, Map, Vec2};
    let map = Map::from_vector_str(MISSION_MAP, "two-places-and-a-hazard.toml").unwrap();
    // 12 beams and poses to 0.1 mm keep the file small.
    let mut cfg = DiffDriveConfig::default();
    cfg.laser.beams = 12;
    let mut env = DiffDrive::from_map(std::sync::Arc::new(map), cfg)
        .unwrap()
        .with_mission()
        .unwrap();
    env.set_noise(false);
    env.reset(Some(seed));
    let (_, info) = env.reset_to(&EpisodeSpec {
        start,
        target: Vec2::new(2.5, 2.0),
    });
    let props = env.propositions();
    let dfa = mission_dfa();
    let step_dfa = |q: u32, labels: navrl_env::Labels| {
        let names: Vec<&str> = labels
            .names(&props)
            .into_iter()
            .filter(|n| dfa.atoms().iter().any(|a| a == n))
            .collect();
        dfa.step(q, &dfa.letter(&names).unwrap())
    };
    let mut q = step_dfa(dfa.initial(), info.labels);
    let round = |p: Pose| {
        let r = |v: f64| (v * 1e4).round() / 1e4;
        Pose {
            x: r(p.x),
            y: r(p.y),
            theta: r(p.theta),
        }
    };
    let mut steps = vec![ReplayStep {
        pose: round(env.pose()),
        action: None,
        reward: 0.0,
        automata: vec![q],
        labels: info.labels,
        snapshot: env.snapshot(),
    }];
    let rc = env.config().robot.clone();
    let (mut ret, mut goal) = (0.0, 0);
    while steps.len() <= 400 && !dfa.is_accepting(q) && !dfa.is_sink(q) {
        let p = env.pose();
        let w = waypoints[goal.min(waypoints.len() - 1)];
        let (dx, dy) = (w[0] - p.x, w[1] - p.y);
        if dx.hypot(dy) < 0.15 && goal + 1 < waypoints.len() {
            goal += 1;
        }
        let mut e = dy.atan2(dx) - p.theta;
        while e > PI {
            e -= 2.0 * PI;
        }
        while e < -PI {
            e += 2.0 * PI;
        }
        let v = 0.2 * e.cos().max(0.0);
        let om = 2.0 * e;
        let half = 0.5 * om * rc.wheel_separation;
        let wheels = [(v - half) / rc.wheel_radius, (v + half) / rc.wheel_radius];
        let action = Action::Continuous(
            wheels
                .map(|x| ((x * 100.0).round() / 100.0) as f32)
                .to_vec(),
        );
        let st = env.step(&action);
        q = step_dfa(q, st.info.labels);
        let mut reward = st.reward;
        if dfa.is_accepting(q) {
            reward += 10.0;
        }
        ret += reward;
        steps.push(ReplayStep {
            pose: round(env.pose()),
            action: Some(action),
            reward: (reward * 1e4).round() / 1e4,
            automata: vec![q],
            labels: st.info.labels,
            snapshot: env.snapshot(),
        });
        if st.terminated {
            break;
        }
    }
    EpisodeReplay {
        scene: env.scene().unwrap(),
        propositions: props,
        ret,
        success: Some(dfa.is_accepting(q)),
        seed: Some(seed),
        steps,
    }
}

fn mission_run(dir: &Path) {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    write(
        dir,
        "config.toml",
        &format!(
            "# navrl run configuration (resolved)\nseed = 5\n\n[environment]\nkind = \"diffdrive\"\n\
             map = \"two-places-and-a-hazard.toml\"\nmax_steps = 400\n\n[[goals]]\n\
             name = \"kitchen then charger, never hazard\"\nlogic = \"ltlf\"\nformula = \"{MISSION}\"\n\
             reward = 10.0\n\n[agent]\nalgorithm = \"td3\"\n\n[training]\nepisodes = 300\n"
        ),
    );
    let mut csv = String::from("episode,global_step,return,length,success,collision\n");
    let mut step = 0u64;
    for e in 1..=300u64 {
        let p = sigmoid((e as f64 - 150.0) / 30.0);
        let success = rng.random::<f64>() < 0.05 + 0.85 * p;
        let collision = !success && rng.random::<f64>() < 0.5 - 0.3 * p;
        let length: u64 = if success {
            rng.random_range(90..200)
        } else if collision {
            rng.random_range(10..150)
        } else {
            400
        };
        step += length;
        let ret = if success {
            12.0
        } else if collision {
            -10.0
        } else {
            0.0
        } + gauss(&mut rng);
        writeln!(csv, "{e},{step},{ret:.3},{length},{success},{collision}").unwrap();
    }
    write(dir, "metrics.csv", &csv);
    // A success (round the hazard) and a violation (straight through it).
    let ok = mission_episode(
        Pose {
            x: 2.2,
            y: 2.0,
            theta: PI,
        },
        &[[1.3, 1.3], [4.3, 3.3]],
        1,
    );
    let bad = mission_episode(
        Pose {
            x: 1.0,
            y: 2.6,
            theta: 0.0,
        },
        &[[2.5, 3.0]],
        2,
    );
    let eval = serde_json::json!({
        "episodes": 20,
        "success_rate": 0.85,
        "mean_return": 9.1,
        "mean_length": 141.5,
        "collision_rate": 0.05,
        "timeout_rate": 0.0,
        "violation_rate": 0.1,
    });
    write(
        dir,
        "eval.json",
        &serde_json::to_string_pretty(&eval).unwrap(),
    );
    let dfa: serde_json::Value = serde_json::from_str(&mission_dfa().to_json()).unwrap();
    let automata = serde_json::json!([{
        "name": "kitchen then charger, never hazard",
        "formula": MISSION,
        "alphabet": "All",
        "dfa": dfa,
    }]);
    write(
        dir,
        "automata.json",
        &serde_json::to_string_pretty(&automata).unwrap(),
    );
    write(
        dir,
        "episodes.json",
        &serde_json::to_string(&[ok, bad]).unwrap(),
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("big") {
        let dir = PathBuf::from(args.get(1).expect("big DIR STEPS"));
        let steps = args
            .get(2)
            .map_or(1_000_000, |s| s.parse().expect("STEPS is a number"));
        big_run(&dir, steps);
        return;
    }
    let root = fixtures();
    sapientino_run(&root.join("sapientino-3colors-seed1"), 1, 1500);
    sapientino_run(&root.join("sapientino-3colors-seed2"), 2, 1400);
    nav_run(&root.join("diffdrive-nav"));
    mission_run(&root.join("diffdrive-mission"));
    println!("fixtures written to {}", root.display());
}
