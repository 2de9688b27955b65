//! The JSON documents of `sicnav orca-step` (see
//! `shared/design/interfaces.md`): one synchronous RVO2 step of a crowd.
//!
//! Input: `{"time_step", "neighbor_dist", "max_neighbors", "agents": [{"position",
//! "velocity", "pref_velocity", "radius", "max_speed", "time_horizon",
//! "time_horizon_obst"}], "obstacles": [[[x1, y1], [x2, y2]], ...]}` (obstacles
//! optional). Output: `{"velocities": [...], "positions": [...]}` in agent order.
use crate::crowd::{Agent, Crowd};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// A malformed input document: which field, and what is wrong with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct InputError {
    /// The field, as a path (`agents[2].radius`), or `document`.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

fn err(field: &str, message: impl Into<String>) -> InputError {
    InputError {
        field: field.to_string(),
        message: message.into(),
    }
}

/// One validated `orca-step` input.
#[derive(Clone, Debug, PartialEq)]
pub struct StepInput {
    /// Time step (s), > 0.
    pub time_step: f64,
    /// Neighbour distance (m), >= 0.
    pub neighbor_dist: f64,
    /// Maximum agent neighbours.
    pub max_neighbors: usize,
    /// Agents (their `neighbor_dist` / `max_neighbors` are the global ones).
    pub agents: Vec<Agent>,
    /// Segment obstacles.
    pub obstacles: Vec<[[f64; 2]; 2]>,
}

/// The `orca-step` output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepOutput {
    /// New velocities (m/s), in agent order.
    pub velocities: Vec<[f64; 2]>,
    /// New positions (m), in agent order.
    pub positions: Vec<[f64; 2]>,
}

fn get<'a>(obj: &'a Value, key: &str, path: &str) -> Result<&'a Value, InputError> {
    obj.get(key).ok_or_else(|| err(path, "missing field"))
}

fn number(v: &Value, path: &str) -> Result<f64, InputError> {
    let x = v.as_f64().ok_or_else(|| err(path, "expected a number"))?;
    if !x.is_finite() {
        return Err(err(path, "must be finite"));
    }
    Ok(x)
}

fn positive(v: &Value, path: &str) -> Result<f64, InputError> {
    let x = number(v, path)?;
    if x <= 0.0 {
        return Err(err(path, format!("must be positive, got {x}")));
    }
    Ok(x)
}

fn vec2(v: &Value, path: &str) -> Result<[f64; 2], InputError> {
    let a = v
        .as_array()
        .filter(|a| a.len() == 2)
        .ok_or_else(|| err(path, "expected [x, y]"))?;
    Ok([
        number(&a[0], &format!("{path}[0]"))?,
        number(&a[1], &format!("{path}[1]"))?,
    ])
}

/// Parses and validates an `orca-step` document.
pub fn parse_step_input(text: &str) -> Result<StepInput, InputError> {
    let doc: Value =
        serde_json::from_str(text).map_err(|e| err("document", format!("invalid JSON: {e}")))?;
    if !doc.is_object() {
        return Err(err("document", "expected a JSON object"));
    }
    let time_step = positive(get(&doc, "time_step", "time_step")?, "time_step")?;
    let neighbor_dist = number(
        get(&doc, "neighbor_dist", "neighbor_dist")?,
        "neighbor_dist",
    )?;
    if neighbor_dist < 0.0 {
        return Err(err("neighbor_dist", "must be non-negative"));
    }
    let max_neighbors = get(&doc, "max_neighbors", "max_neighbors")?
        .as_u64()
        .ok_or_else(|| err("max_neighbors", "expected a non-negative integer"))?
        as usize;
    let agents_v = get(&doc, "agents", "agents")?
        .as_array()
        .ok_or_else(|| err("agents", "expected an array"))?;
    let mut agents = Vec::with_capacity(agents_v.len());
    for (i, a) in agents_v.iter().enumerate() {
        let p = format!("agents[{i}]");
        if !a.is_object() {
            return Err(err(&p, "expected an object"));
        }
        let f = |k: &str| format!("{p}.{k}");
        agents.push(Agent {
            position: vec2(get(a, "position", &f("position"))?, &f("position"))?,
            velocity: vec2(get(a, "velocity", &f("velocity"))?, &f("velocity"))?,
            pref_velocity: vec2(
                get(a, "pref_velocity", &f("pref_velocity"))?,
                &f("pref_velocity"),
            )?,
            radius: positive(get(a, "radius", &f("radius"))?, &f("radius"))?,
            max_speed: positive(get(a, "max_speed", &f("max_speed"))?, &f("max_speed"))?,
            time_horizon: positive(
                get(a, "time_horizon", &f("time_horizon"))?,
                &f("time_horizon"),
            )?,
            time_horizon_obst: positive(
                get(a, "time_horizon_obst", &f("time_horizon_obst"))?,
                &f("time_horizon_obst"),
            )?,
            neighbor_dist,
            max_neighbors,
            passive: false,
        });
    }
    let mut obstacles = Vec::new();
    if let Some(o) = doc.get("obstacles") {
        if !o.is_null() {
            let arr = o
                .as_array()
                .ok_or_else(|| err("obstacles", "expected an array of segments"))?;
            for (k, s) in arr.iter().enumerate() {
                let p = format!("obstacles[{k}]");
                let pts = s
                    .as_array()
                    .filter(|a| a.len() == 2)
                    .ok_or_else(|| err(&p, "expected [[x1, y1], [x2, y2]]"))?;
                obstacles.push([
                    vec2(&pts[0], &format!("{p}[0]"))?,
                    vec2(&pts[1], &format!("{p}[1]"))?,
                ]);
            }
        }
    }
    Ok(StepInput {
        time_step,
        neighbor_dist,
        max_neighbors,
        agents,
        obstacles,
    })
}

