//! `episodes.json`: recorded evaluation episodes, checked and packed for the replay player.
//!
//! The file is a JSON array of [`EpisodeReplay`] in its serde form (see
//! [`navrl_env::replay`]): actions are `{"Discrete": k}` or `{"Continuous": [..]}` (or `null`
//! at the reset), labels a bit set over `propositions` (bit `i` = proposition `i`), poses
//! `{x, y, theta}`. Checks beyond the types: every episode has at least the reset step, poses
//! are finite, every step has one automaton state per goal of `automata.json` (when given) and
//! each state is in range, and labels only name existing propositions. Errors name the
//! episode, step and field (`[2].steps[17].automata[0]`).
//!
//! The page gets the steps column by column (poses as `[x, y, theta]`, actions as an index
//! or a vector, labels as proposition indices), rounded to 6 significant digits: a
//! 400-step Sapientino episode packs to about 20 kB. The scene's named places (`regions`,
//! absent in older files) get the colour `navrl render` draws them in, and an episode whose
//! steps carry automaton states gets `state_colors`, the palette its trail is coloured by.

use crate::ReportError;
use crate::automata::Automaton;
use crate::json::{num, round_all};
use navrl_env::Action;
use navrl_env::diffdrive::regions::region_color;
use navrl_env::diffdrive::render::state_color;
use navrl_env::replay::EpisodeReplay;
use serde_json::{Value, json};
use std::path::Path;

/// Parses and checks the text of an `episodes.json` against the goals of `automata.json`
/// (`None` when that file is absent).
pub fn parse(
    text: &str,
    path: &Path,
    automata: Option<&[Automaton]>,
) -> Result<Vec<EpisodeReplay>, ReportError> {
    let episodes: Vec<EpisodeReplay> =
        serde_json::from_str(text).map_err(|e| ReportError::json(path, &e))?;
    for (i, ep) in episodes.iter().enumerate() {
        let fe = |field: String, msg: String| ReportError::field(path, field, msg);
        if ep.steps.is_empty() {
            return Err(fe(
                format!("[{i}].steps"),
                "empty: an episode holds at least its reset step".into(),
            ));
        }
        let b = ep.scene.bounds;
        if b.iter().any(|v| !v.is_finite()) || b[2] <= b[0] || b[3] <= b[1] {
            return Err(fe(
                format!("[{i}].scene.bounds"),
                format!("{b:?} is not a box [min_x, min_y, max_x, max_y] with max > min"),
            ));
        }
        let goals = ep.steps[0].automata.len();
        for (t, s) in ep.steps.iter().enumerate() {
            let at = |f: &str| format!("[{i}].steps[{t}].{f}");
            if ![s.pose.x, s.pose.y, s.pose.theta]
                .iter()
                .all(|v| v.is_finite())
            {
                return Err(fe(at("pose"), "not finite".into()));
            }
            if s.automata.len() != goals {
                return Err(fe(
                    at("automata"),
                    format!(
                        "{} states, but the reset step has {goals}",
                        s.automata.len()
                    ),
                ));
            }
            if let Some(auto) = automata {
                if s.automata.len() != auto.len() {
                    return Err(fe(
                        at("automata"),
                        format!(
                            "{} states, but automata.json has {} goals",
                            s.automata.len(),
                            auto.len()
                        ),
                    ));
                }
                for (g, (&q, a)) in s.automata.iter().zip(auto).enumerate() {
                    if q >= a.states {
                        return Err(fe(
                            format!("{}[{g}]", at("automata")),
                            format!("state {q}, but goal `{}` has {} states", a.name, a.states),
                        ));
                    }
                }
            }
            if let Some(bad) = s.labels.iter().find(|&k| k >= ep.propositions.len()) {
                return Err(fe(
                    at("labels"),
                    format!(
                        "bit {bad} set, but there are {} propositions",
                        ep.propositions.len()
                    ),
                ));
            }
        }
    }
    Ok(episodes)
}

