//! Loading and saving grids in the ROS `map_server` format: a YAML file
//! naming a PGM image.
//!
//! YAML keys: `image` (path, relative to the YAML file), `resolution` (m per
//! pixel), `origin` (`[x, y, yaw]` of the lower-left pixel; `yaw` must be 0),
//! `negate` (0/1), `occupied_thresh`, `free_thresh`, optional `mode`
//! (`trinary`, the default, `scale` or `raw`).
//!
//! Pixel semantics follow `map_server`: with colour `c` in `0..=255`,
//! `p = (255 - c) / 255` (or `c / 255` with `negate`); `trinary`/`scale`:
//! `p > occupied_thresh` is occupied, `p < free_thresh` free, anything else
//! unknown; `raw`: the value is the occupancy in percent (`>= 100 *
//! occupied_thresh` occupied, `<= 100 * free_thresh` free, 255 or other values unknown).
//! The image's first row is the top of the map (largest y).
//! Saving writes a binary PGM (P5) with occupied = 0, free = 254,
//! unknown = 205 and a YAML with `negate: 0`, thresholds 0.65 / 0.196, as
//! `map_saver` does.

use crate::grid::{CellState, GridInfo, LogOddsParams, OccupancyGrid};
use crate::MappingError;
use std::path::{Path, PathBuf};
use yaml_rust2::{Yaml, YamlLoader};

/// How pixels map to occupancy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapMode {
    /// Occupied / free / unknown by thresholds.
    Trinary,
    /// As trinary for loading into a three-valued grid.
    Scale,
    /// Pixel values are occupancy percentages.
    Raw,
}

/// The parsed YAML of a map.
#[derive(Clone, Debug, PartialEq)]
pub struct MapMetadata {
    /// Image path as resolved against the YAML's folder.
    pub image: PathBuf,
    /// Metres per pixel.
    pub resolution: f64,
    /// `[x, y, yaw]` of the lower-left pixel.
    pub origin: [f64; 3],
    /// Inverts the colour scale.
    pub negate: bool,
    /// Occupied above this probability.
    pub occupied_thresh: f64,
    /// Free below this probability.
    pub free_thresh: f64,
    /// Pixel interpretation.
    pub mode: MapMode,
}

fn yerr(path: &Path, msg: impl Into<String>) -> MappingError {
    MappingError::MapYaml {
        path: path.display().to_string(),
        message: msg.into(),
    }
}