/// Runs one RVO2 step of the crowd.
pub fn run_step(input: &StepInput) -> StepOutput {
    let mut crowd = Crowd::new(input.time_step, input.agents.clone(), &input.obstacles);
    crowd.step();
    StepOutput {
        velocities: crowd.agents.iter().map(|a| a.velocity).collect(),
        positions: crowd.agents.iter().map(|a| a.position).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = r#"{"time_step": 0.25, "neighbor_dist": 15.0, "max_neighbors": 10,
        "agents": [{"position": [0, 0], "velocity": [0, 0], "pref_velocity": [1, 0],
                    "radius": 0.3, "max_speed": 1.5, "time_horizon": 2.0, "time_horizon_obst": 0.5}],
        "obstacles": [[[1, -1], [1, 1]]]}"#;

    #[test]
    fn parses_the_interface_example() {
        let s = parse_step_input(DOC).unwrap();
        assert_eq!(s.agents.len(), 1);
        assert_eq!(s.obstacles, vec![[[1.0, -1.0], [1.0, 1.0]]]);
        let out = run_step(&s);
        assert_eq!(out.velocities.len(), 1);
        // The wall 1 m ahead is within the obstacle range (0.5 * 1.5 + 0.3 = 1.05 m);
        // the agent keeps heading at it but slower than preferred.
        assert!(out.velocities[0][0] <= 1.0 && out.velocities[0][0] > 0.0);
    }

    #[test]
    fn errors_name_the_field() {
        let cases = [
            ("{", "document"),
            (
                r#"{"neighbor_dist": 1, "max_neighbors": 1, "agents": []}"#,
                "time_step",
            ),
            (
                r#"{"time_step": 0, "neighbor_dist": 1, "max_neighbors": 1, "agents": []}"#,
                "time_step",
            ),
            (
                r#"{"time_step": 1, "neighbor_dist": 1, "max_neighbors": -1, "agents": []}"#,
                "max_neighbors",
            ),
        ];
        for (doc, field) in cases {
            assert_eq!(parse_step_input(doc).unwrap_err().field, field, "{doc}");
        }
        let bad_radius = DOC.replace("\"radius\": 0.3", "\"radius\": -0.3");
        assert_eq!(
            parse_step_input(&bad_radius).unwrap_err().field,
            "agents[0].radius"
        );
        let missing = DOC.replace("\"time_horizon_obst\": 0.5", "\"x\": 1");
        assert_eq!(
            parse_step_input(&missing).unwrap_err().field,
            "agents[0].time_horizon_obst"
        );
        let huge = DOC.replace("\"max_speed\": 1.5", "\"max_speed\": 1e999");
        let e = parse_step_input(&huge).unwrap_err();
        assert!(e.field == "document" || e.field == "agents[0].max_speed");
        let bad_obst = DOC.replace("[[1, -1], [1, 1]]", "[[1, -1]]");
        assert_eq!(
            parse_step_input(&bad_obst).unwrap_err().field,
            "obstacles[0]"
        );
    }

    #[test]
    fn obstacles_are_optional() {
        let doc = DOC.replace(r#""obstacles": [[[1, -1], [1, 1]]]"#, r#""other": 0"#);
        let s = parse_step_input(&doc).unwrap();
        assert!(s.obstacles.is_empty());
        assert_eq!(run_step(&s).velocities[0], [1.0, 0.0]);
    }
}
