//! Exports of an evidential grid in the formats ROS tools read: nav_msgs/OccupancyGrid
//! values and the map_server PGM + YAML pair (and its reader, for round-trip checks).

use std::io::Write as _;
use std::path::Path;

use crate::error::FusionError;
use crate::grid::GridGeometry;
use crate::mass::{CellState, Mass};

/// nav_msgs/OccupancyGrid value of a mass: −1 when UNK, else 100 · m(O) / (m(O) + m(F))
/// rounded, kept on its state's side of [`state_of_value`]'s threshold: an OCC cell is at
/// least 51 (m(O) just above m(F) would round to 50, which reads as EMP). An EMP cell needs
/// no clamp: m(F) > m(O) puts the ratio below 50, so it rounds to at most 50.
pub fn occupancy_value(m: &Mass) -> i8 {
    let ratio = || (100.0 * m.occupied / (m.occupied + m.free)).round() as i8;
    match m.state() {
        CellState::Unknown => -1,
        CellState::Occupied => ratio().max(OCCUPIED_MIN),
        CellState::Empty => ratio(),
    }
}

/// The smallest nav_msgs value [`state_of_value`] reads as occupied.
pub const OCCUPIED_MIN: i8 = 51;

/// State of a nav_msgs/OccupancyGrid value as exported by [`occupancy_value`].
pub fn state_of_value(v: i8) -> CellState {
    match v {
        v if v < 0 => CellState::Unknown,
        v if v >= OCCUPIED_MIN => CellState::Occupied,
        _ => CellState::Empty,
    }
}

/// Writes a map_server PGM + YAML pair from an occupancy grid (nav_msgs values).
pub fn write_map_server(
    stem: &Path,
    geometry: &GridGeometry,
    grid: &[i8],
) -> Result<(), FusionError> {
    let (w, h) = (geometry.width, geometry.height);
    let mut pgm = Vec::with_capacity(w * h + 32);
    let _ = write!(pgm, "P5\n{w} {h}\n255\n");
    for iy in (0..h).rev() {
        pgm.extend(
            grid[iy * w..(iy + 1) * w]
                .iter()
                .map(|&v| match state_of_value(v) {
                    CellState::Occupied => 0u8,
                    CellState::Empty => 254,
                    CellState::Unknown => 205,
                }),
        );
    }
    let name = stem
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "map".into());
    let yaml = format!(
        "image: {name}.pgm\nmode: trinary\nresolution: {}\norigin: [{}, {}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        geometry.resolution, geometry.origin_x, geometry.origin_y
    );
    dsgrid_io::temp::write_atomic(&stem.with_extension("pgm"), &pgm)?;
    Ok(dsgrid_io::temp::write_atomic(
        &stem.with_extension("yaml"),
        yaml.as_bytes(),
    )?)
}

/// Reads a map_server PGM + YAML pair back into cell states (row-major from the origin
/// cell), with the YAML's thresholds: p = (255 − pixel)/255, OCC if p > occupied_thresh,
/// EMP if p < free_thresh, else UNK.
pub fn read_map_server(stem: &Path) -> Result<(GridGeometry, Vec<CellState>), FusionError> {
    let bad = |what: String| FusionError::Map {
        path: stem.display().to_string(),
        message: what,
    };
    let yaml = dsgrid_io::read::input_text(&stem.with_extension("yaml"))?;
    let field = |key: &str| -> Result<&str, FusionError> {
        yaml.lines()
            .find_map(|l| l.strip_prefix(key).and_then(|r| r.strip_prefix(':')))
            .map(str::trim)
            .ok_or_else(|| bad(format!("YAML has no `{key}`")))
    };
    let num = |key: &str| -> Result<f64, FusionError> {
        field(key)?
            .parse()
            .map_err(|_| bad(format!("YAML `{key}` is not a number")))
    };
    let resolution = num("resolution")?;
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(bad(format!(
            "YAML `resolution`: expected a cell size > 0 m, found {}",
            dsgrid_io::num::readable(resolution)
        )));
    }
    let occ_t = num("occupied_thresh")?;
    let free_t = num("free_thresh")?;
    if !((0.0..=1.0).contains(&occ_t) && (0.0..=1.0).contains(&free_t)) {
        return Err(bad("YAML thresholds: expected values in [0, 1]".into()));
    }
    let origin: Vec<f64> = field("origin")?
        .trim_matches(|c| c == '[' || c == ']')
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad("YAML `origin` is not [x, y, yaw]".into()))?;
    if origin.len() != 3 {
        return Err(bad("YAML `origin` is not [x, y, yaw]".into()));
    }
    let bytes =
        dsgrid_io::read::input_bytes(&stem.with_extension("pgm")).map_err(FusionError::Read)?;
    let mut fields = Vec::new();
    let mut pos = 0;
    while fields.len() < 4 {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err(bad("PGM header ends early".into()));
        }
        fields.push(String::from_utf8_lossy(&bytes[start..pos]).into_owned());
    }
    pos += 1;
    if fields[0] != "P5" || fields[3] != "255" {
        return Err(bad("expected a binary 8-bit PGM (P5, maxval 255)".into()));
    }
    let w: usize = fields[1].parse().map_err(|_| bad("PGM width".into()))?;
    let h: usize = fields[2].parse().map_err(|_| bad("PGM height".into()))?;
    let data = w
        .checked_mul(h)
        .and_then(|n| bytes.get(pos..pos.checked_add(n)?))
        .ok_or_else(|| bad(format!("PGM holds fewer than {w} × {h} pixels")))?;
    let mut states = vec![CellState::Unknown; w * h];
    for iy in 0..h {
        let row = &data[(h - 1 - iy) * w..(h - iy) * w];
        for (ix, &px) in row.iter().enumerate() {
            let p = (255.0 - f64::from(px)) / 255.0;
            states[iy * w + ix] = if p > occ_t {
                CellState::Occupied
            } else if p < free_t {
                CellState::Empty
            } else {
                CellState::Unknown
            };
        }
    }
    let geometry = GridGeometry {
        origin_x: origin[0],
        origin_y: origin[1],
        resolution,
        width: w,
        height: h,
    };
    Ok((geometry, states))
}
