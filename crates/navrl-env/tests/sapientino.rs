//! Sapientino: map parsing, dynamics (including the two upstream bug fixes), labels, rewards,
//! rendering, and the environment checker.

use navrl_env::check::check_env;
use navrl_env::sapientino::{
    BUILTIN_MAPS, CommandSet, ConfigError, MapErrorKind, Sapientino, SapientinoConfig,
    SapientinoMap, TASKS, render_trajectory,
};
use navrl_env::wrappers::TimeLimit;
use navrl_env::{Action, Env, LabelAlphabet, Labels, Step};

fn grid(map: &str) -> SapientinoConfig {
    SapientinoConfig::default()
        .with_map(map)
        .with_commands(CommandSet::Grid)
}

fn act(env: &mut impl Env, a: usize) -> Step {
    env.step(&Action::Discrete(a))
}

// ---------------------------------------------------------------- maps

#[test]
fn builtin_maps_parse_with_expected_sizes_and_colours() {
    let expect = [
        ("report-map1", 8, 4, vec!["red", "yellow"]),
        ("report-map2", 8, 4, vec!["red", "blue"]),
        ("report-map3", 8, 4, vec!["red", "blue", "yellow"]),
        ("report-map4", 8, 4, vec!["red", "blue", "yellow"]),
        (
            "gym-sapientino-default",
            7,
            5,
            vec!["red", "green", "blue", "pink", "brown", "gray", "purple"],
        ),
        ("gym-sapientino-map1", 8, 5, vec!["red", "green", "blue"]),
    ];
    assert_eq!(BUILTIN_MAPS.len(), expect.len());
    for (name, cols, rows, colours) in expect {
        let map = SapientinoMap::builtin(name).unwrap();
        assert_eq!((map.cols(), map.rows()), (cols, rows), "{name}");
        let names: Vec<_> = map.colours().iter().map(|c| c.name()).collect();
        assert_eq!(names, colours, "{name}");
        // Round trip through the text format.
        assert_eq!(SapientinoMap::parse(&map.to_text(), name).unwrap(), map);
        // And through a replay scene.
        assert_eq!(
            SapientinoMap::from_scene(&map.to_scene(), name).unwrap(),
            map
        );
    }
}

#[test]
fn tasks_name_builtin_maps_and_their_colours() {
    assert_eq!(TASKS.len(), 5);
    for t in TASKS {
        let map = SapientinoMap::builtin(t.map).unwrap();
        let names: Vec<_> = map.colours().iter().map(|c| c.name()).collect();
        for colour in ["red", "yellow", "blue"] {
            if t.formula.contains(colour) {
                assert!(names.contains(&colour), "{} needs {colour}", t.name);
            }
        }
    }
}

#[test]
fn unknown_character_names_line_and_column() {
    let err = SapientinoMap::parse("|r  |\n| x |\n", "m.txt").unwrap_err();
    assert_eq!((err.line, err.column), (Some(2), Some(3)));
    assert_eq!(err.kind, MapErrorKind::UnknownCharacter('x'));
    assert!(
        err.to_string()
            .starts_with("m.txt:2:3: unknown character `x`")
    );
    // Without the `|` frame, columns count from the first cell.
    let err = SapientinoMap::parse("r  \n  Q\n", "bare").unwrap_err();
    assert_eq!((err.line, err.column), (Some(2), Some(3)));
}

#[test]
fn ragged_rows_are_rejected_at_the_first_differing_cell() {
    let err = SapientinoMap::parse("|r   |\n|  |\n|    |\n", "m.txt").unwrap_err();
    assert_eq!(
        err.kind,
        MapErrorKind::RaggedRow {
            expected: 4,
            found: 2
        }
    );
    assert_eq!((err.line, err.column), (Some(2), Some(4)));
    assert_eq!(
        err.to_string(),
        "m.txt:2:4: row has 2 cells, but the first row has 4"
    );
    let err = SapientinoMap::parse("|r |\n|   b|\n", "m").unwrap_err();
    assert_eq!((err.line, err.column), (Some(2), Some(4)));
}

