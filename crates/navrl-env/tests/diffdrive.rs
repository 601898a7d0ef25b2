//! End-to-end tests of the diffdrive environment: collision without tunnelling, map loading
//! (good and bad files), the environment checker, evaluation pairs, rendering.

use navrl_env::check::check_env;
use navrl_env::diffdrive::geometry::{Aabb, Vec2};
use navrl_env::diffdrive::map::Map;
use navrl_env::diffdrive::task::{EpisodeMode, EpisodeSpec, format_pairs, generate_eval_pairs};
use navrl_env::diffdrive::world::WorldBuilder;
use navrl_env::diffdrive::{
    AT_TARGET, BUILTIN_MAPS, COLLISION, DiffDrive, DiffDriveConfig, Footprint, RewardKind, UNSAFE,
};
use navrl_env::{Action, Env, Pose};
use std::path::PathBuf;
use std::sync::Arc;

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("navrl-diffdrive-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 6 m × 2 m room cut by a 1 cm thick wall at x = 3 (a solid rectangle).
fn thin_wall_map() -> Arc<Map> {
    let text = "
        bounds = [[0.0, 0.0], [6.0, 2.0]]
        [[rect]]
        min = [3.0, 0.0]
        max = [3.01, 2.0]
    ";
    Arc::new(Map::from_vector_str(text, "thin.toml").unwrap())
}

/// The thin-wall room without noise, reset at (1, 1) facing the wall (+x), the target at
/// (`target_x`, 1).
fn facing_the_wall(config: DiffDriveConfig, target_x: f64) -> DiffDrive {
    let mut env = DiffDrive::from_map(thin_wall_map(), config).unwrap();
    env.set_noise(false);
    env.reset_to(&EpisodeSpec {
        start: Pose {
            x: 1.0,
            y: 1.0,
            theta: 0.0,
        },
        target: Vec2::new(target_x, 1.0),
    });
    env
}

fn drive_at_wall(config: DiffDriveConfig) -> (Vec<Pose>, bool) {
    let mut env = facing_the_wall(config, 5.0);
    let mut poses = Vec::new();
    for _ in 0..2000 {
        let s = env.step(&Action::Continuous(vec![6.39, 6.39]));
        poses.push(s.info.pose.unwrap());
        if s.done() {
            assert!(s.terminated && s.info.labels.contains(COLLISION));
            assert_eq!(s.reward, -100.0);
            return (poses, true);
        }
    }
    (poses, false)
}

#[test]
fn no_tunnelling_through_a_1cm_wall_at_full_speed() {
    // At the default 0.1 s period and with a 2 s control period (0.42 m per step, twice the
    // robot's diameter): the robot stops before the wall, never beyond it.
    for period in [0.1, 2.0, 10.0] {
        let mut cfg = DiffDriveConfig::default();
        cfg.robot.control_period = period;
        let (poses, crashed) = drive_at_wall(cfg);
        assert!(crashed, "period {period}: no collision reported");
        let last = poses.last().unwrap();
        assert!(
            last.x < 3.0 - 0.105 + 1e-9 && last.x > 3.0 - 0.105 - 0.021,
            "period {period}: stopped at x = {}",
            last.x
        );
        assert!(poses.iter().all(|p| p.x < 3.0));
    }
    // The box footprint too (0.07 m half-length).
    let mut cfg = DiffDriveConfig::default();
    cfg.robot.footprint = Footprint::Box {
        length: 0.14,
        width: 0.14,
    };
    cfg.robot.control_period = 2.0;
    let (poses, crashed) = drive_at_wall(cfg);
    assert!(crashed);
    let x = poses.last().unwrap().x;
    assert!(x < 3.0 - 0.07 + 1e-9 && x > 3.0 - 0.07 - 0.021, "{x}");
}

#[test]
fn check_env_passes_on_every_builtin_map() {
    for name in BUILTIN_MAPS {
        let cfg = DiffDriveConfig {
            map: (*name).to_string(),
            ..DiffDriveConfig::default()
        };
        let mut env = DiffDrive::new(cfg).unwrap().with_time_limit();
        check_env(&mut env, 5, 3, 300).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    // With moving obstacles, actuation noise and an acceleration limit too.
    let mut cfg = DiffDriveConfig {
        map: "rooms".into(),
        ..DiffDriveConfig::default()
    };
    cfg.movers.random = 4;
    cfg.robot.actuation_noise = 0.3;
    cfg.robot.max_wheel_accel = 20.0;
    cfg.reward.kind = RewardKind::Db;
    let mut env = DiffDrive::new(cfg).unwrap().with_time_limit();
    check_env(&mut env, 9, 3, 300).unwrap();
}

#[test]
fn stored_evaluation_pairs_are_the_seeded_ones() {
    for name in BUILTIN_MAPS {
        let map = Map::builtin(name).unwrap();
        let stored = map
            .stored_pairs
            .as_ref()
            .unwrap_or_else(|| panic!("{name}: no pairs"));
        assert_eq!(stored.len(), 300, "{name}");
        let fresh = generate_eval_pairs(&map.world).unwrap();
        assert_eq!(
            format_pairs(stored),
            format_pairs(&fresh),
            "{name}: data/maps/{name}.pairs.csv is stale: rerun the diffdrive_maps example"
        );
        for p in stored {
            assert!(map.world.is_free(Vec2::new(p.start.x, p.start.y), 0.3));
            assert!(map.world.is_free(p.target, 0.35));
        }
    }
}

#[test]
fn evaluation_mode_cycles_through_the_pairs() {
    let mut cfg = DiffDriveConfig::default();
    cfg.task.episodes = EpisodeMode::Evaluation;
    let mut env = DiffDrive::new(cfg).unwrap();
    let pairs = env.evaluation_pairs().to_vec();
    let (_, i0) = env.reset(Some(1));
    assert_eq!(i0.pose.unwrap(), pairs[0].start);
    let (_, i1) = env.reset(None);
    assert_eq!(i1.pose.unwrap(), pairs[1].start);
    assert_eq!(env.target(), pairs[1].target);
    let (_, again) = env.reset(Some(2));
    assert_eq!(again.pose.unwrap(), pairs[0].start);
}

#[test]
fn straight_line_driving_often_fails_on_test_maps() {
    // A "greedy" controller that turns toward the target and drives: it should reach the
    // target on most of the training map's pairs but fail often on the test maps.
    let mut rates = Vec::new();
    for name in BUILTIN_MAPS {
        let mut env = DiffDrive::new(DiffDriveConfig {
            map: (*name).to_string(),
            ..DiffDriveConfig::default()
        })
        .unwrap();
        env.set_noise(false);
        let pairs = env.evaluation_pairs()[..100].to_vec();
        let mut ok = 0;
        for p in &pairs {
            env.reset_to(p);
            for _ in 0..1000 {
                let info = env.step(&greedy(&env)).info;
                if info.success == Some(true) {
                    ok += 1;
                    break;
                }
                if info.labels.contains(COLLISION) {
                    break;
                }
            }
        }
        rates.push((*name, ok as f64 / pairs.len() as f64));
    }
    eprintln!("greedy success rates: {rates:?}");
    for (name, r) in &rates[1..] {
        assert!(*r < 0.4, "{name}: greedy driving succeeds {r}");
    }
}

fn greedy(env: &DiffDrive) -> Action {
    let p = env.pose();
    let t = env.target();
    let bearing =
        navrl_env::diffdrive::geometry::wrap_angle((t.y - p.y).atan2(t.x - p.x) - p.theta);
    let turn = (bearing * 4.0).clamp(-6.39, 6.39);
    let fwd = if bearing.abs() < 0.5 { 5.0 } else { 0.0 };
    Action::Continuous(vec![(fwd - turn) as f32, (fwd + turn) as f32])
}

#[test]
fn labels_and_rewards_at_the_target_and_near_walls() {
    // Start 0.25 m short of the target, facing it: two steps of 0.021 m won't reach it,
    // but 3 s of full speed will, with a success reward.
    let mut env = facing_the_wall(DiffDriveConfig::default(), 1.3);
    let s = env.step(&Action::Continuous(vec![6.39, 6.39]));
    assert!(!s.done());
    assert!(
        (s.reward - (10.0 * 0.0210870 + 0.210870)).abs() < 1e-4,
        "{}",
        s.reward
    );
    let mut last = s;
    for _ in 0..30 {
        last = env.step(&Action::Continuous(vec![6.39, 6.39]));
        if last.done() {
            break;
        }
    }
    assert!(last.terminated && last.info.labels.contains(AT_TARGET));
    assert_eq!(last.info.success, Some(true));
    assert_eq!(last.reward, 100.0);
    // Close to the wall: unsafe, and DB-V pays r_unsafe.
    env.reset_to(&EpisodeSpec {
        start: Pose {
            x: 2.76,
            y: 1.0,
            theta: std::f64::consts::PI,
        },
        target: Vec2::new(1.0, 1.0),
    });
    let s = env.step(&Action::Continuous(vec![0.0, 0.0]));
    assert!(s.info.labels.contains(UNSAFE));
    assert_eq!(s.reward, -1.0);
}

#[test]
fn record_progress_pays_only_ground_not_covered_before_in_the_episode() {
    use navrl_env::diffdrive::reward::Progress;
    let env_with = |progress| {
        let mut cfg = DiffDriveConfig::default();
        cfg.reward.progress = progress;
        facing_the_wall(cfg, 1.8)
    };
    let (mut gain, mut record) = (env_with(Progress::Gain), env_with(Progress::Record));
    let (fwd, back) = (
        Action::Continuous(vec![6.39, 6.39]),
        Action::Continuous(vec![-6.39, -6.39]),
    );
    let mut both = |a: &Action| (gain.step(a).reward, record.step(a).reward);
    // New ground and the step away pay alike.
    let (g, r) = both(&fwd);
    assert!((g - r).abs() < 1e-12 && g > 0.4, "{g} {r}");
    let (g, r) = both(&back);
    assert!((g - r).abs() < 1e-12 && g < 0.0, "{g} {r}");
    // Coming back over covered ground: Gain pays the progress again, Record the speed only.
    let (g, r) = both(&fwd);
    assert!((g - r - 10.0 * 0.021087).abs() < 1e-4, "{g} {r}");
    // Beyond the closest point so far both pay in full again.
    let (g, r) = both(&fwd);
    assert!((g - r).abs() < 1e-9, "{g} {r}");
    // The same target set again keeps the record; a moved one starts a new record from
    // where the robot stands.
    record.set_target(record.target());
    record.step(&back);
    let r = record.step(&fwd).reward;
    assert!(r > 0.2 && r < 0.25, "{r}");
    let p = record.pose();
    record.set_target(Vec2::new(p.x + 0.6, 1.0));
    assert!(record.step(&fwd).reward > 0.4);
}

#[test]
fn ros_map_loads_and_bad_maps_are_named() {
    let dir = tmpdir("ros");
    // A good map: 40 × 20 pixels at 0.1 m, a free interior with one occupied block.
    let (w, h) = (40u32, 20u32);
    let mut px = vec![0u8; (w * h) as usize];
    for r in 1..h - 1 {
        for c in 1..w - 1 {
            px[(r * w + c) as usize] = if (10..14).contains(&c) && (5..9).contains(&r) {
                0
            } else {
                254
            };
        }
    }
    // As binary PGM (P5), written by hand: the format map_saver writes.
    let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
    pgm.extend_from_slice(&px);
    std::fs::write(dir.join("good.pgm"), &pgm).unwrap();
    std::fs::write(
        dir.join("good.yaml"),
        "image: good.pgm\nresolution: 0.1\norigin: [-1.0, -1.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )
    .unwrap();
    let map = Map::load(&dir.join("good.yaml")).unwrap();
    let b = map.world.bounds();
    assert_eq!(b, Aabb::new(Vec2::new(-1.0, -1.0), Vec2::new(3.0, 1.0)));
    // Row r from the top is y = 1 - 0.1 (r + 1) .. ; the block spans x in [0, 0.4],
    // y in [0.1, 0.5]. A ray from (-0.5, 0.3) along +x hits it 0.5 m away.
    let d = map
        .world
        .cast_ray(Vec2::new(-0.5, 0.3), Vec2::new(1.0, 0.0), 3.5);
    assert!((d - 0.5).abs() < 1e-9, "{d}");
    let mut env = DiffDrive::from_map(
        Arc::new(map),
        DiffDriveConfig {
            task: navrl_env::diffdrive::TaskConfig {
                min_distance: 1.0,
                ..Default::default()
            },
            ..Default::default()
        },
    );
    // The default evaluation pairs need 1.5 m between start and target: 4 m × 2 m suffices.
    let env = env.as_mut().unwrap();
    env.reset(Some(0));

    let cases: [(&str, &str, Option<&[u8]>, &str); 5] = [
        (
            "missing.yaml",
            "image: nowhere.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n",
            None,
            "image",
        ),
        (
            "badres.yaml",
            "image: good.pgm\nresolution: -0.05\norigin: [0, 0, 0]\n",
            None,
            "resolution",
        ),
        (
            "zerores.yaml",
            "image: good.pgm\nresolution: 0\norigin: [0, 0, 0]\n",
            None,
            "resolution",
        ),
        (
            "garbled.yaml",
            "image: garbled.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n",
            Some(b"P5\n40 20\n255\nshort"),
            "image",
        ),
        (
            "full.yaml",
            "image: full.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n",
            Some(&[0u8; 0]),
            "image",
        ),
    ];
    for (file, yaml, image, field) in cases {
        if let Some(bytes) = image {
            let name = yaml.split_whitespace().nth(1).unwrap();
            if bytes.is_empty() {
                // All occupied: no free space.
                let mut p = format!("P5\n{w} {h}\n255\n").into_bytes();
                p.extend(std::iter::repeat_n(0u8, (w * h) as usize));
                std::fs::write(dir.join(name), p).unwrap();
            } else {
                std::fs::write(dir.join(name), bytes).unwrap();
            }
        }
        std::fs::write(dir.join(file), yaml).unwrap();
        let e = Map::load(&dir.join(file)).unwrap_err();
        let msg = e.to_string();
        assert_eq!(e.field(), Some(field), "{file}: {msg}");
        assert!(msg.contains(file), "{msg}");
        eprintln!("{msg}");
    }
    // A YAML missing a field names it.
    std::fs::write(
        dir.join("nores.yaml"),
        "image: good.pgm\norigin: [0, 0, 0]\n",
    )
    .unwrap();
    let msg = Map::load(&dir.join("nores.yaml")).unwrap_err().to_string();
    assert!(
        msg.contains("nores.yaml") && msg.contains("resolution"),
        "{msg}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn no_free_space_for_a_start_is_an_error() {
    // A 1 m room filled by a pillar leaves no 0.3 m clearance anywhere.
    let text = "bounds = [[0.0, 0.0], [1.0, 1.0]]\n[[circle]]\ncenter = [0.5, 0.5]\nradius = 0.3\n";
    let map = Arc::new(Map::from_vector_str(text, "tiny.toml").unwrap());
    let e = DiffDrive::from_map(map, DiffDriveConfig::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("tiny.toml") && e.contains("no free space for a start"),
        "{e}"
    );
    assert!(e.contains("task.start_clearance"), "{e}");
}

#[test]
fn config_round_trips_through_toml_and_rejects_unknown_fields() {
    let cfg = DiffDriveConfig::default();
    let text = toml::to_string(&cfg).unwrap();
    let back: DiffDriveConfig = toml::from_str(&text).unwrap();
    assert_eq!(cfg, back);
    let bad = toml::from_str::<DiffDriveConfig>("[laser]\nbeam = 3\n");
    assert!(bad.unwrap_err().to_string().contains("beam"));
    let mut cfg = DiffDriveConfig::default();
    cfg.laser.beams = 0;
    assert!(
        DiffDrive::new(cfg)
            .unwrap_err()
            .to_string()
            .contains("laser.beams")
    );
}

#[test]
fn occupancy_grid_for_a_planner() {
    let env = DiffDrive::new(DiffDriveConfig {
        map: "rooms".into(),
        ..Default::default()
    })
    .unwrap();
    let g = env.occupancy_grid(0.1, 0.15);
    assert_eq!((g.width, g.height), (100, 100));
    // Door centres are free, wall cells blocked.
    let (i, j) = g.cell_of(Vec2::new(5.0, 2.45)).unwrap();
    assert!(!g.is_blocked(i as isize, j as isize), "door at (5, 2.45)");
    let (i, j) = g.cell_of(Vec2::new(5.0, 4.0)).unwrap();
    assert!(g.is_blocked(i as isize, j as isize));
    for p in env.evaluation_pairs() {
        let (i, j) = g.cell_of(Vec2::new(p.start.x, p.start.y)).unwrap();
        assert!(!g.is_blocked(i as isize, j as isize));
    }
}

#[test]
fn renders_png_and_svg() {
    let dir = tmpdir("render");
    let world = WorldBuilder::new()
        .bounds(Aabb::new(Vec2::new(0.0, 0.0), Vec2::new(3.0, 2.0)))
        .rect(Vec2::new(1.0, 0.5), Vec2::new(1.5, 1.0))
        .build();
    let mut pic = navrl_env::diffdrive::render::Picture::new(&world, "test");
    pic.robot = Some(Pose {
        x: 0.5,
        y: 0.5,
        theta: 0.3,
    });
    pic.beams = vec![(0.0, 1.0), (1.0, 0.5)];
    pic.regions = vec![
        navrl_env::diffdrive::Region {
            name: "kitchen".into(),
            shape: navrl_env::diffdrive::RegionShape::Circle {
                center: Vec2::new(2.5, 1.5),
                radius: 0.3,
            },
        },
        navrl_env::diffdrive::Region {
            name: "hazard".into(),
            shape: navrl_env::diffdrive::RegionShape::Polygon {
                points: vec![
                    Vec2::new(2.0, 0.2),
                    Vec2::new(2.8, 0.2),
                    Vec2::new(2.8, 0.8),
                ],
            },
        },
    ];
    pic.tracks.push(navrl_env::diffdrive::render::Track {
        poses: vec![
            Pose::default(),
            Pose {
                x: 0.5,
                y: 0.5,
                theta: 0.0,
            },
        ],
        target: Some(Vec2::new(2.5, 1.5)),
        color: (0, 0, 255),
        crashed: true,
        states: vec![0, 1],
    });
    for f in ["a.png", "a.svg"] {
        pic.write(&dir.join(f)).unwrap();
        assert!(std::fs::metadata(dir.join(f)).unwrap().len() > 100);
    }
    assert!(pic.write(&dir.join("a.jpg")).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ray_casting_is_exact_on_every_builtin_map() {
    use navrl_env::diffdrive::geometry::{ray_circle, ray_segment};
    use navrl_env::diffdrive::world::FanScratch;
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for name in BUILTIN_MAPS {
        let map = Map::builtin(name).unwrap();
        let w = &map.world;
        let b = w.bounds();
        let mut scratch = FanScratch::default();
        for _ in 0..40 {
            let o = Vec2::new(
                rng.random_range(b.min.x..b.max.x),
                rng.random_range(b.min.y..b.max.y),
            );
            let phi0: f64 = rng.random_range(-3.2..3.2);
            let dirs: Vec<Vec2> = (0..360)
                .map(|k| Vec2::from_angle(phi0 + f64::from(k) * std::f64::consts::TAU / 360.0))
                .collect();
            let mut fan = vec![0.0; 360];
            w.cast_circle_fan(o, phi0, &dirs, 3.5, &mut scratch, &mut fan);
            for (k, d) in dirs.iter().enumerate() {
                let mut brute = 3.5f64;
                for s in w.segments() {
                    if let Some(t) = ray_segment(o, *d, s) {
                        brute = brute.min(t);
                    }
                }
                for c in w.circles() {
                    if let Some(t) = ray_circle(o, *d, c) {
                        brute = brute.min(t);
                    }
                }
                let grid = w.cast_ray(o, *d, 3.5);
                assert!(
                    (grid - brute).abs() < 1e-9 && (fan[k] - brute).abs() < 1e-9,
                    "{name}: ray {k} from {o:?}: grid {grid} fan {} brute {brute}",
                    fan[k]
                );
            }
        }
    }
}

/// A 6 × 3 m room with one mover 1.5 m to the right of the robot's start, coming at it at
/// 0.3 m/s; the world is built with `configure` applied to the config.
fn one_mover(configure: impl FnOnce(&mut DiffDriveConfig)) -> DiffDrive {
    let text = "
        bounds = [[0.0, 0.0], [6.0, 3.0]]
        [[moving]]
        center = [4.0, 1.5]
        radius = 0.2
        velocity = [-0.3, 0.0]
    ";
    let map = Arc::new(Map::from_vector_str(text, "movers.toml").unwrap());
    let mut cfg = DiffDriveConfig::default();
    cfg.task.min_distance = 1.0;
    configure(&mut cfg);
    let mut env = DiffDrive::from_map(map, cfg).unwrap();
    env.set_noise(false);
    env.reset_to(&EpisodeSpec {
        start: Pose {
            x: 2.5,
            y: 1.5,
            theta: 0.0,
        },
        target: Vec2::new(0.8, 0.8),
    });
    env
}

/// Drives both wheels at `wheel` rad/s until the episode ends or `limit` steps pass; returns
/// the last step and how many steps were taken.
fn drive(env: &mut DiffDrive, wheel: f32, limit: usize) -> (navrl_env::Step, usize) {
    let mut steps = 0;
    loop {
        let s = env.step(&Action::Continuous(vec![wheel, wheel]));
        steps += 1;
        if s.done() || steps >= limit {
            return (s, steps);
        }
    }
}

#[test]
fn moving_obstacles_are_seen_and_hit_a_standing_robot() {
    let mut env = one_mover(|_| {});
    // Beam 12 of 24 looks straight ahead (+x): it sees the mover 1.3 m away.
    assert!(
        (env.ranges()[12] - 1.3).abs() < 1e-9,
        "{}",
        env.ranges()[12]
    );
    let (hit, steps) = drive(&mut env, 0.0, 101);
    assert!(hit.info.labels.contains(COLLISION), "{:?}", hit.info);
    // Contact when the gap of 1.5 - 0.305 = 1.195 m closes at 0.3 m/s: step 40.
    assert_eq!(steps, 40);
    // Frozen movers never arrive.
    let mut env = one_mover(|c| c.movers.speed_scale = 0.0);
    let (last, steps) = drive(&mut env, 0.0, 100);
    assert!(steps == 100 && !last.done(), "{:?}", last.info);
}

#[test]
fn movers_that_give_way_turn_back_but_a_robot_driving_into_one_still_crashes() {
    // The room above; with `give_way` the mover bounces off the standing robot.
    let mut env = one_mover(|c| c.movers.give_way = true);
    let toml_text = toml::to_string(env.config()).unwrap();
    assert!(toml_text.contains("give_way = true"), "{toml_text}");
    assert!(
        !toml::to_string(&DiffDriveConfig::default())
            .unwrap()
            .contains("give_way")
    );
    let (last, steps) = drive(&mut env, 0.0, 200);
    assert!(steps == 200 && !last.done(), "{:?}", last.info);
    // A mover standing in the way (frozen) does not give way by moving: the robot driving
    // into it at full speed crashes when the 1.195 m gap closes at 0.208 m/s (step 58),
    // long before the far wall.
    let mut env = one_mover(|c| {
        c.movers.give_way = true;
        c.movers.speed_scale = 0.0;
    });
    let (crash, steps) = drive(&mut env, 6.39, 301);
    assert!(crash.info.labels.contains(COLLISION), "{:?}", crash.info);
    assert!((55..=60).contains(&steps), "{steps}");
}

#[test]
fn replays_render_from_scene_and_snapshots() {
    use navrl_env::replay::{EpisodeReplay, ReplayStep};
    let mut env = DiffDrive::new(DiffDriveConfig {
        map: "corridors".into(),
        ..Default::default()
    })
    .unwrap();
    let (_, info) = env.reset(Some(4));
    let mut steps = vec![ReplayStep {
        pose: info.pose.unwrap(),
        action: None,
        reward: 0.0,
        automata: vec![],
        labels: info.labels,
        snapshot: env.snapshot(),
    }];
    for _ in 0..50 {
        let a = Action::Continuous(vec![4.0, 5.0]);
        let s = env.step(&a);
        steps.push(ReplayStep {
            pose: s.info.pose.unwrap(),
            action: Some(a),
            reward: s.reward,
            automata: vec![],
            labels: s.info.labels,
            snapshot: env.snapshot(),
        });
        if s.done() {
            break;
        }
    }
    let replay = EpisodeReplay {
        scene: env.scene().unwrap(),
        propositions: env.propositions(),
        steps,
        ret: 1.0,
        success: Some(false),
        seed: Some(4),
    };
    let dir = tmpdir("replay");
    navrl_env::diffdrive::render::draw_replay(&replay, "replay", &dir.join("r.svg")).unwrap();
    let svg = std::fs::read_to_string(dir.join("r.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("polyline"));
    std::fs::remove_dir_all(&dir).unwrap();
    // How an episode ended, read from its last step's labels.
    let mut crashed = replay.clone();
    crashed.steps.last_mut().unwrap().labels =
        navrl_env::Labels::single(navrl_env::diffdrive::COLLISION);
    assert!(crashed.ends_with("collision"));
    assert!(!crashed.ends_with("at_target") && !crashed.ends_with("no_such_label"));
}

#[test]
fn box_footprint_collides_when_spinning_near_a_wall() {
    // A wall 0.08 m to the robot's right: the aligned 0.14 m box (half-width 0.07) fits,
    // but spinning swings its corners (0.099 m from the centre) into the wall.
    let text = "
        bounds = [[0.0, 0.0], [3.0, 3.0]]
        [[segment]]
        a = [0.0, 1.42]
        b = [3.0, 1.42]
    ";
    let map = Arc::new(Map::from_vector_str(text, "spin.toml").unwrap());
    let mut cfg = DiffDriveConfig::default();
    cfg.task.min_distance = 0.5;
    cfg.robot.footprint = Footprint::Box {
        length: 0.14,
        width: 0.14,
    };
    let mut env = DiffDrive::from_map(map, cfg).unwrap();
    env.set_noise(false);
    env.reset_to(&EpisodeSpec {
        start: Pose {
            x: 1.5,
            y: 1.5,
            theta: 0.0,
        },
        target: Vec2::new(1.5, 2.5),
    });
    let s = env.step(&Action::Continuous(vec![0.0, 0.0]));
    assert!(!s.done(), "the aligned box fits");
    let mut hit = None;
    for k in 0..10 {
        let s = env.step(&Action::Continuous(vec![-6.39, 6.39]));
        if s.done() {
            hit = Some((k, s));
            break;
        }
    }
    let (k, s) = hit.expect("spinning must hit the wall");
    assert!(s.info.labels.contains(COLLISION));
    // The corner reaches the wall after turning asin(0.08/0.099) - 45° ≈ 9°: in step 0 or 1.
    assert!(k <= 1, "{k}");
    let theta = env.pose().theta;
    assert!(theta > 0.0 && theta < 0.2, "{theta}");
}

#[test]
fn target_distance_feature_means_the_same_on_every_map() {
    // The same 3 m target reads the same on the 7 m training room and a 10 m test map.
    let mut seen = Vec::new();
    for name in ["train", "utraps"] {
        let cfg = DiffDriveConfig {
            map: name.into(),
            ..DiffDriveConfig::default()
        };
        let mut env = DiffDrive::new(cfg).unwrap();
        let mut spec = env.evaluation_pairs()[0];
        spec.target = Vec2::new(spec.start.x + 3.0, spec.start.y);
        let (obs, _) = env.reset_to(&spec);
        let beams = 24;
        seen.push(obs.features[beams]);
        assert!((obs.features[beams] - 0.3).abs() < 1e-6, "{name}: {obs:?}");
        assert_eq!(env.distance_feature(30.0), 1.0, "capped at 1");
    }
    assert_eq!(seen[0], seen[1]);
    let mut bad = DiffDriveConfig::default();
    bad.task.distance_scale = 0.0;
    let err = DiffDrive::new(bad).unwrap_err().to_string();
    assert!(err.contains("task.distance_scale"), "{err}");
}

#[test]
fn frame_stacking_keeps_the_last_scans_after_the_other_features() {
    let plain = DiffDrive::new(DiffDriveConfig::default()).unwrap();
    let mut env = DiffDrive::new(DiffDriveConfig {
        frame_stack: 3,
        ..DiffDriveConfig::default()
    })
    .unwrap();
    let beams = env.config().laser.beams;
    let single = plain.observation_space().features.dim();
    assert_eq!(env.observation_space().features.dim(), single + 2 * beams);
    check_env(&mut env, 3, 2, 50).unwrap();
    let (o0, _) = env.reset(Some(4));
    assert_eq!(o0.features.len(), 3 * beams + 5);
    // At reset the history repeats the first scan.
    for k in 0..2 {
        let older = &o0.features[single + k * beams..single + (k + 1) * beams];
        assert_eq!(older, &o0.features[..beams]);
    }
    let turn = Action::Continuous(vec![-2.0, 2.0]);
    let o1 = env.step(&turn).obs;
    let o2 = env.step(&turn).obs;
    // Newest first: one step back, then two.
    assert_eq!(&o2.features[single..single + beams], &o1.features[..beams]);
    assert_eq!(
        &o2.features[single + beams..single + 2 * beams],
        &o0.features[..beams]
    );
    // The features between the scans are the single-scan observation's.
    assert_ne!(&o2.features[..beams], &o1.features[..beams]);
    for bad in [0, 17] {
        let err = DiffDrive::new(DiffDriveConfig {
            frame_stack: bad,
            ..DiffDriveConfig::default()
        })
        .unwrap_err()
        .to_string();
        assert!(err.contains("frame_stack"), "{err}");
    }
}

#[test]
fn the_trail_holds_where_the_robot_was_in_its_own_frame_after_the_scans() {
    let plain = DiffDrive::new(DiffDriveConfig::default()).unwrap();
    let mut env = DiffDrive::new(DiffDriveConfig {
        frame_stack: 2,
        trail: vec![1, 3],
        ..DiffDriveConfig::default()
    })
    .unwrap();
    env.set_noise(false);
    let beams = env.config().laser.beams;
    let single = plain.observation_space().features.dim();
    let at = single + beams;
    assert_eq!(env.observation_space().features.dim(), at + 4);
    assert_eq!(env.memory_features(), beams + 4);
    check_env(&mut env, 3, 2, 50).unwrap();
    let (o, info) = env.reset(Some(7));
    // At the start the start stands in for every lag.
    assert_eq!(&o.features[at..], &[0.0; 4]);
    let mut poses = vec![info.pose.unwrap()];
    let mut obs = o;
    // Forward, then a curve: the trail must rotate with the heading.
    for a in [[6.0, 6.0], [6.0, 6.0], [3.0, 6.0], [6.0, 4.0]] {
        let s = env.step(&Action::Continuous(a.to_vec()));
        assert!(!s.terminated, "the drive stays clear of walls");
        poses.push(s.info.pose.unwrap());
        obs = s.obs;
    }
    let rc = &env.config().robot;
    let step = rc.control_period * rc.max_linear_speed();
    let now = poses[4];
    let (s, c) = now.theta.sin_cos();
    for (j, k) in [1usize, 3].into_iter().enumerate() {
        let then = poses[4 - k];
        let (dx, dy) = (then.x - now.x, then.y - now.y);
        let want = [
            (dx * c + dy * s) / (k as f64 * step),
            (-dx * s + dy * c) / (k as f64 * step),
        ];
        for (i, w) in want.iter().enumerate() {
            let got = f64::from(obs.features[at + 2 * j + i]);
            assert!((got - w).abs() < 1e-5, "lag {k} feature {i}: {got} vs {w}");
        }
        // Behind the robot, and never beyond the farthest it can drive.
        assert!(want[0] < -0.1 && want[0] >= -1.0, "lag {k}: {want:?}");
    }
    // A reset forgets the trail.
    let (o, _) = env.reset(Some(8));
    assert_eq!(&o.features[at..], &[0.0; 4]);
    for bad in [
        vec![3, 1],
        vec![0],
        vec![200_000],
        vec![2, 2],
        (1..=17).collect(),
    ] {
        let err = DiffDrive::new(DiffDriveConfig {
            trail: bad.clone(),
            ..DiffDriveConfig::default()
        })
        .unwrap_err()
        .to_string();
        assert!(err.contains("trail"), "{bad:?}: {err}");
    }
}
