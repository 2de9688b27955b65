//! One module per subcommand; each owns its arguments and its `run`.
pub mod bench_solve;
pub mod corridor;
pub mod eval_tracking;
pub mod orca_step;
pub mod plan;
pub mod plot;
pub mod reference;
pub mod solve;
pub mod verify;

/// Overrides of a model's solver settings (`--neighbour-pieces`,
/// `--cold-live-iter` of `verify` and `bench-solve`).
#[derive(Clone, Copy, Debug, Default)]
pub struct SolverOverrides {
    /// `solver.neighbour_pieces`.
    pub neighbour_pieces: Option<usize>,
    /// `solver.cold_live_iter`.
    pub cold_live_iter: Option<usize>,
}

impl SolverOverrides {
    /// Applies them to `mpc`'s settings.
    pub fn apply(&self, mpc: &mut sicnav_runtime::mpc::Mpc) {
        let s = &mut mpc.config_mut().solver;
        if let Some(k) = self.neighbour_pieces {
            s.neighbour_pieces = k;
        }
        if let Some(k) = self.cold_live_iter {
            s.cold_live_iter = k;
        }
    }
}

/// A `--deadline` value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Deadline {
    /// No deadline.
    Off,
    /// This many seconds (per control cycle, or per solve).
    Seconds(f64),
}

impl Deadline {
    /// The deadline (`None`: off).
    pub fn duration(self) -> Option<std::time::Duration> {
        match self {
            Deadline::Off => None,
            Deadline::Seconds(s) => Some(std::time::Duration::from_secs_f64(s)),
        }
    }
}

/// Parses a `--deadline` value: `off` or seconds in (0, 3600].
pub fn parse_deadline(v: &str) -> Result<Deadline, String> {
    if v.trim() == "off" {
        return Ok(Deadline::Off);
    }
    match v.trim().parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 && s <= 3600.0 => Ok(Deadline::Seconds(s)),
        _ => Err(format!("expected `off` or seconds in (0, 3600], got `{v}`")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deadline_values() {
        assert_eq!(parse_deadline("off"), Ok(Deadline::Off));
        assert_eq!(parse_deadline("0.05"), Ok(Deadline::Seconds(0.05)));
        for bad in ["0", "-1", "nan", "inf", "1e9", "soon", ""] {
            assert!(parse_deadline(bad).is_err(), "{bad}");
        }
        assert_eq!(Deadline::Off.duration(), None);
        assert_eq!(
            Deadline::Seconds(0.25).duration(),
            Some(std::time::Duration::from_millis(250))
        );
    }
}
