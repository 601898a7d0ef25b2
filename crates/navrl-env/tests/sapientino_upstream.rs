//! The documented differences from gym-sapientino (master 42df30e), one test each, numbered
//! as in the module doc of `navrl_env::sapientino`: a short action sequence and navrl's
//! outcome, with gym-sapientino's outcome for the same sequence in the comment (as
//! `bench/sapientino_parity.py` replays it in gym-sapientino itself).

use navrl_env::sapientino::{CommandSet, ConfigError, Sapientino, SapientinoConfig};
use navrl_env::{Action, Env, Step};

fn cfg(map: &str, commands: CommandSet) -> SapientinoConfig {
    SapientinoConfig {
        reward_outside_grid: -1.0,
        ..SapientinoConfig::default()
            .with_map(map)
            .with_commands(commands)
    }
}

fn run(cfg: &SapientinoConfig, actions: &[usize]) -> (Sapientino, Vec<Step>) {
    let mut env = Sapientino::new(cfg).unwrap();
    env.reset(None);
    let steps = actions
        .iter()
        .map(|a| env.step(&Action::Discrete(*a)))
        .collect();
    (env, steps)
}

#[test]
fn difference_1_last_column_and_first_half_cells_are_inside() {
    // Grid, (6, 0) → right → (7, 0), the last column; a beep there. Upstream: −1 at both steps.
    let c = SapientinoConfig {
        start_x: 6,
        ..cfg("report-map1", CommandSet::Grid)
    };
    let (env, s) = run(&c, &[2, 4]);
    assert_eq!((env.pose().x, s[0].reward, s[1].reward), (7.0, 0.0, 0.0));
    // Continuous, (0, 0) facing up, accelerate: y = −0.2, in the outer half of row 0.
    // Upstream: −1, y snapped back to 0, speed 0.
    let (env, s) = run(&cfg("report-map1", CommandSet::Continuous), &[1]);
    assert_eq!(s[0].reward, 0.0);
    assert!((env.pose().y + 0.2).abs() < 1e-12);
    assert!((env.velocity() - 0.2).abs() < 1e-12);
}

#[test]
fn difference_2_velocity_features_are_the_displacement() {
    // Continuous, (0, 3) facing up (90°), accelerate: the robot moves up to y = 2.8 and the
    // feature vy is −0.2. Upstream's ContinuousFeatures: vy = +0.2.
    let c = SapientinoConfig {
        start_y: 3,
        ..cfg("report-map1", CommandSet::Continuous)
    };
    let (env, s) = run(&c, &[1]);
    let f = &s[0].obs.features;
    assert!((f64::from(f[1]) - 2.8).abs() < 1e-6);
    assert!((f64::from(f[5]) + 0.2).abs() < 1e-6, "vy {}", f[5]);
    assert!((f64::from(f[1]) - env.pose().y).abs() < 1e-6);
}

#[test]
fn difference_3_leaving_clamps_to_the_border_and_pays_once() {
    // Continuous, (0, 0) facing up-left (135°), accelerate twice, no-op: (−0.14, −0.14),
    // (−0.42, −0.42), then (−0.71, −0.71) leaves on both axes: clamped to the corner
    // (−0.5, −0.5), speed 0, −1 once. Upstream: snapped to (0, 0) at the first step, −2 (one
    // per coordinate); a move ending more than half a cell out is undone without a penalty.
    let c = SapientinoConfig {
        start_heading: 135.0,
        ..cfg("report-map1", CommandSet::Continuous)
    };
    let (env, s) = run(&c, &[1, 1, 5]);
    assert_eq!((s[0].reward, s[1].reward, s[2].reward), (0.0, 0.0, -1.0));
    assert_eq!(
        (env.pose().x, env.pose().y, env.velocity()),
        (-0.5, -0.5, 0.0)
    );
}

