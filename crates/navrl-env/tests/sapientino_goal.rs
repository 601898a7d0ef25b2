//! The temporal-goal wrapper on Sapientino: rewards once, termination on acceptance and on
//! sinks, several goals, both shapings with hand-checked numbers, counterfactuals, and the
//! environment checker on wrapper stacks.

use navrl_env::check::check_env;
use navrl_env::sapientino::{CommandSet, Sapientino, SapientinoConfig};
use navrl_env::wrappers::{Goal, GoalAutomaton, Shaping, TemporalGoal, TimeLimit};
use navrl_env::{Action, Env, LabelAlphabet, Step};

/// Grid Sapientino on `map`, starting at (0, 0).
fn grid(map: &str) -> Sapientino {
    let cfg = SapientinoConfig::default()
        .with_map(map)
        .with_commands(CommandSet::Grid);
    Sapientino::new(&cfg).unwrap()
}

fn seq(env: &Sapientino, colours: &[&str]) -> GoalAutomaton {
    GoalAutomaton::sequence(
        colours,
        &env.propositions(),
        &LabelAlphabet::AtMostOne,
        "the map",
    )
    .unwrap()
}

fn act(env: &mut impl Env, a: usize) -> Step {
    env.step(&Action::Discrete(a))
}

fn run(env: &mut impl Env, actions: &[usize]) -> Vec<Step> {
    actions.iter().map(|&a| act(env, a)).collect()
}

// Grid actions.
const L: usize = 0;
const U: usize = 1;
const R: usize = 2;
const D: usize = 3;
const BEEP: usize = 4;

/// report-map1: start (0, 0); red at (0, 2); yellow at (4, 3).
const TO_RED: [usize; 2] = [D, D];
const RED_TO_YELLOW: [usize; 5] = [D, R, R, R, R];

#[test]
fn pays_once_and_terminates_on_acceptance() {
    let env = grid("report-map1");
    let a = seq(&env, &["red", "yellow"]);
    let mut tg = TemporalGoal::new(env, vec![Goal::new("ry", a, 500.0)]).unwrap();
    let (obs, info) = tg.reset(Some(1));
    assert_eq!(obs.automata, vec![0]);
    assert_eq!(info.success, Some(false));
    assert_eq!(tg.observation_space().automata, vec![4]);

    // Yellow first is absorbed by `!red*`; it neither pays nor fails.
    let mut steps = run(&mut tg, &[D, D, D, R, R, R, R, BEEP]);
    assert_eq!(steps.last().unwrap().obs.automata, vec![0]);
    steps.extend(run(&mut tg, &[L, L, L, L, U, BEEP]));
    let s = steps.last().unwrap();
    assert_eq!(
        (s.obs.automata.clone(), s.reward, s.terminated),
        (vec![1], 0.0, false)
    );
    // Red again: the `!yellow*` loop absorbs it.
    let s = act(&mut tg, BEEP);
    assert_eq!((s.obs.automata.clone(), s.reward), (vec![1], 0.0));
    let steps = run(&mut tg, &RED_TO_YELLOW);
    assert!(steps.iter().all(|s| s.reward == 0.0 && !s.terminated));
    let s = act(&mut tg, BEEP);
    assert_eq!(s.obs.automata, vec![2]);
    assert_eq!(s.reward, 500.0);
    assert!(s.terminated && !s.truncated);
    assert_eq!(s.info.success, Some(true));
    assert!(tg.observation_space().contains(&s.obs));
    // A new episode starts over.
    let (obs, _) = tg.reset(None);
    assert_eq!(obs.automata, vec![0]);
}

#[test]
fn sink_ends_the_episode_when_asked() {
    // A goal that must see red *immediately*: <red>end. Its DFA sinks on any other first
    // letter. Built with from_fn: 0 --red--> 1 (accepting), anything else -> 2 (sink).
    let env = grid("report-map1");
    let props = env.propositions();
    let strict = |terminate: bool| {
        let a = GoalAutomaton::from_fn(
            vec!["red".into()],
            3,
            0,
            &[false, true, false],
            |q, letter| match (q, letter) {
                (0, [0]) => 1,
                _ => 2,
            },
            &props,
            &LabelAlphabet::AtMostOne,
            "map report-map1",
        )
        .unwrap();
        assert!(a.is_sink(2) && !a.is_sink(0));
        Goal::new("strict", a, 1.0).with_terminate_on_sink(terminate)
    };
    let mut tg = TemporalGoal::new(grid("report-map1"), vec![strict(true)]).unwrap();
    tg.reset(None);
    let s = act(&mut tg, D);
    assert!(s.terminated);
    assert_eq!(
        (s.obs.automata.clone(), s.info.success),
        (vec![2], Some(false))
    );
    assert_eq!(s.reward, 0.0);

    let mut tg = TemporalGoal::new(grid("report-map1"), vec![strict(false)]).unwrap();
    tg.reset(None);
    let s = act(&mut tg, D);
    assert!(!s.terminated);
    assert_eq!(s.obs.automata, vec![2]);
}