#[test]
fn no_free_cell_and_empty_maps_are_rejected() {
    let err = SapientinoMap::parse("|##|\n|##|\n", "walls.txt").unwrap_err();
    assert_eq!(err.kind, MapErrorKind::NoFreeCell);
    assert_eq!(
        err.to_string(),
        "walls.txt: the map has no free cell (every cell is a wall)"
    );
    let err = SapientinoMap::parse("\n\n", "e").unwrap_err();
    assert_eq!(err.kind, MapErrorKind::Empty);
}

#[test]
fn crlf_and_trailing_blank_lines_are_accepted() {
    let map = SapientinoMap::parse("|r |\r\n| b|\r\n\r\n", "crlf").unwrap();
    assert_eq!((map.cols(), map.rows()), (2, 2));
}

#[test]
fn missing_map_file_error_names_the_path_and_builtins() {
    let err = Sapientino::new(&grid("/no/such/map.txt")).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.starts_with("/no/such/map.txt: cannot read the map file"),
        "{msg}"
    );
    assert!(msg.contains("report-map1"), "{msg}");
}

#[test]
fn map_files_load_from_disk() {
    let dir = std::env::temp_dir().join(format!("navrl-sap-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("tiny.txt");
    std::fs::write(&path, "|r#|\n|  |\n").unwrap();
    let env = Sapientino::new(&grid(path.to_str().unwrap())).unwrap();
    assert_eq!(env.propositions(), vec!["red"]);
    std::fs::write(&path, "|r#|\n|  z|\n").unwrap();
    let err = Sapientino::new(&grid(path.to_str().unwrap())).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "{}:2:4: unknown character `z` (expected space, #, or one of r g b y p o B G P)",
            path.display()
        )
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------- config

#[test]
fn config_errors_name_the_field() {
    let cfg = SapientinoConfig {
        min_velocity: 0.5,
        ..SapientinoConfig::default()
    };
    let err = Sapientino::new(&cfg).unwrap_err();
    assert!(matches!(
        err,
        ConfigError::Invalid {
            field: "min_velocity",
            ..
        }
    ));
    assert_eq!(
        err.to_string(),
        "environment field `min_velocity`: 0.5 is above max_velocity 0.4"
    );

    let mut cfg = SapientinoConfig::default().with_map("report-map4");
    cfg.start_x = 3; // (3, 0) is a wall in report-map4
    let err = Sapientino::new(&cfg).unwrap_err();
    assert!(
        err.to_string().contains("is a wall in map report-map4"),
        "{err}"
    );

    let mut cfg = SapientinoConfig::default().with_commands(CommandSet::Differential);
    cfg.start_heading = 45.0;
    assert!(matches!(
        Sapientino::new(&cfg).unwrap_err(),
        ConfigError::Invalid {
            field: "start_heading",
            ..
        }
    ));

    let err = toml::from_str::<SapientinoConfig>("max_velocity = \"fast\"").unwrap_err();
    assert!(err.to_string().contains("max_velocity"), "{err}");
    let err = toml::from_str::<SapientinoConfig>("map_file = \"x\"").unwrap_err();
    assert!(
        err.to_string().contains("unknown field `map_file`"),
        "{err}"
    );
}

#[test]
fn config_round_trips_through_toml() {
    let cfg = SapientinoConfig::gym_sapientino().with_commands(CommandSet::Differential);
    let text = toml::to_string(&cfg).unwrap();
    assert_eq!(toml::from_str::<SapientinoConfig>(&text).unwrap(), cfg);
}

// ---------------------------------------------------------------- dynamics

#[test]
fn propositions_alphabet_and_spaces() {
    let env = Sapientino::new(&SapientinoConfig::default()).unwrap();
    assert_eq!(env.propositions(), vec!["red", "blue", "yellow"]);
    assert_eq!(env.label_alphabet(), LabelAlphabet::AtMostOne);
    let space = env.observation_space();
    assert_eq!(space.features.dim(), 7 + 3);
    assert_eq!(space.features.low[0], -0.5);
    assert_eq!(space.features.high[0], 7.5);
    assert_eq!(space.features.high[1], 3.5);
    let g = Sapientino::new(&grid("report-map1")).unwrap();
    assert_eq!(g.observation_space().features.high, vec![7.0, 3.0]);
}

#[test]
fn grid_moves_walls_edges_and_penalties() {
    let mut cfg = grid("report-map2"); // walls at column 5, rows 0 and 1
    cfg.reward_outside_grid = -1.0;
    cfg.reward_per_step = -0.01;
    let mut env = Sapientino::new(&cfg).unwrap();
    let (obs, info) = env.reset(Some(3));
    assert_eq!(obs.features, vec![0.0, 0.0]);
    assert_eq!(info.pose.unwrap().x, 0.0);
    // Up from row 0 leaves the grid: stay, pay.
    let s = act(&mut env, 1);
    assert_eq!(s.obs.features, vec![0.0, 0.0]);
    assert!((s.reward - (-1.01)).abs() < 1e-12);
    // Right four times to (4, 0); the fifth move would enter the wall at (5, 0).
    for _ in 0..4 {
        assert!((act(&mut env, 2).reward - (-0.01)).abs() < 1e-12);
    }
    let s = act(&mut env, 2);
    assert_eq!(s.obs.features, vec![4.0, 0.0]);
    assert!((s.reward - (-1.01)).abs() < 1e-12);
    // Down, down, right to (5, 2): the gap under the wall.
    act(&mut env, 3);
    act(&mut env, 3);
    let s = act(&mut env, 2);
    assert_eq!(s.obs.features, vec![5.0, 2.0]);
    assert!(!s.terminated && !s.truncated);
}

#[test]
fn last_column_and_row_are_inside_the_grid() {
    // gym-sapientino's bug: `x < cols - 1` penalised standing in the last column/row.
    let mut cfg = grid("report-map1");
    cfg.reward_outside_grid = -1.0;
    let mut env = Sapientino::new(&cfg).unwrap();
    env.reset(None);
    for _ in 0..7 {
        assert_eq!(act(&mut env, 2).reward, 0.0);
    }
    for _ in 0..3 {
        assert_eq!(act(&mut env, 3).reward, 0.0);
    }
    let s = act(&mut env, 5);
    assert_eq!(s.obs.features, vec![7.0, 3.0]);
    assert_eq!(s.reward, 0.0);
    let s = act(&mut env, 2);
    assert_eq!((s.obs.features.clone(), s.reward), (vec![7.0, 3.0], -1.0));
    let s = act(&mut env, 3);
    assert_eq!((s.obs.features.clone(), s.reward), (vec![7.0, 3.0], -1.0));

    // The same in continuous mode: drive right along row 0 at full speed until the border.
    let mut cfg = SapientinoConfig::default().with_map("report-map1");
    cfg.reward_outside_grid = -1.0;
    cfg.start_heading = 0.0;
    let mut env = Sapientino::new(&cfg).unwrap();
    env.reset(None);
    let mut rewards = Vec::new();
    let mut xs = Vec::new();
    for _ in 0..25 {
        let s = act(&mut env, 1);
        rewards.push(s.reward);
        xs.push(s.obs.features[0]);
    }
    // 0.2, 0.6, 1.0, ..., 7.4: no penalty while x ≤ 7.5, the border of the last column.
    let first_hit = rewards.iter().position(|r| *r != 0.0).unwrap();
    assert!((xs[first_hit - 1] - 7.4).abs() < 1e-5, "{xs:?}");
    assert_eq!(xs[first_hit], 7.5);
    assert_eq!(env.velocity(), 0.0);
}

#[test]
fn continuous_unicycle_rules_and_velocity_sign() {
    let mut cfg = SapientinoConfig::default().with_map("report-map1");
    cfg.start_x = 2;
    cfg.start_y = 3;
    let mut env = Sapientino::new(&cfg).unwrap(); // heading 90: up, toward -y
    env.reset(None);
    let s = act(&mut env, 1); // v = 0.2, y -= 0.2
    let f = &s.obs.features;
    assert!(
        (f[0] - 2.0).abs() < 1e-6 && (f[1] - 2.8).abs() < 1e-6,
        "{f:?}"
    );
    assert_eq!((f[2], f[3]), (0.0, 1.0)); // cos, sin of 90°
    // The velocity features are the real displacement: moving up means vy < 0.
    assert!(
        (f[4] - 0.0).abs() < 1e-6 && (f[5] + 0.2).abs() < 1e-6,
        "{f:?}"
    );
    let s = act(&mut env, 1); // v = 0.4
    assert!((s.obs.features[1] - 2.4).abs() < 1e-6);
    let s = act(&mut env, 1); // clipped at 0.4
    assert!((s.obs.features[1] - 2.0).abs() < 1e-6);
    assert!((env.velocity() - 0.4).abs() < 1e-12);
    // Turn left 10°: heading 100°, then move 0.4 along it.
    let s = act(&mut env, 0);
    let th = 100f64.to_radians();
    let f = &s.obs.features;
    assert!((f64::from(f[0]) - (2.0 + 0.4 * th.cos())).abs() < 1e-5);
    assert!((f64::from(f[1]) - (2.0 - 0.4 * th.sin())).abs() < 1e-5);
    assert!((f64::from(f[4]) - 0.4 * th.cos()).abs() < 1e-5);
    assert!((f64::from(f[5]) + 0.4 * th.sin()).abs() < 1e-5);
    assert!((s.info.pose.unwrap().theta - th).abs() < 1e-12);
    // Decelerate twice: 0.2 then 0 (min_velocity), and the robot stops.
    act(&mut env, 3);
    let before = act(&mut env, 3).obs.features.clone();
    let after = act(&mut env, 5).obs.features.clone();
    assert_eq!(before[..2], after[..2]);
}

#[test]
fn continuous_wall_stops_the_robot() {
    let mut cfg = SapientinoConfig::default().with_map("report-map2");
    cfg.start_x = 4;
    cfg.start_heading = 0.0; // facing the wall at column 5
    cfg.reward_outside_grid = -1.0;
    let mut env = Sapientino::new(&cfg).unwrap();
    env.reset(None);
    act(&mut env, 1); // x = 4.2
    let s = act(&mut env, 1); // x = 4.6 would be in column 5: undone
    assert!(
        (s.obs.features[0] - 4.2).abs() < 1e-6,
        "{:?}",
        s.obs.features
    );
    assert_eq!(s.reward, -1.0);
    assert_eq!(env.velocity(), 0.0);
    assert_eq!(s.obs.features[4], 0.0);
}

#[test]
fn differential_turns_and_moves_along_heading() {
    let cfg = SapientinoConfig::default()
        .with_map("report-map1")
        .with_commands(CommandSet::Differential);
    let mut env = Sapientino::new(&cfg).unwrap();
    let (obs, _) = env.reset(None);
    assert_eq!(obs.features, vec![0.0, 0.0, 1.0]); // heading 90 = up
    assert_eq!(act(&mut env, 1).obs.features, vec![0.0, 0.0, 1.0]); // up: blocked
    assert_eq!(act(&mut env, 3).obs.features, vec![0.0, 1.0, 1.0]); // backward = down
    assert_eq!(act(&mut env, 2).obs.features, vec![0.0, 1.0, 0.0]); // turn right: east
    assert_eq!(act(&mut env, 1).obs.features, vec![1.0, 1.0, 0.0]);
    assert_eq!(act(&mut env, 0).obs.features, vec![1.0, 1.0, 1.0]); // turn left: north
    assert_eq!(act(&mut env, 0).obs.features, vec![1.0, 1.0, 2.0]); // west
    assert_eq!(act(&mut env, 0).obs.features, vec![1.0, 1.0, 3.0]); // south
    assert_eq!(act(&mut env, 1).obs.features, vec![1.0, 2.0, 3.0]);
}

#[test]
fn beeps_label_colours_and_duplicates_cost() {
    let mut cfg = grid("report-map1");
    cfg.reward_duplicate_beep = -2.0;
    let mut env = Sapientino::new(&cfg).unwrap();
    let props = env.propositions();
    env.reset(None);
    // A beep on a blank cell: no label, no penalty the first time.
    let s = act(&mut env, 4);
    assert_eq!((s.info.labels, s.reward), (Labels::EMPTY, 0.0));
    let s = act(&mut env, 4);
    assert_eq!((s.info.labels, s.reward), (Labels::EMPTY, -2.0));
    act(&mut env, 3);
    let s = act(&mut env, 3);
    assert!(s.info.labels.is_empty()); // standing on red is not beeping it
    let s = act(&mut env, 4);
    assert_eq!(s.info.labels.names(&props), vec!["red"]);
    assert_eq!(s.reward, 0.0);
    assert_eq!(env.beep_count(0, 2), 1);
    let s = act(&mut env, 4);
    assert_eq!(s.info.labels.names(&props), vec!["red"]);
    assert_eq!(s.reward, -2.0);
    // Yellow at (4, 3).
    act(&mut env, 3);
    for _ in 0..4 {
        act(&mut env, 2);
    }
    let s = act(&mut env, 4);
    assert_eq!(s.info.labels.names(&props), vec!["yellow"]);
    // A reset forgets the beeps.
    env.reset(None);
    assert_eq!(env.beep_count(0, 2), 0);
}

#[test]
fn continuous_observation_has_beep_flag_and_colour_one_hot() {
    let mut cfg = SapientinoConfig::default().with_map("report-map1");
    cfg.start_y = 2; // on red
    let mut env = Sapientino::new(&cfg).unwrap();
    let (obs, _) = env.reset(None);
    assert_eq!(obs.features[6..], [0.0, 1.0, 0.0]);
    let s = act(&mut env, 4);
    assert_eq!(s.obs.features[6..], [1.0, 1.0, 0.0]);
    assert_eq!(s.info.labels, Labels::single(0));
    let s = act(&mut env, 5);
    assert_eq!(s.obs.features[6..], [0.0, 1.0, 0.0]);
}

#[test]
fn check_env_passes_on_every_map_and_command_set() {
    for (name, _) in BUILTIN_MAPS {
        for commands in [
            CommandSet::Grid,
            CommandSet::Differential,
            CommandSet::Continuous,
        ] {
            let mut cfg = SapientinoConfig::gym_sapientino()
                .with_map(name)
                .with_commands(commands);
            if name == &"gym-sapientino-map1" {
                cfg.start_x = 2; // (0, 0) is a wall there
            }
            let env = Sapientino::new(&cfg).unwrap();
            check_env(&mut TimeLimit::new(env, 200), 11, 3, 250)
                .unwrap_or_else(|e| panic!("{name} {commands:?}: {e}"));
        }
    }
}

#[test]
fn renders_png_and_svg() {
    let dir = std::env::temp_dir().join(format!("navrl-sap-render-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut env = Sapientino::new(&grid("report-map4")).unwrap();
    let (_, info) = env.reset(None);
    let mut poses = vec![info.pose.unwrap()];
    let mut beeps = Vec::new();
    for a in [3, 3, 4, 2, 3, 2, 2, 2, 4, 4, 1, 1, 2, 2] {
        let s = act(&mut env, a);
        poses.push(s.info.pose.unwrap());
        if a == 4 {
            beeps.push(poses.len() - 1);
        }
    }
    let map = env.map().clone();
    for ext in ["png", "svg"] {
        let path = dir.join(format!("episode.{ext}"));
        render_trajectory(&map, &poses, &beeps, Some("report-map4"), &path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.len() > 1000, "{ext}: {} bytes", bytes.len());
    }
    assert_eq!(
        &std::fs::read(dir.join("episode.png")).unwrap()[1..4],
        b"PNG"
    );
    let svg = std::fs::read_to_string(dir.join("episode.svg")).unwrap();
    assert!(
        svg.contains("<svg") && svg.contains(">\n3\n</text>"),
        "beep numbers drawn"
    );
    let err = render_trajectory(&map, &poses, &[99], None, &dir.join("x.png")).unwrap_err();
    assert_eq!(
        err.to_string(),
        "beep 1 refers to pose 99, but the trajectory has 15 poses"
    );
    assert!(render_trajectory(&map, &poses, &[], None, &dir.join("x.jpg")).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn turning_is_exact_and_periodic_with_or_without_the_turn_table() {
    // 10° divides 360: 36 left turns come back exactly; 25° does not (the sin_cos path).
    for (speed, right_first) in [(10.0, 80.0), (25.0, 65.0)] {
        let mut cfg = SapientinoConfig::default().with_map("report-map1");
        cfg.angular_speed = speed;
        let mut env = Sapientino::new(&cfg).unwrap();
        env.reset(None);
        let s = act(&mut env, 2);
        let theta = s.info.pose.unwrap().theta.to_degrees();
        assert!((theta - right_first).abs() < 1e-9, "{speed}: {theta}");
        let f = &s.obs.features;
        let r = right_first.to_radians();
        assert!(
            (f64::from(f[2]) - r.cos()).abs() < 1e-6 && (f64::from(f[3]) - r.sin()).abs() < 1e-6
        );
        act(&mut env, 0);
        let turns = (360.0 / speed) as usize;
        for _ in 0..turns {
            act(&mut env, 0);
        }
        let p = env.pose();
        if speed == 10.0 {
            assert_eq!(p.theta.to_degrees().round(), 90.0);
            assert_eq!(&act(&mut env, 5).obs.features[2..4], &[0.0, 1.0]);
        } else {
            // 14 turns of 25° = 350°: 10° short of a full circle.
            assert!(
                (p.theta.to_degrees() - 80.0).abs() < 1e-9,
                "{}",
                p.theta.to_degrees()
            );
        }
    }
}

mod properties {
    use super::*;
    use navrl_env::sapientino::Cell;
    use proptest::prelude::*;

    fn map_text() -> impl Strategy<Value = String> {
        (1usize..7, 1usize..6).prop_flat_map(|(cols, rows)| {
            proptest::collection::vec(
                proptest::sample::select(vec![' ', ' ', ' ', '#', 'r', 'g', 'b', 'y', 'P']),
                cols * rows,
            )
            .prop_map(move |cells| {
                let mut text = String::new();
                for row in cells.chunks(cols) {
                    text.push('|');
                    text.extend(row);
                    text.push_str("|\n");
                }
                text
            })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Any map that parses prints back to text that parses to the same map.
        #[test]
        fn parse_print_round_trip(text in map_text()) {
            match SapientinoMap::parse(&text, "p") {
                Ok(map) => prop_assert_eq!(SapientinoMap::parse(&map.to_text(), "p").unwrap(), map),
                Err(e) => prop_assert_eq!(e.kind, MapErrorKind::NoFreeCell),
            }
        }

        /// Whatever the actions and speeds, the robot stays in the grid and out of walls.
        #[test]
        fn robot_never_leaves_the_grid_nor_enters_a_wall(
            actions in proptest::collection::vec(0usize..6, 1..300),
            speed in 0.05f64..0.95,
            turn in 1.0f64..90.0,
            commands in proptest::sample::select(vec![
                CommandSet::Grid, CommandSet::Differential, CommandSet::Continuous,
            ]),
        ) {
            let mut cfg = SapientinoConfig::default().with_map("report-map4").with_commands(commands);
            cfg.max_velocity = speed;
            cfg.min_velocity = -speed / 2.0;
            cfg.acceleration = speed / 2.0;
            cfg.angular_speed = turn;
            let mut env = Sapientino::new(&cfg).unwrap();
            let space = env.observation_space();
            env.reset(None);
            let map = env.map().clone();
            for a in actions {
                let s = act(&mut env, a);
                prop_assert!(space.contains(&s.obs));
                let p = s.info.pose.unwrap();
                prop_assert!((-0.5..=7.5).contains(&p.x) && (-0.5..=3.5).contains(&p.y));
                let col = ((p.x + 0.5) as usize).min(7);
                let row = ((p.y + 0.5) as usize).min(3);
                prop_assert!(map.cell(col, row) != Cell::Wall, "in a wall at {:?}", p);
            }
        }
    }
}
