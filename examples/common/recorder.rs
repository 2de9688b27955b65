//! A planner wrapper shared by the diagnostic examples: every cycle goes
//! through `record`, which runs the wrapped MPC planner and returns the
//! command and what to keep of the cycle.
use sicnav_core::nav::{Observation, PlanOutput, Planner};
use sicnav_runtime::mpc::MpcPlanner;

/// One cycle: plan with the planner, return the output and the record.
pub type Record<E> = Box<dyn FnMut(&mut MpcPlanner, &Observation) -> (PlanOutput, E) + Send>;

/// The wrapped planner and the records of its cycles.
pub struct Recorder<E> {
    /// The planner.
    pub inner: MpcPlanner,
    /// One record per cycle.
    pub log: Vec<E>,
    /// Forget the records at every episode's start.
    per_episode: bool,
    record: Record<E>,
}

impl<E> Recorder<E> {
    /// Wraps `inner`; `per_episode`: the log holds the current episode only.
    pub fn new(inner: MpcPlanner, per_episode: bool, record: Record<E>) -> Self {
        Recorder {
            inner,
            log: Vec::new(),
            per_episode,
            record,
        }
    }
}

impl<E: Send> Planner for Recorder<E> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn reset(&mut self) {
        self.inner.reset();
        if self.per_episode {
            self.log.clear();
        }
    }
    fn plan(&mut self, obs: &Observation) -> PlanOutput {
        let (out, e) = (self.record)(&mut self.inner, obs);
        self.log.push(e);
        out
    }
}
