//! PNG pictures of a map with a path and obstacle segments (plotters'
//! bitmap backend, no fonts): free cells white, unknown grey, occupied black,
//! the inflation margin light blue, segments red, the path blue (reversing
//! stretches orange), start green, goal magenta.

use crate::grid::{CellState, OccupancyGrid};
use crate::inflate::InflatedGrid;
use crate::{MappingError, Segment};
use plotters::prelude::*;
use std::path::Path;

/// Picture contents.
pub struct Picture<'a> {
    /// The map.
    pub grid: &'a OccupancyGrid,
    /// Its inflation (drawn as a margin), optional.
    pub inflated: Option<&'a InflatedGrid>,
    /// Path poses `[x, y, theta]`.
    pub path: &'a [[f64; 3]],
    /// Reverse flags of the path (may be empty).
    pub reverse: &'a [bool],
    /// Obstacle segments.
    pub segments: &'a [Segment],
    /// Start and goal poses.
    pub start_goal: Option<([f64; 3], [f64; 3])>,
}

/// Renders to a PNG file; the longer side is at most `max_px` pixels (and at
/// least one pixel per cell when the map is smaller).
///
/// # Errors
/// [`MappingError::Io`] when drawing or writing fails.
pub fn render_png(pic: &Picture<'_>, file: &Path, max_px: u32) -> Result<(), MappingError> {
    let info = *pic.grid.info();
    let longest = info.width.max(info.height) as f64;
    let scale = (max_px as f64 / longest).clamp(0.05, 8.0);
    let (w, h) = (
        ((info.width as f64 * scale).ceil() as u32).max(1),
        ((info.height as f64 * scale).ceil() as u32).max(1),
    );
    let io = |e: String| MappingError::Io {
        path: file.display().to_string(),
        message: e,
    };
    let root = BitMapBackend::new(file, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| io(e.to_string()))?;
    let states = pic.grid.states();
    let blocked = pic.inflated.map(|g| g.blocked_mask());
    for py in 0..h {
        // Row 0 of the image is the top of the map.
        let j = (((h - 1 - py) as f64 + 0.5) / scale) as usize;
        for px in 0..w {
            let i = ((px as f64 + 0.5) / scale) as usize;
            if i >= info.width || j >= info.height {
                continue;
            }
            let k = info.index(i, j);
            let c = match states[k] {
                CellState::Occupied => RGBColor(0, 0, 0),
                CellState::Unknown => RGBColor(160, 160, 160),
                CellState::Free if blocked.is_some_and(|b| b[k]) => RGBColor(190, 215, 245),
                CellState::Free => continue,
            };
            root.draw_pixel((px as i32, py as i32), &c)
                .map_err(|e| io(e.to_string()))?;
        }
    }
    let to_px = |p: [f64; 2]| {
        (
            ((p[0] - info.origin[0]) / info.resolution * scale) as i32,
            h as i32 - 1 - ((p[1] - info.origin[1]) / info.resolution * scale) as i32,
        )
    };
    let lw = (w.max(h) / 400).max(1);
    for s in pic.segments {
        root.draw(&PathElement::new(
            vec![to_px(s[0]), to_px(s[1])],
            RED.stroke_width(lw + 1),
        ))
        .map_err(|e| io(e.to_string()))?;
    }
    for (k, win) in pic.path.windows(2).enumerate() {
        let rev = pic.reverse.get(k).copied().unwrap_or(false);
        let col = if rev { RGBColor(255, 140, 0) } else { BLUE };
        root.draw(&PathElement::new(
            vec![to_px([win[0][0], win[0][1]]), to_px([win[1][0], win[1][1]])],
            col.stroke_width(lw + 1),
        ))
        .map_err(|e| io(e.to_string()))?;
    }
    if let Some((s, g)) = pic.start_goal {
        let r = (4 * lw) as i32;
        for (q, col) in [(s, GREEN), (g, MAGENTA)] {
            let c = to_px([q[0], q[1]]);
            root.draw(&Circle::new(c, r, col.filled()))
                .map_err(|e| io(e.to_string()))?;
            let tip = (
                c.0 + (2.5 * r as f64 * q[2].cos()) as i32,
                c.1 - (2.5 * r as f64 * q[2].sin()) as i32,
            );
            root.draw(&PathElement::new(vec![c, tip], col.stroke_width(lw + 1)))
                .map_err(|e| io(e.to_string()))?;
        }
    }
    root.present().map_err(|e| io(e.to_string()))?;
    Ok(())
}