#[test]
fn unknown_atom_is_an_error_naming_the_map() {
    let env = grid("report-map1");
    let err = GoalAutomaton::sequence(
        &["red", "green"],
        &env.propositions(),
        &LabelAlphabet::AtMostOne,
        "map report-map1",
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "formula names `green`, but map report-map1 has only red, yellow"
    );
}

#[test]
fn several_goals_each_pay_their_reward_and_end_together() {
    let env = grid("report-map1");
    let red = seq(&env, &["red"]);
    let yellow = seq(&env, &["yellow"]);
    let mut tg = TemporalGoal::new(
        env,
        vec![
            Goal::new("red", red, 10.0),
            Goal::new("yellow", yellow, 3.0),
        ],
    )
    .unwrap();
    assert_eq!(tg.observation_space().automata, vec![3, 3]);
    let (obs, _) = tg.reset(None);
    assert_eq!(obs.automata, vec![0, 0]);
    run(&mut tg, &TO_RED);
    let s = act(&mut tg, BEEP);
    assert_eq!(
        (s.obs.automata.clone(), s.reward, s.terminated),
        (vec![1, 0], 10.0, false)
    );
    assert_eq!(s.info.success, Some(false));
    // The satisfied goal is frozen: beeping red again pays nothing and does not sink it.
    let s = act(&mut tg, BEEP);
    assert_eq!(
        (s.obs.automata.clone(), s.reward, s.terminated),
        (vec![1, 0], 0.0, false)
    );
    run(&mut tg, &RED_TO_YELLOW);
    let s = act(&mut tg, BEEP);
    assert_eq!((s.obs.automata.clone(), s.reward), (vec![1, 1], 3.0));
    assert!(s.terminated);
    assert_eq!(s.info.success, Some(true));
}

#[test]
fn report_shaping_matches_hand_computed_numbers() {
    // R = 500, ρ = 0.65, n = 3: s = round(500·0.65/3, 2) = 108.33 per colour, and on
    // acceptance also s·(1−ρ)·n = 108.33·0.35·3 = 113.7465. Total 438.7365 (≈ R·ρ·(2−ρ)).
    let env = grid("report-map3"); // red (0, 2), yellow (4, 3), blue (7, 0)
    let a = seq(&env, &["red", "yellow", "blue"]);
    let goal = Goal::new("ryb", a, 500.0).with_shaping(Shaping::Report { rate: 0.65 });
    let mut tg = TemporalGoal::new(env, vec![goal]).unwrap();
    tg.reset(None);
    let mut rewards = Vec::new();
    for s in run(&mut tg, &[D, D, BEEP, BEEP]) {
        rewards.push(s.reward);
    }
    for s in run(&mut tg, &RED_TO_YELLOW) {
        rewards.push(s.reward);
    }
    rewards.push(act(&mut tg, BEEP).reward);
    for s in run(&mut tg, &[R, R, R, U, U, U]) {
        rewards.push(s.reward);
    }
    let last = act(&mut tg, BEEP);
    rewards.push(last.reward);
    assert!(last.terminated);
    let nonzero: Vec<f64> = rewards.iter().copied().filter(|r| *r != 0.0).collect();
    assert_eq!(nonzero.len(), 3, "{rewards:?}");
    assert!((nonzero[0] - 108.33).abs() < 1e-9);
    assert!((nonzero[1] - 108.33).abs() < 1e-9);
    assert!((nonzero[2] - (108.33 + 113.7465)).abs() < 1e-9);
    let total: f64 = rewards.iter().sum();
    assert!((total - 438.7365).abs() < 1e-9, "{total}");

    // ρ = 1: 500/3 rounded to 166.67, three times, no bonus.
    let env = grid("report-map3");
    let a = seq(&env, &["red", "yellow", "blue"]);
    let goal = Goal::new("ryb", a, 500.0).with_shaping(Shaping::Report { rate: 1.0 });
    let mut tg = TemporalGoal::new(env, vec![goal]).unwrap();
    tg.reset(None);
    let mut total = 0.0;
    for a in [D, D, BEEP]
        .into_iter()
        .chain(RED_TO_YELLOW)
        .chain([BEEP, R, R, R, U, U, U, BEEP])
    {
        total += act(&mut tg, a).reward;
    }
    assert!((total - 500.01).abs() < 1e-9, "{total}");
}

