//! Out-of-sequence measurement handling by rewind and replay.
//!
//! Sensor messages carry the time they were *measured* (their stamp), and they
//! arrive late and sometimes out of order (a SLAM pose computed from a scan is
//! older than the last wheel-odometry message; a detection frame from a slow
//! network pass arrives after the next one). A filter that can only move forward
//! in time would have to drop such messages.
//!
//! [`Rewind`] keeps the messages of the last `window` seconds of stamps
//! together with a snapshot of the filter state after each one. A message
//! whose stamp is older than the newest one but inside the window is inserted in
//! stamp order: the state is restored from the snapshot just before it and the
//! later messages are replayed. The result is exactly the state the filter would
//! have had if every message had arrived in stamp order. A message older than
//! the window is refused with [`RewindError::TooOld`] (the caller logs it).
//!
//! Messages with equal stamps are kept in arrival order (stable insertion), so
//! the outcome is deterministic.
//!
//! Cost: a late message replays at most the messages of one window; every
//! message stores one state snapshot (`S: Clone`).

use std::collections::VecDeque;

/// Why a message was not applied.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum RewindError {
    /// The stamp is not a finite number.
    #[error("timestamp {0} is not finite")]
    NonFiniteStamp(f64),
    /// The stamp is older than the replay window allows.
    #[error("timestamp {stamp:.3} s is older than the replay window (oldest kept {oldest:.3} s)")]
    TooOld {
        /// The message stamp (s).
        stamp: f64,
        /// The oldest stamp that can still be inserted (s).
        oldest: f64,
    },
}

/// How a message was applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Applied {
    /// It was the newest message: applied directly.
    InOrder,
    /// It was late: the state was rewound and this many later messages replayed.
    Replayed(usize),
}

/// A filter state with a replay log of its recent messages (see the module docs).
#[derive(Clone, Debug)]
pub struct Rewind<S: Clone, M: Clone> {
    window: f64,
    /// State before the first logged message.
    base: S,
    /// Stamp of the newest message dropped from the log (a floor for inserts).
    floor: f64,
    log: VecDeque<(f64, M)>,
    /// `snapshots[i]` is the state after applying `log[0..=i]`.
    snapshots: VecDeque<S>,
}

impl<S: Clone, M: Clone> Rewind<S, M> {
    /// A replay buffer around `initial`, keeping `window` seconds of messages
    /// (a negative or non-finite window is treated as zero: no reordering).
    pub fn new(initial: S, window: f64) -> Self {
        let window = if window.is_finite() && window > 0.0 {
            window
        } else {
            0.0
        };
        Self {
            window,
            base: initial,
            floor: f64::NEG_INFINITY,
            log: VecDeque::new(),
            snapshots: VecDeque::new(),
        }
    }

    /// The current state (all accepted messages applied in stamp order).
    pub fn state(&self) -> &S {
        self.snapshots.back().unwrap_or(&self.base)
    }

    /// Mutable access to the current state, for changes that are not
    /// messages (e.g. a configuration change). Such a change is lost if a
    /// later rewind restores an older snapshot, so use it sparingly.
    pub fn state_mut(&mut self) -> &mut S {
        match self.snapshots.back_mut() {
            Some(s) => s,
            None => &mut self.base,
        }
    }

    /// Stamp of the newest applied message, if any.
    pub fn newest_stamp(&self) -> Option<f64> {
        self.log.back().map(|(t, _)| *t)
    }

    /// Number of messages in the replay log.
    pub fn len(&self) -> usize {
        self.log.len()
    }

    /// Whether the replay log is empty.
    pub fn is_empty(&self) -> bool {
        self.log.is_empty()
    }

    /// Inserts a message measured at `stamp` and applies it (and replays the
    /// later ones if it is late). `apply(state, stamp, msg)` advances a state by
    /// one message; it must be deterministic.
    pub fn insert<F>(&mut self, stamp: f64, msg: M, mut apply: F) -> Result<Applied, RewindError>
    where
        F: FnMut(&mut S, f64, &M),
    {
        if !stamp.is_finite() {
            return Err(RewindError::NonFiniteStamp(stamp));
        }
        let newest = self.newest_stamp().unwrap_or(f64::NEG_INFINITY);
        let result = if stamp >= newest {
            let mut s = self.state().clone();
            apply(&mut s, stamp, &msg);
            self.log.push_back((stamp, msg));
            self.snapshots.push_back(s);
            Applied::InOrder
        } else {
            let oldest_allowed = self.floor.max(newest - self.window);
            if stamp < oldest_allowed {
                return Err(RewindError::TooOld {
                    stamp,
                    oldest: oldest_allowed,
                });
            }
            // First index whose stamp is strictly greater: stable insertion.
            let idx = self.log.partition_point(|(t, _)| *t <= stamp);
            self.log.insert(idx, (stamp, msg));
            self.snapshots.truncate(idx);
            let mut s = self.state().clone();
            for (t, m) in self.log.iter().skip(idx) {
                apply(&mut s, *t, m);
                self.snapshots.push_back(s.clone());
            }
            Applied::Replayed(self.log.len() - idx - 1)
        };
        self.trim();
        Ok(result)
    }

    /// Drops log entries older than the window (their snapshot becomes the base).
    fn trim(&mut self) {
        let Some(newest) = self.newest_stamp() else {
            return;
        };
        while self.log.len() > 1 {
            let (t0, _) = self.log[0];
            if t0 >= newest - self.window {
                break;
            }
            self.log.pop_front();
            if let Some(s) = self.snapshots.pop_front() {
                self.base = s;
            }
            self.floor = t0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A state that records the order of applied messages.
    fn push(s: &mut Vec<(f64, u32)>, t: f64, m: &u32) {
        s.push((t, *m));
    }

    #[test]
    fn late_message_is_replayed_in_stamp_order() {
        let mut r: Rewind<Vec<(f64, u32)>, u32> = Rewind::new(Vec::new(), 1.0);
        assert_eq!(r.insert(0.0, 0, push), Ok(Applied::InOrder));
        assert_eq!(r.insert(0.2, 2, push), Ok(Applied::InOrder));
        assert_eq!(r.insert(0.1, 1, push), Ok(Applied::Replayed(1)));
        assert_eq!(r.state(), &vec![(0.0, 0), (0.1, 1), (0.2, 2)]);
    }

    #[test]
    fn too_old_is_refused_and_state_kept() {
        let mut r: Rewind<Vec<(f64, u32)>, u32> = Rewind::new(Vec::new(), 0.5);
        for k in 0..20 {
            r.insert(k as f64 * 0.1, k, push).unwrap();
        }
        let before = r.state().clone();
        let e = r.insert(0.3, 99, push).unwrap_err();
        assert!(matches!(e, RewindError::TooOld { .. }), "{e:?}");
        assert_eq!(r.state(), &before);
        assert!(r.insert(f64::NAN, 1, push).is_err());
        assert!(r.len() <= 7);
    }

    proptest! {
        /// Whatever the arrival order, messages inside the window end up applied
        /// in stamp order (the same state as a sorted arrival).
        #[test]
        fn any_arrival_order_equals_sorted(perm in Just((0u32..12).collect::<Vec<_>>()).prop_shuffle()) {
            let mut r: Rewind<Vec<(f64, u32)>, u32> = Rewind::new(Vec::new(), 10.0);
            for &k in &perm {
                r.insert(k as f64 * 0.1, k, push).unwrap();
            }
            let got: Vec<u32> = r.state().iter().map(|x| x.1).collect();
            prop_assert_eq!(got, (0u32..12).collect::<Vec<_>>());
        }
    }
}
