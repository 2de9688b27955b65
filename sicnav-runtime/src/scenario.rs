//! The `sicnav solve` scenario document (interfaces.md), parsed and
//! validated into an [`Observation`]. Errors name the field.
use serde::Deserialize;
use sicnav_core::nav::{HumanObs, Observation, RobotState, Segment};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotDoc {
    position: [f64; 2],
    heading: f64,
    speed: f64,
    #[serde(default)]
    angular_rate: f64,
    #[serde(default)]
    accel: f64,
    #[serde(default)]
    angular_accel: f64,
    radius: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HumanDoc {
    id: u64,
    position: [f64; 2],
    velocity: [f64; 2],
    radius: f64,
}

#[derive(Deserialize)]
struct ScenarioDoc {
    robot: RobotDoc,
    goal: [f64; 2],
    #[serde(default)]
    reference_path: Option<Vec<[f64; 2]>>,
    #[serde(default)]
    humans: Vec<HumanDoc>,
    #[serde(default)]
    segments: Vec<Segment>,
}

/// A scenario error: the field and what is wrong (one line).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ScenarioError {
    /// Dotted field path (`humans[2].radius`), or `document`.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

fn err(field: impl Into<String>, message: impl Into<String>) -> ScenarioError {
    ScenarioError {
        field: field.into(),
        message: message.into(),
    }
}

fn finite(field: &str, v: &[f64]) -> Result<(), ScenarioError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(err(field, "must be finite"))
    }
}

/// Parses a scenario document.
pub fn parse_scenario(text: &str) -> Result<Observation, ScenarioError> {
    let doc: ScenarioDoc = serde_json::from_str(text).map_err(|e| {
        let msg = e.to_string();
        // serde_json names missing/unknown fields in its message
        let field = msg
            .split('`')
            .nth(1)
            .map(|s| s.to_string())
            .unwrap_or_else(|| "document".into());
        err(field, msg)
    })?;
    let r = &doc.robot;
    finite("robot.position", &r.position)?;
    finite("robot.heading", &[r.heading])?;
    finite("robot.speed", &[r.speed])?;
    finite("robot.angular_rate", &[r.angular_rate])?;
    finite("robot.accel", &[r.accel])?;
    finite("robot.angular_accel", &[r.angular_accel])?;
    finite("robot.radius", &[r.radius])?;
    if r.radius <= 0.0 {
        return Err(err(
            "robot.radius",
            format!("must be > 0 (got {})", r.radius),
        ));
    }
    finite("goal", &doc.goal)?;
    if let Some(p) = &doc.reference_path {
        for (i, q) in p.iter().enumerate() {
            finite(&format!("reference_path[{i}]"), q)?;
        }
    }
    let mut humans = Vec::with_capacity(doc.humans.len());
    for (i, h) in doc.humans.iter().enumerate() {
        finite(&format!("humans[{i}].position"), &h.position)?;
        finite(&format!("humans[{i}].velocity"), &h.velocity)?;
        finite(&format!("humans[{i}].radius"), &[h.radius])?;
        if h.radius <= 0.0 {
            return Err(err(
                format!("humans[{i}].radius"),
                format!("must be > 0 (got {})", h.radius),
            ));
        }
        humans.push(HumanObs {
            id: h.id,
            position: h.position,
            velocity: h.velocity,
            radius: h.radius,
        });
    }
    for (i, s) in doc.segments.iter().enumerate() {
        finite(
            &format!("segments[{i}]"),
            &[s[0][0], s[0][1], s[1][0], s[1][1]],
        )?;
    }
    Ok(Observation {
        time: 0.0,
        robot: RobotState {
            x: r.position[0],
            y: r.position[1],
            theta: r.heading,
            v: r.speed,
            omega: r.angular_rate,
            v_dot: r.accel,
            omega_dot: r.angular_accel,
        },
        robot_radius: r.radius,
        humans,
        segments: doc.segments,
        goal: doc.goal,
        reference_path: doc.reference_path,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = r#"{"robot": {"position": [0, 0], "heading": 1.57, "speed": 0.5, "angular_rate": 0.0,
        "accel": 0.0, "angular_accel": 0.0, "radius": 0.25}, "goal": [0, 6],
        "reference_path": [[0, 0], [0, 6]],
        "humans": [{"id": 7, "position": [0.2, 3], "velocity": [0, -1], "radius": 0.3}],
        "segments": [[[-0.875, -5], [-0.875, 5]], [[0.875, -5], [0.875, 5]]]}"#;

    #[test]
    fn parses_the_interfaces_example() {
        let o = parse_scenario(OK).unwrap();
        assert_eq!(o.humans[0].id, 7);
        assert_eq!(o.segments.len(), 2);
        assert_eq!(o.robot.theta, 1.57);
    }

    #[test]
    fn errors_name_the_field() {
        let e = parse_scenario(&OK.replace("\"radius\": 0.3", "\"radius\": -0.3")).unwrap_err();
        assert_eq!(e.field, "humans[0].radius");
        let e = parse_scenario(&OK.replace("\"goal\": [0, 6],", "")).unwrap_err();
        assert_eq!(e.field, "goal", "{e}");
        let e = parse_scenario("{not json").unwrap_err();
        assert!(!e.to_string().contains('\n'));
        let e = parse_scenario(&OK.replace("\"speed\": 0.5", "\"speed\": 1e999")).unwrap_err();
        assert!(
            e.to_string().contains("speed") || e.field == "document",
            "{e}"
        );
    }
}
