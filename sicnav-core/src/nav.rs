//! The planner-facing types shared by the simulator, the MPC runtime and the
//! robot interface: what a local planner observes and what it answers.
//!
//! Units: metres, seconds, radians; vectors are `[x, y]` in the world (map) frame.

/// A 2-D line segment `[[x1, y1], [x2, y2]]` (a static obstacle).
pub type Segment = [[f64; 2]; 2];

/// The robot's 7-state of the MPC model.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RobotState {
    /// Position x (m).
    pub x: f64,
    /// Position y (m).
    pub y: f64,
    /// Heading (rad).
    pub theta: f64,
    /// Longitudinal speed (m/s).
    pub v: f64,
    /// Angular rate (rad/s).
    pub omega: f64,
    /// Longitudinal acceleration (m/s^2).
    pub v_dot: f64,
    /// Angular acceleration (rad/s^2).
    pub omega_dot: f64,
}

impl RobotState {
    /// The state as the MPC's 7-vector `(x, y, theta, v, omega, v_dot, omega_dot)`.
    pub fn to_array(&self) -> [f64; 7] {
        [
            self.x,
            self.y,
            self.theta,
            self.v,
            self.omega,
            self.v_dot,
            self.omega_dot,
        ]
    }
    /// The world-frame velocity `v (cos theta, sin theta)`.
    pub fn velocity(&self) -> [f64; 2] {
        [self.v * self.theta.cos(), self.v * self.theta.sin()]
    }
}

/// One observed (tracked) human.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HumanObs {
    /// Stable track id.
    pub id: u64,
    /// Position (m).
    pub position: [f64; 2],
    /// Velocity (m/s).
    pub velocity: [f64; 2],
    /// Body radius (m).
    pub radius: f64,
}

/// Everything a local planner sees in one control cycle.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Observation {
    /// Time stamp (s).
    pub time: f64,
    /// Estimated robot state.
    pub robot: RobotState,
    /// Robot radius (m).
    pub robot_radius: f64,
    /// Tracked humans.
    pub humans: Vec<HumanObs>,
    /// Static obstacles as segments.
    pub segments: Vec<Segment>,
    /// Goal position.
    pub goal: [f64; 2],
    /// Optional global path to follow (straight to the goal when `None`).
    pub reference_path: Option<Vec<[f64; 2]>>,
}

/// A velocity command to the base.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command {
    /// Linear velocity (m/s).
    pub v: f64,
    /// Angular velocity (rad/s).
    pub omega: f64,
}

/// How a planning cycle ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PlanStatus {
    /// The solver converged to the requested tolerances.
    Converged,
    /// The iteration cap was reached; the best iterate was used.
    MaxIterations,
    /// The wall-clock deadline was reached; the best iterate was used.
    Deadline,
    /// The solver failed numerically.
    NumericalFailure,
    /// The command came from the fallback ladder (shifted plan or braking).
    Fallback,
}

impl PlanStatus {
    /// The status name of the `sicnav solve` document.
    pub fn as_str(&self) -> &'static str {
        match self {
            PlanStatus::Converged => "converged",
            PlanStatus::MaxIterations => "max_iterations",
            PlanStatus::Deadline => "deadline",
            PlanStatus::NumericalFailure => "numerical_failure",
            PlanStatus::Fallback => "fallback",
        }
    }
}

/// A planner's answer for one cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanOutput {
    /// The command to send now (always finite).
    pub command: Command,
    /// How the cycle ended.
    pub status: PlanStatus,
    /// Wall-clock time of the solve (s).
    pub solve_time_s: f64,
    /// Solver iterations (0 for planners without iterations).
    pub iterations: usize,
    /// Planned robot positions, index 0 = now (may be empty).
    pub robot_plan: Vec<[f64; 2]>,
    /// Predicted human positions by track id, index 0 = now (may be empty).
    pub human_predictions: Vec<(u64, Vec<[f64; 2]>)>,
}

/// A local planner: the SICNav MPC, the constant-velocity MPC, or a cheap
/// reference (ORCA robot, dynamic window).
pub trait Planner: Send {
    /// Short method name (`sicnav`, `cvmm`, `orca`, `dwa`).
    fn name(&self) -> &str;
    /// Forgets all state from earlier cycles (warm starts), for a new episode.
    fn reset(&mut self);
    /// One control cycle. Never panics; the command is always finite.
    fn plan(&mut self, obs: &Observation) -> PlanOutput;
}
