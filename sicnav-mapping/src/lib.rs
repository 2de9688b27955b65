//! sicnav mapping and planning: the runtime replacement of ROS `costmap_2d`,
//! `costmap_converter` and a hybrid A* global planner (paper Sec. II-D), with
//! no ROS dependency.
//!
//! - [`grid`]: log-odds occupancy grids updated by ray casting, a rolling local
//!   window, removal of tracked humans' points.
//! - [`inflate`]: exact Euclidean distance transform and inflation by the robot radius.
//! - [`mapio`]: ROS `map_server` maps (YAML + PGM), load and save.
//! - [`ground`]: per-sector ground-plane removal for 3-D point clouds.
//! - [`outline`]: square opening (thick parts), crack contours and ring simplification.
//! - [`segments`]: obstacles as line segments (clusters, polygons,
//!   Douglas-Peucker, corridor selection of `n_seg` segments).
//! - [`planner`]: hybrid A* with Dubins analytic expansion, smoothing, replanning.
//! - [`render`]: PNG pictures of a map, a path and segments (plotters, bitmap backend).
//! - [`testmaps`]: seeded synthetic maps (corridor, rooms with doors, plaza, maze).
#![warn(missing_docs)]
// `!(x > 0.0)` is used on purpose: it also rejects NaN parameters.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod grid;
pub mod ground;
pub mod inflate;
pub mod mapio;
pub mod outline;
pub mod planner;
pub mod render;
pub mod segments;
pub mod testmaps;

pub use grid::{CellState, GridInfo, LogOddsParams, OccupancyGrid, RollingWindow};
pub use inflate::InflatedGrid;

/// A 2-D line segment `[[x1, y1], [x2, y2]]` in the map frame (same layout as
/// `sicnav_core::nav::Segment`).
pub type Segment = [[f64; 2]; 2];

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
pub enum MappingError {
    /// A parameter outside its valid range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// A wrong map YAML.
    #[error("map YAML {path}: {message}")]
    MapYaml {
        /// The YAML file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A bad map image.
    #[error("map image {path}: {message}")]
    Image {
        /// The image file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        message: String,
    },
}
