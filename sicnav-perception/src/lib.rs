//! Perception and state estimation for sicnav (Sec. II-B/II-C of the paper),
//! with no ROS dependency; the ROS node wires these modules to its topics.
//!
//! * [`detection`]: instance masks on the lidar images + the organised point
//!   cloud -> a 3-D centroid per detection (range-percentile filter).
//! * [`messages`]: the JSON message shapes and their validating parsers.
//! * [`kalman`] and [`tracker`]: the aUToTrack-style multi-human tracker
//!   (constant-acceleration Kalman filter per track, greedy gated association,
//!   tentative/confirmed life cycle, delay compensation).
//! * [`robot_ekf`]: the robot state EKF (SLAM pose + wheel odometry -> the MPC's
//!   7-state) with Mahalanobis gating of pose jumps.
//! * [`rewind`]: out-of-order messages handled by rewind and replay.
//! * [`synthetic`]: ground-truth crowds (the simulator's ORCA humans, scripted
//!   walkers), a noisy detector model and the tracking
//!   benchmark (`sicnav eval-tracking`), plus the API the simulator calls to put
//!   the tracker in its loop.
#![warn(missing_docs)]

pub mod detection;
pub mod imm;
pub mod kalman;
pub mod messages;
pub mod rewind;
pub mod robot_ekf;
pub mod stats;
pub mod synthetic;
pub mod tracker;

pub use detection::{
    extract_centroid, Detection3D, DetectionError, ExtractionConfig, Mask, OrganizedCloud,
};
pub use messages::{Detection2D, DetectionFrame, MaskFrame, MessageError};
pub use robot_ekf::{EkfConfig, RobotEkf};
pub use tracker::{TrackEstimate, Tracker, TrackerConfig};