#[test]
fn report_shaping_rejects_bad_rates() {
    let env = grid("report-map1");
    let a = seq(&env, &["red"]);
    let goal = Goal::new("<!red*; red>end", a, 500.0).with_shaping(Shaping::Report { rate: 0.0 });
    let err = TemporalGoal::new(env, vec![goal]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "goal 1 (`<!red*; red>end`): `reduction_rate`: 0 is not in (0, 1]"
    );
}

#[test]
fn potential_shaping_matches_hand_computed_numbers() {
    // Φ(q) = −k·d(q) with k = 10, γ = 0.9, two colours (d = 2, 1, 0).
    //   ordinary step in q0: F = 0.9·(−20) − (−20) = +2
    //   red beep q0 → q1:    F = 0.9·(−10) − (−20) = +11
    //   step in q1:          F = 0.9·(−10) − (−10) = +1
    //   yellow beep q1 → q2 (terminal, Φ = 0): F = 0 − (−10) = +10, plus R = 100.
    let env = grid("report-map1");
    let a = seq(&env, &["red", "yellow"]);
    let goal = Goal::new("ry", a, 100.0).with_shaping(Shaping::Potential {
        discount: 0.9,
        scale: 10.0,
    });
    let mut tg = TemporalGoal::new(env, vec![goal]).unwrap();
    tg.reset(None);
    let r: Vec<f64> = run(&mut tg, &[D, D, BEEP, D])
        .iter()
        .map(|s| s.reward)
        .collect();
    let expect = [2.0, 2.0, 11.0, 1.0];
    for (got, want) in r.iter().zip(expect) {
        assert!((got - want).abs() < 1e-9, "{r:?}");
    }
    run(&mut tg, &[R, R, R, R]);
    let s = act(&mut tg, BEEP);
    assert!(s.terminated);
    assert!((s.reward - 110.0).abs() < 1e-9, "{}", s.reward);
}

#[test]
fn potential_shaping_telescopes_on_terminal_episodes() {
    // With γ = 1 the shaping terms of an episode that ends in acceptance sum to −Φ(q0)
    // = k·n, whatever the path: 500 + 2·k for two colours.
    let env = grid("report-map1");
    let a = seq(&env, &["red", "yellow"]);
    let goal = Goal::new("ry", a, 500.0).with_shaping(Shaping::Potential {
        discount: 1.0,
        scale: 7.0,
    });
    let mut tg = TemporalGoal::new(env, vec![goal]).unwrap();
    for path in [
        vec![D, D, BEEP, D, R, R, R, R, BEEP],
        vec![
            D, D, D, R, R, R, R, BEEP, L, L, L, L, U, BEEP, BEEP, D, R, R, R, R, BEEP,
        ],
    ] {
        tg.reset(None);
        let steps = run(&mut tg, &path);
        assert!(steps.last().unwrap().terminated);
        let total: f64 = steps.iter().map(|s| s.reward).sum();
        assert!((total - 514.0).abs() < 1e-9, "{total}");
    }
}

#[test]
fn counterfactuals_cover_every_non_terminal_joint_state() {
    let env = grid("report-map1");
    let a = seq(&env, &["red", "yellow"]); // states 0, 1, 2 (accepting), 3 (sink)
    let goal = Goal::new("ry", a, 500.0);
    let mut tg = TemporalGoal::new(env, vec![goal])
        .unwrap()
        .with_counterfactuals(true);
    tg.reset(None);
    let s = act(&mut tg, D);
    // Terminal joint states (2 accepting, 3 sink) are left out.
    let from: Vec<Vec<u32>> = s
        .info
        .counterfactuals
        .iter()
        .map(|c| c.automata.clone())
        .collect();
    assert_eq!(from, vec![vec![0], vec![1]]);
    assert!(
        s.info
            .counterfactuals
            .iter()
            .all(|c| c.next_automata == c.automata && c.reward == 0.0)
    );
    // Beeping yellow: from q1 it would accept (pay 500, terminate); from q0 it stays.
    run(&mut tg, &[D, D, R, R, R, R]);
    let s = act(&mut tg, BEEP);
    assert_eq!(s.obs.automata, vec![0]);
    let cf = &s.info.counterfactuals;
    assert_eq!(cf.len(), 2);
    assert_eq!(
        (cf[0].next_automata.clone(), cf[0].reward, cf[0].terminated),
        (vec![0], 0.0, false)
    );
    assert_eq!(
        (cf[1].next_automata.clone(), cf[1].reward, cf[1].terminated),
        (vec![2], 500.0, true)
    );
    // The real transition is among the counterfactuals, with the same reward.
    let real = cf.iter().find(|c| c.automata == vec![0]).unwrap();
    assert_eq!((real.reward, real.terminated), (s.reward, s.terminated));
}