#[test]
fn difference_4_entering_a_wall_pays() {
    // Grid, report-map2 (wall at (5, 0)), (4, 0) → right: stays, −1. Upstream: stays, 0.
    let c = SapientinoConfig {
        start_x: 4,
        ..cfg("report-map2", CommandSet::Grid)
    };
    let (env, s) = run(&c, &[2]);
    assert_eq!((env.pose().x, s[0].reward), (4.0, -1.0));
    // Continuous, facing the wall: the move into column 5 is undone, speed 0, −1. Upstream: 0.
    let c = SapientinoConfig {
        start_x: 4,
        start_heading: 0.0,
        ..cfg("report-map2", CommandSet::Continuous)
    };
    let (env, s) = run(&c, &[1, 1]);
    assert_eq!((s[0].reward, s[1].reward, env.velocity()), (0.0, -1.0, 0.0));
}

#[test]
fn difference_5_speeds_of_a_cell_per_step_are_refused() {
    // Upstream accepts max_velocity 1, at which a move can jump over a one-cell wall.
    let c = SapientinoConfig {
        max_velocity: 1.0,
        ..cfg("report-map2", CommandSet::Continuous)
    };
    let err = Sapientino::new(&c).unwrap_err();
    assert!(
        matches!(
            err,
            ConfigError::Invalid {
                field: "max_velocity",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn difference_6_observation_is_a_flat_vector_with_the_colour() {
    // Continuous on report-map1's red cell (0, 2): 7 numbers and a one-hot over
    // [red, yellow]. Upstream: a dictionary per robot, colour as an integer code.
    let c = SapientinoConfig {
        start_y: 2,
        ..cfg("report-map1", CommandSet::Continuous)
    };
    let mut env = Sapientino::new(&c).unwrap();
    let (obs, _) = env.reset(None);
    assert_eq!(obs.features.len(), 9);
    assert_eq!(obs.features[7..], [1.0, 0.0]);
}

#[test]
fn difference_7_the_reset_seed_is_ignored() {
    let c = cfg("report-map3", CommandSet::Continuous);
    let mut a = Sapientino::new(&c).unwrap();
    let mut b = Sapientino::new(&c).unwrap();
    assert_eq!(a.reset(Some(1)).0, b.reset(Some(2)).0);
    for act in [1, 0, 1, 2, 4, 3] {
        let (x, y) = (
            a.step(&Action::Discrete(act)),
            b.step(&Action::Discrete(act)),
        );
        assert_eq!((x.obs, x.reward), (y.obs, y.reward));
    }
}

#[test]
fn difference_8_moves_off_the_grid_pay_in_grid_and_differential() {
    // Grid, (0, 0) → left: stays, −1. Upstream: stays, 0 (treated like a wall).
    let (env, s) = run(&cfg("report-map1", CommandSet::Grid), &[0]);
    assert_eq!((env.pose().x, s[0].reward), (0.0, -1.0));
    // Differential, (0, 0) facing up → forward: stays, −1. Upstream: stays, 0.
    let (env, s) = run(&cfg("report-map1", CommandSet::Differential), &[1]);
    assert_eq!((env.pose().y, s[0].reward), (0.0, -1.0));
}

#[test]
fn difference_9_a_boundary_position_takes_the_upper_cell() {
    // Continuous on report-map1's red cell (0, 2), facing right at speed 0.5, beep: the
    // step moves to x = 0.5 exactly, and the beep marks the blank cell (1, 2): no label.
    // Upstream: np.round(0.5) = 0, the beep marks red.
    let c = SapientinoConfig {
        start_y: 2,
        start_heading: 0.0,
        start_velocity: 0.5,
        max_velocity: 0.5,
        ..cfg("report-map1", CommandSet::Continuous)
    };
    let (env, s) = run(&c, &[4]);
    assert_eq!(env.pose().x, 0.5);
    assert!(s[0].info.labels.is_empty());
    assert_eq!((env.beep_count(1, 2), env.beep_count(0, 2)), (1, 0));
    // One step further, x = 1.0: both sides agree on cell 1.
    let (env, _) = run(&c, &[5, 4]);
    assert_eq!((env.pose().x, env.beep_count(1, 2)), (1.0, 1));
}