/// The page's view of one episode.
pub(crate) fn pack(ep: &EpisodeReplay, run: usize, index: usize) -> Value {
    let mut scene = serde_json::to_value(&ep.scene).unwrap_or(Value::Null);
    round_all(&mut scene);
    // Places in the colours `navrl render` draws them in.
    if let Some(regions) = scene.get_mut("regions").and_then(Value::as_array_mut) {
        for (i, r) in regions.iter_mut().enumerate() {
            let name = r["name"].as_str().unwrap_or_default().to_string();
            r["color"] = hex(region_color(&name, i)).into();
        }
    }
    let pose: Vec<Value> = ep
        .steps
        .iter()
        .map(|s| json!([num(s.pose.x), num(s.pose.y), num(s.pose.theta)]))
        .collect();
    let action: Vec<Value> = ep
        .steps
        .iter()
        .map(|s| match &s.action {
            None => Value::Null,
            Some(Action::Discrete(k)) => Value::from(*k),
            Some(Action::Continuous(v)) => v.iter().map(|x| num(f64::from(*x))).collect(),
        })
        .collect();
    let reward: Vec<Value> = ep.steps.iter().map(|s| num(s.reward)).collect();
    let automata: Vec<&Vec<u32>> = ep.steps.iter().map(|s| &s.automata).collect();
    let labels: Vec<Vec<usize>> = ep.steps.iter().map(|s| s.labels.iter().collect()).collect();
    let mut v = json!({
        "run": run,
        "index": index,
        "scene": scene,
        "propositions": ep.propositions,
        "ret": num(ep.ret),
        "success": ep.success,
        "seed": ep.seed.map(|s| s.to_string()),
        "pose": pose,
        "action": action,
        "reward": reward,
        "automata": automata,
        "labels": labels,
    });
    if ep.steps.iter().any(|s| !s.automata.is_empty()) {
        // The trail's colours by automaton state, as in `navrl render`'s pictures.
        v["state_colors"] = (0..STATE_COLORS).map(|q| hex(state_color(q))).collect();
    }
    if ep.steps.iter().any(|s| s.snapshot.is_some()) {
        let mut snaps: Value = ep
            .steps
            .iter()
            .map(|s| serde_json::to_value(&s.snapshot).unwrap_or(Value::Null))
            .collect();
        round_all(&mut snaps);
        v["snap"] = snaps;
    }
    v
}

/// How many colours the trail's state palette has (states repeat them modulo this).
const STATE_COLORS: u32 = 8;

fn hex((r, g, b): (u8, u8, u8)) -> String {
    format!("#{r:02x}{g:02x}{b:02x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    const STEP: &str =
        r#"{"pose":{"x":0,"y":0,"theta":1.57},"action":null,"reward":0,"automata":[0],"labels":0}"#;

    fn episode(steps: &str) -> String {
        format!(
            r#"[{{"scene":{{"env":"sapientino","bounds":[-0.5,-0.5,7.5,3.5],"y_down":true,"cells":[],
            "segments":[],"circles":[],"robot_radius":0.3}},"propositions":["red","blue"],
            "steps":[{steps}],"ret":0,"success":null,"seed":7}}]"#
        )
    }

    #[test]
    fn packs_columns() {
        let s2 = r#"{"pose":{"x":0.4,"y":0,"theta":1.57},"action":{"Discrete":4},"reward":1.5,"automata":[1],"labels":2}"#;
        let eps = parse(&episode(&format!("{STEP},{s2}")), Path::new("e.json"), None).unwrap();
        let v = pack(&eps[0], 0, 0);
        assert_eq!(v["action"], json!([null, 4]));
        assert_eq!(v["labels"], json!([[], [1]]));
        assert_eq!(v["automata"], json!([[0], [1]]));
        assert_eq!(v["seed"], json!("7"));
        assert!(v.get("snap").is_none());
    }

    #[test]
    fn checks_states_and_labels() {
        let auto = crate::automata::parse(
            r#"[{"name":"g","dfa":{"states":1,"transitions":[]}}]"#,
            Path::new("a.json"),
        )
        .unwrap();
        let s2 = STEP.replace("\"automata\":[0]", "\"automata\":[3]");
        let e = parse(
            &episode(&format!("{STEP},{s2}")),
            Path::new("e.json"),
            Some(&auto),
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "e.json: field `[0].steps[1].automata[0]`: state 3, but goal `g` has 1 states"
        );
        let s3 = STEP.replace("\"labels\":0", "\"labels\":4");
        let e = parse(&episode(&s3), Path::new("e.json"), None).unwrap_err();
        assert!(
            e.to_string().contains("`[0].steps[0].labels`: bit 2 set"),
            "{e}"
        );
        let e = parse(&episode(""), Path::new("e.json"), None).unwrap_err();
        assert!(e.to_string().contains("`[0].steps`: empty"));
        let e = parse("[{\"scene\": 3}]", Path::new("e.json"), None).unwrap_err();
        assert!(e.to_string().starts_with("e.json:1:"), "{e}");
    }
}