fn as_f64(y: &Yaml) -> Option<f64> {
    match y {
        Yaml::Real(_) => y.as_f64(),
        Yaml::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Parses map YAML text; `path` names the file in errors and anchors the image path.
///
/// # Errors
/// [`MappingError::MapYaml`] naming the missing or invalid key.
pub fn parse_map_yaml(text: &str, path: &Path) -> Result<MapMetadata, MappingError> {
    let docs =
        YamlLoader::load_from_str(text).map_err(|e| yerr(path, format!("not valid YAML: {e}")))?;
    let doc = docs.first().ok_or_else(|| yerr(path, "empty document"))?;
    if doc.as_hash().is_none() {
        return Err(yerr(
            path,
            "expected a mapping of keys (image, resolution, origin, ...)",
        ));
    }
    let get = |k: &str| -> Result<&Yaml, MappingError> {
        let v = &doc[k];
        if v.is_badvalue() || v.is_null() {
            Err(yerr(path, format!("missing key `{k}`")))
        } else {
            Ok(v)
        }
    };
    let num = |k: &str| -> Result<f64, MappingError> {
        let v = get(k)?;
        let x =
            as_f64(v).ok_or_else(|| yerr(path, format!("`{k}` must be a number, got {v:?}")))?;
        if !x.is_finite() {
            return Err(yerr(path, format!("`{k}` must be finite")));
        }
        Ok(x)
    };
    let image = get("image")?
        .as_str()
        .ok_or_else(|| yerr(path, "`image` must be a string (a file name)"))?;
    let resolution = num("resolution")?;
    if resolution <= 0.0 {
        return Err(yerr(
            path,
            format!("`resolution` must be positive, got {resolution}"),
        ));
    }
    let origin_v = get("origin")?
        .as_vec()
        .ok_or_else(|| yerr(path, "`origin` must be a list [x, y, yaw]"))?;
    if origin_v.len() != 3 {
        return Err(yerr(
            path,
            format!(
                "`origin` must have 3 numbers [x, y, yaw], got {}",
                origin_v.len()
            ),
        ));
    }
    let mut origin = [0.0; 3];
    for (o, v) in origin.iter_mut().zip(origin_v) {
        *o = as_f64(v).filter(|x| x.is_finite()).ok_or_else(|| {
            yerr(
                path,
                format!("`origin` entries must be finite numbers, got {v:?}"),
            )
        })?;
    }
    if origin[2].abs() > 1e-9 {
        return Err(yerr(
            path,
            format!(
                "`origin` yaw {} is not supported (rotated maps); use 0",
                origin[2]
            ),
        ));
    }
    let negate = match get("negate")? {
        Yaml::Integer(0) | Yaml::Boolean(false) => false,
        Yaml::Integer(1) | Yaml::Boolean(true) => true,
        v => return Err(yerr(path, format!("`negate` must be 0 or 1, got {v:?}"))),
    };
    let occupied_thresh = num("occupied_thresh")?;
    let free_thresh = num("free_thresh")?;
    if !(0.0..=1.0).contains(&occupied_thresh) || !(0.0..=1.0).contains(&free_thresh) {
        return Err(yerr(
            path,
            "`occupied_thresh` and `free_thresh` must lie in [0, 1]",
        ));
    }
    if free_thresh >= occupied_thresh {
        return Err(yerr(
            path,
            format!(
                "`free_thresh` ({free_thresh}) must be below `occupied_thresh` ({occupied_thresh})"
            ),
        ));
    }
    let mode = match &doc["mode"] {
        Yaml::BadValue | Yaml::Null => MapMode::Trinary,
        Yaml::String(s) if s == "trinary" => MapMode::Trinary,
        Yaml::String(s) if s == "scale" => MapMode::Scale,
        Yaml::String(s) if s == "raw" => MapMode::Raw,
        v => {
            return Err(yerr(
                path,
                format!("`mode` must be trinary, scale or raw, got {v:?}"),
            ))
        }
    };
    let base = path.parent().unwrap_or(Path::new("."));
    Ok(MapMetadata {
        image: base.join(image),
        resolution,
        origin,
        negate,
        occupied_thresh,
        free_thresh,
        mode,
    })
}

/// A greyscale image (row 0 at the top).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GrayImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Row-major pixels scaled to 0..=255.
    pub pixels: Vec<u8>,
}

/// Parses a PGM image (binary P5 or ASCII P2, maxval up to 65535).
///
/// # Errors
/// [`MappingError::Image`] describing the defect.
pub fn parse_pgm(bytes: &[u8], name: &str) -> Result<GrayImage, MappingError> {
    let err = |m: &str| MappingError::Image {
        path: name.to_string(),
        message: m.to_string(),
    };
    let mut pos = 0usize;
    let mut token = || -> Option<String> {
        loop {
            while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
                pos += 1;
            }
            if pos < bytes.len() && bytes[pos] == b'#' {
                while pos < bytes.len() && bytes[pos] != b'\n' {
                    pos += 1;
                }
                continue;
            }
            break;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        (pos > start).then(|| String::from_utf8_lossy(&bytes[start..pos]).into_owned())
    };
    let magic = token().ok_or_else(|| err("empty file"))?;
    let binary = match magic.as_str() {
        "P5" => true,
        "P2" => false,
        _ => return Err(err("not a PGM image (expected P5 or P2 magic)")),
    };
    let mut header_num = |what: &str| -> Result<usize, MappingError> {
        token()
            .and_then(|t| t.parse::<usize>().ok())
            .ok_or_else(|| err(&format!("bad or missing {what} in the header")))
    };
    let width = header_num("width")?;
    let height = header_num("height")?;
    let maxval = header_num("maxval")?;
    if width == 0 || height == 0 || maxval == 0 || maxval > 65535 {
        return Err(err("invalid size or maxval"));
    }
    let n = width
        .checked_mul(height)
        .filter(|n| *n <= 1 << 28)
        .ok_or_else(|| err("image too large"))?;
    let scale = |v: usize| ((v.min(maxval) * 255 + maxval / 2) / maxval) as u8;
    let mut pixels = Vec::with_capacity(n);
    if binary {
        let data_start = pos + 1; // exactly one whitespace after maxval
        let bpp = if maxval < 256 { 1 } else { 2 };
        let need = n * bpp;
        if bytes.len() < data_start + need {
            return Err(err(&format!(
                "truncated pixel data: {} bytes for {width} x {height}",
                bytes.len().saturating_sub(data_start)
            )));
        }
        let data = &bytes[data_start..data_start + need];
        if bpp == 1 {
            pixels.extend(data.iter().map(|&b| scale(b as usize)));
        } else {
            pixels.extend(
                data.chunks(2)
                    .map(|c| scale(((c[0] as usize) << 8) | c[1] as usize)),
            );
        }
    } else {
        for _ in 0..n {
            let v = token()
                .and_then(|t| t.parse::<usize>().ok())
                .ok_or_else(|| err("truncated or non-numeric ASCII pixel data"))?;
            pixels.push(scale(v));
        }
    }
    Ok(GrayImage {
        width,
        height,
        pixels,
    })
}

/// Converts an image and its metadata into a three-valued grid.
///
/// # Errors
/// Invalid geometry.
pub fn grid_from_image(img: &GrayImage, meta: &MapMetadata) -> Result<OccupancyGrid, MappingError> {
    let info = GridInfo::new(
        img.width,
        img.height,
        meta.resolution,
        [meta.origin[0], meta.origin[1]],
    )?;
    let mut states = vec![CellState::Unknown; info.len()];
    for row in 0..img.height {
        let j = img.height - 1 - row;
        for i in 0..img.width {
            let c = img.pixels[row * img.width + i];
            let s = match meta.mode {
                MapMode::Raw => {
                    let v = c as f64;
                    if c == 255 {
                        CellState::Unknown
                    } else if v >= 100.0 * meta.occupied_thresh {
                        CellState::Occupied
                    } else if v <= 100.0 * meta.free_thresh {
                        CellState::Free
                    } else {
                        CellState::Unknown
                    }
                }
                MapMode::Trinary | MapMode::Scale => {
                    let p = if meta.negate {
                        c as f64 / 255.0
                    } else {
                        (255.0 - c as f64) / 255.0
                    };
                    if p > meta.occupied_thresh {
                        CellState::Occupied
                    } else if p < meta.free_thresh {
                        CellState::Free
                    } else {
                        CellState::Unknown
                    }
                }
            };
            states[info.index(i, j)] = s;
        }
    }
    OccupancyGrid::from_states(info, LogOddsParams::default(), &states)
}

/// Loads a `map_server` map (YAML + PGM).
///
/// # Errors
/// Unreadable files, a wrong YAML ([`MappingError::MapYaml`]) or a bad image.
pub fn load_map(yaml_path: &Path) -> Result<OccupancyGrid, MappingError> {
    let text = std::fs::read_to_string(yaml_path).map_err(|e| MappingError::Io {
        path: yaml_path.display().to_string(),
        message: e.to_string(),
    })?;
    let meta = parse_map_yaml(&text, yaml_path)?;
    let ext = meta
        .image
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if ext != "pgm" {
        return Err(MappingError::Image {
            path: meta.image.display().to_string(),
            message: "only PGM images are supported (convert with e.g. `convert map.png map.pgm`)"
                .into(),
        });
    }
    let bytes = std::fs::read(&meta.image).map_err(|e| MappingError::Io {
        path: meta.image.display().to_string(),
        message: e.to_string(),
    })?;
    let img = parse_pgm(&bytes, &meta.image.display().to_string())?;
    grid_from_image(&img, &meta)
}

/// Saves a grid as `<stem>.yaml` + `<stem>.pgm` (the path given is the YAML's).
///
/// # Errors
/// I/O failures.
pub fn save_map(grid: &OccupancyGrid, yaml_path: &Path) -> Result<(), MappingError> {
    let info = grid.info();
    let pgm_path = yaml_path.with_extension("pgm");
    let mut bytes = format!(
        "P5\n# CREATOR: sicnav-mapping {:.3} m/pix\n{} {}\n255\n",
        info.resolution, info.width, info.height
    )
    .into_bytes();
    for row in 0..info.height {
        let j = info.height - 1 - row;
        for i in 0..info.width {
            bytes.push(match grid.state(i, j) {
                CellState::Occupied => 0,
                CellState::Free => 254,
                CellState::Unknown => 205,
            });
        }
    }
    let io = |p: &Path, e: std::io::Error| MappingError::Io {
        path: p.display().to_string(),
        message: e.to_string(),
    };
    std::fs::write(&pgm_path, bytes).map_err(|e| io(&pgm_path, e))?;
    let image_name = pgm_path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("map.pgm");
    let yaml = format!(
        "image: {image_name}\nresolution: {}\norigin: [{}, {}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n",
        info.resolution, info.origin[0], info.origin[1]
    );
    std::fs::write(yaml_path, yaml).map_err(|e| io(yaml_path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "image: m.pgm\nresolution: 0.05\norigin: [-1.0, -2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

    #[test]
    fn parses_good_yaml() {
        let m = parse_map_yaml(GOOD, Path::new("/tmp/x/map.yaml")).unwrap();
        assert_eq!(m.image, PathBuf::from("/tmp/x/m.pgm"));
        assert_eq!(m.origin, [-1.0, -2.0, 0.0]);
        assert_eq!(m.mode, MapMode::Trinary);
        assert!(!m.negate);
    }

    #[test]
    fn wrong_yaml_names_the_key() {
        let cases = [
            (GOOD.replace("resolution: 0.05\n", ""), "resolution"),
            (GOOD.replace("0.05", "-0.05"), "resolution"),
            (GOOD.replace("[-1.0, -2.0, 0.0]", "[1.0, 2.0]"), "origin"),
            (GOOD.replace("[-1.0, -2.0, 0.0]", "[1.0, 2.0, 0.5]"), "yaw"),
            (GOOD.replace("negate: 0", "negate: 3"), "negate"),
            (
                GOOD.replace("free_thresh: 0.196", "free_thresh: 0.9"),
                "free_thresh",
            ),
            (GOOD.replace("image: m.pgm", "image: [1]"), "image"),
            (format!("{GOOD}mode: fancy\n"), "mode"),
            ("just a string".to_string(), "mapping"),
            ("image: [unclosed".to_string(), "YAML"),
        ];
        for (text, key) in cases {
            let e = parse_map_yaml(&text, Path::new("map.yaml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(key), "error `{e}` should mention `{key}`");
            assert!(e.contains("map.yaml"), "error `{e}` should name the file");
        }
    }

    #[test]
    fn pgm_round_trip_and_orientation() {
        let dir = std::env::temp_dir().join(format!("sicnav_mapio_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let info = GridInfo::new(7, 4, 0.1, [1.0, 2.0]).unwrap();
        let mut g = OccupancyGrid::new(info, LogOddsParams::default()).unwrap();
        g.set_state(0, 0, CellState::Occupied); // bottom-left
        g.set_state(6, 3, CellState::Free); // top-right
        g.set_state(3, 1, CellState::Occupied);
        let y = dir.join("m.yaml");
        save_map(&g, &y).unwrap();
        let bytes = std::fs::read(dir.join("m.pgm")).unwrap();
        let img = parse_pgm(&bytes, "m.pgm").unwrap();
        // Bottom-left cell is the first pixel of the last row.
        assert_eq!(img.pixels[3 * 7], 0);
        assert_eq!(img.pixels[6], 254);
        let h = load_map(&y).unwrap();
        assert_eq!(h.info(), g.info());
        assert_eq!(h.states(), g.states());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn ascii_pgm_and_negate() {
        let img = parse_pgm(b"P2\n# c\n2 1\n15\n0 15\n", "a.pgm").unwrap();
        assert_eq!(img.pixels, vec![0, 255]);
        let mut meta = parse_map_yaml(GOOD, Path::new("m.yaml")).unwrap();
        let g = grid_from_image(&img, &meta).unwrap();
        assert_eq!(g.state(0, 0), CellState::Occupied);
        assert_eq!(g.state(1, 0), CellState::Free);
        meta.negate = true;
        let g = grid_from_image(&img, &meta).unwrap();
        assert_eq!(g.state(0, 0), CellState::Free);
    }

    #[test]
    fn bad_pgm_is_an_error() {
        assert!(parse_pgm(b"P6\n1 1\n255\n\0\0\0", "x").is_err());
        assert!(parse_pgm(b"P5\n4 4\n255\n\0\0", "x").is_err());
        assert!(parse_pgm(b"", "x").is_err());
    }
}