#[test]
fn counterfactuals_of_two_goals_are_joint() {
    let env = grid("report-map1");
    let red = seq(&env, &["red"]);
    let yellow = seq(&env, &["yellow"]);
    let mut tg = TemporalGoal::new(
        env,
        vec![
            Goal::new("red", red, 10.0),
            Goal::new("yellow", yellow, 3.0),
        ],
    )
    .unwrap()
    .with_counterfactuals(true);
    tg.reset(None);
    run(&mut tg, &TO_RED);
    let s = act(&mut tg, BEEP);
    // Joint states with no sink and not both accepting: (0,0), (0,1), (1,0).
    let cf = &s.info.counterfactuals;
    let from: Vec<Vec<u32>> = cf.iter().map(|c| c.automata.clone()).collect();
    assert_eq!(from, vec![vec![0, 0], vec![0, 1], vec![1, 0]]);
    assert_eq!(
        (cf[0].next_automata.clone(), cf[0].reward, cf[0].terminated),
        (vec![1, 0], 10.0, false)
    );
    assert_eq!(
        (cf[1].next_automata.clone(), cf[1].reward, cf[1].terminated),
        (vec![1, 1], 10.0, true)
    );
    assert_eq!(
        (cf[2].next_automata.clone(), cf[2].reward, cf[2].terminated),
        (vec![1, 0], 0.0, false)
    );
}

#[test]
fn check_env_passes_on_wrapper_stacks() {
    for commands in [
        CommandSet::Grid,
        CommandSet::Differential,
        CommandSet::Continuous,
    ] {
        let cfg = SapientinoConfig::gym_sapientino()
            .with_map("report-map3")
            .with_commands(commands);
        let env = Sapientino::new(&cfg).unwrap();
        let a = seq(&env, &["red", "yellow", "blue"]);
        let b = seq(&env, &["blue"]);
        let goals = vec![
            Goal::new("ryb", a, 500.0).with_shaping(Shaping::Report { rate: 0.65 }),
            Goal::new("b", b, 1.0).with_shaping(Shaping::Potential {
                discount: 0.99,
                scale: 1.0,
            }),
        ];
        let tg = TemporalGoal::new(env, goals)
            .unwrap()
            .with_counterfactuals(true);
        check_env(&mut TimeLimit::new(tg, 300), 5, 4, 400)
            .unwrap_or_else(|e| panic!("{commands:?}: {e}"));
    }
}

// ---------------------------------------------------------------- compiled formulas

mod compiled {
    use super::*;
    use navrl_env::Labels;
    use navrl_env::sapientino::{SapientinoMap, TASKS};
    use navrl_env::wrappers::temporal_goal::{GoalLogic, TemporalGoalConfig};
    use navrl_env::wrappers::{GoalConfig, ShapingKind};
    use rand::{Rng, SeedableRng};

    #[test]
    fn report_formulas_compile_to_the_hand_built_sequence_automata() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for t in TASKS {
            let env = grid(t.map);
            let props = env.propositions();
            let compiled = GoalAutomaton::compile(
                t.formula,
                GoalLogic::Ldlf,
                &props,
                &LabelAlphabet::AtMostOne,
                100_000,
                t.map,
            )
            .unwrap();
            let colours: Vec<&str> = ["red", "yellow", "blue"]
                .into_iter()
                .filter(|c| t.formula.contains(c))
                .collect();
            // The formulas list colours in the order red, yellow/blue, blue.
            let mut order = colours.clone();
            order.sort_by_key(|c| t.formula.find(&format!("; {c}")).unwrap_or(0));
            let by_hand = seq(&env, &order);
            assert_eq!(compiled.num_states(), by_hand.num_states(), "{}", t.name);
            // Same acceptance, sinks and distances along random label traces.
            for _ in 0..200 {
                let (mut p, mut q) = (compiled.initial(), by_hand.initial());
                for _ in 0..12 {
                    let i = rng.random_range(0..=props.len());
                    let l = if i == props.len() {
                        Labels::EMPTY
                    } else {
                        Labels::single(i)
                    };
                    p = compiled.step(p, l);
                    q = by_hand.step(q, l);
                    assert_eq!(
                        compiled.is_accepting(p),
                        by_hand.is_accepting(q),
                        "{}",
                        t.name
                    );
                    assert_eq!(compiled.is_sink(p), by_hand.is_sink(q), "{}", t.name);
                    assert_eq!(
                        compiled.distance_to_accept(p),
                        by_hand.distance_to_accept(q),
                        "{}",
                        t.name
                    );
                }
            }
        }
    }

    #[test]
    fn config_errors_name_goal_formula_and_map() {
        let env = grid("report-map1");
        let cfg = TemporalGoalConfig::single("<!red*; red; !green*; green>end");
        let err = TemporalGoal::from_config(env, &cfg, "map report-map1").unwrap_err();
        assert_eq!(
            err.to_string(),
            "goal 1 (`<!red*; red; !green*; green>end`): formula names `green`, but map \
             report-map1 has only red, yellow"
        );
        let cfg = TemporalGoalConfig::single("<!red*; red>end ((");
        let err =
            TemporalGoal::from_config(grid("report-map1"), &cfg, "map report-map1").unwrap_err();
        assert!(
            err.to_string()
                .starts_with("goal 1 (`<!red*; red>end ((`): "),
            "{err}"
        );
        let text = "[[goals]]\nformula = \"<!red*; red>end\"\nshaping = \"potentail\"\n";
        let err = toml::from_str::<TemporalGoalConfig>(text).unwrap_err();
        assert!(err.to_string().contains("potentail"), "{err}");
    }

    #[test]
    fn three_colour_task_from_config_runs_to_success() {
        let t = navrl_env::sapientino::task("three-colours").unwrap();
        let env = grid(t.map);
        let mut goal = GoalConfig::new(t.formula);
        goal.shaping = ShapingKind::Report;
        goal.reduction_rate = 0.65;
        let cfg = TemporalGoalConfig {
            goals: vec![goal],
            counterfactuals: true,
            max_states: 1000,
        };
        let mut tg = TemporalGoal::from_config(env, &cfg, t.map).unwrap();
        assert_eq!(tg.observation_space().automata, vec![5]);
        tg.reset(None);
        let path: Vec<usize> = [D, D, BEEP]
            .into_iter()
            .chain(RED_TO_YELLOW)
            .chain([BEEP, R, R, R, U, U, U, BEEP])
            .collect();
        let steps = run(&mut tg, &path);
        let last = steps.last().unwrap();
        assert!(last.terminated && last.info.success == Some(true));
        let total: f64 = steps.iter().map(|s| s.reward).sum();
        assert!((total - 438.7365).abs() < 1e-9, "{total}");
        assert!(!last.info.counterfactuals.is_empty());
        assert!(SapientinoMap::builtin(t.map).is_some());
    }

    #[test]
    fn ltlf_goals_compile_and_pay() {
        let env = grid("report-map1");
        let mut cfg = TemporalGoalConfig::single("F(red & X[!](F(yellow)))"); // X[!]: strong next (Lydia)
        cfg.goals[0].logic = GoalLogic::Ltlf;
        cfg.goals[0].reward = 1.0;
        let mut tg = TemporalGoal::from_config(env, &cfg, "map report-map1").unwrap();
        tg.reset(None);
        run(&mut tg, &TO_RED);
        assert_eq!(act(&mut tg, BEEP).reward, 0.0);
        run(&mut tg, &RED_TO_YELLOW);
        let s = act(&mut tg, BEEP);
        assert_eq!(s.reward, 1.0);
        assert!(s.terminated);
    }

    #[test]
    fn check_env_passes_on_compiled_stacks_of_every_task() {
        for t in TASKS {
            for commands in [CommandSet::Grid, CommandSet::Continuous] {
                let cfg = SapientinoConfig::default()
                    .with_map(t.map)
                    .with_commands(commands);
                let env = Sapientino::new(&cfg).unwrap();
                let tg =
                    TemporalGoal::from_config(env, &TemporalGoalConfig::single(t.formula), t.map)
                        .unwrap();
                check_env(&mut TimeLimit::new(tg, 100), 3, 3, 120)
                    .unwrap_or_else(|e| panic!("{} {commands:?}: {e}", t.name));
            }
        }
    }
}
