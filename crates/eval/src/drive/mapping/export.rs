//! A mapping run's per-frame outputs: the bag, the map files after the last frame, the
//! renderings and the animation.

use dsgrid_fusion::{CellState, GridGeometry};

use crate::output::OutDir;
use crate::render::{self, View};
use crate::{bridge, EvalError};

use super::maps::*;
use super::setup::*;

/// Writes the final maps into `out/maps/`: per algorithm `ALG.pgm` + `ALG.yaml` (ROS
/// map_server), `ALG_occupancy.npy` (int8, shape (height, width), row 0 the origin's row:
/// the nav_msgs/OccupancyGrid data), and for the DS grids `ALG_masses.npy` (float32,
/// shape (height, width, 2): m(O), m(F)); the resolution and origin are in the YAML.
pub fn export_maps(
    out: &OutDir,
    g: &GridGeometry,
    values: &[Vec<i8>; ALGORITHM_COUNT],
    ds: [&dsgrid_fusion::EvidentialGrid; 2],
) -> Result<(), EvalError> {
    let dir = out.path("maps");
    dsgrid_sim::export::create_dir(&dir)?;
    let npy = |name: String, bytes: Option<Vec<u8>>| -> Result<(), EvalError> {
        let path = dir.join(name);
        let bytes = bytes.expect("shape from the grid");
        Ok(dsgrid_io::temp::write_atomic(&path, &bytes)?)
    };
    for (algo, v) in ALGORITHMS.iter().zip(values) {
        dsgrid_fusion::map_server::write_map_server(&dir.join(algo), g, v)?;
        npy(
            format!("{algo}_occupancy.npy"),
            dsgrid_formats::npy::encode(&[g.height, g.width], v),
        )?;
    }
    for (algo, grid) in ALGORITHMS.iter().zip(ds) {
        let mut masses = vec![0.0f32; 2 * g.len()];
        for i in 0..g.len() {
            let m = grid.mass_at(i);
            masses[2 * i] = m.occupied as f32;
            masses[2 * i + 1] = m.free as f32;
        }
        npy(
            format!("{algo}_masses.npy"),
            dsgrid_formats::npy::encode(&[g.height, g.width, 2], &masses),
        )?;
    }
    Ok(())
}

/// Frame `k` of `n` into the bag (its maps when due), and the maps' files after the last.
pub(super) fn export_frame(
    setup: &MappingSetup,
    out: &OutDir,
    maps: &Maps,
    states: &[Vec<CellState>; ALGORITHM_COUNT],
    mut bag: Option<&mut crate::bag_sink::RunBag>,
    frame: &dsgrid_sim::Frame,
    (k, n): (usize, usize),
) -> Result<(), EvalError> {
    let g = maps.g;
    let last = k + 1 == n;
    let bag_maps = bag.as_deref_mut().is_some_and(|b| b.map_due(k, last));
    if bag_maps || (last && setup.export_maps) {
        let values = maps.values(states);
        if let Some(bag) = bag.as_deref_mut().filter(|_| bag_maps) {
            for (algo, v) in ALGORITHMS.iter().zip(&values) {
                bag.map(algo, frame.time, &g, v)?;
            }
            bag.cells(frame.time, maps.ds_mean.grid())?;
        }
        if last && setup.export_maps {
            export_maps(out, &g, &values, [maps.ds_mean.grid(), maps.ds_pp.grid()])?;
        }
    }
    if let Some(bag) = bag {
        bag.frame(frame)?;
    }
    Ok(())
}

/// The DS map rendered at the setup's render frames, and every `gif_every`-th frame into
/// the animation.
pub(super) fn render_frame(
    setup: &MappingSetup,
    out: &OutDir,
    maps: &Maps,
    clouds: &[bridge::WorldScan],
    frame: &dsgrid_sim::Frame,
    k: usize,
    gif: &mut Vec<render::Image>,
) -> Result<(), EvalError> {
    let ego = frame.ego_true.translation.vector;
    let all_points: Vec<_> = clouds.iter().flat_map(|c| c.0.iter().copied()).collect();
    if setup.render_frames.contains(&k) {
        let view = View {
            center_x: f64::from(ego.x) + 10.0,
            center_y: f64::from(ego.y),
            size_m: 50.0,
            scale: 2,
        };
        let img = render::render(maps.ds_mean.grid(), &all_points, &view);
        crate::map_figure::write_maps(
            &out.path(&format!("map_{k:04}.png")),
            &[(&format!("DS map, frame {k}"), &img)],
            (&view, maps.ds_mean.grid().geometry().resolution),
            &[],
        )?;
    }
    if setup.gif_every > 0 && k % setup.gif_every == 0 {
        let view = View {
            center_x: f64::from(ego.x) + 10.0,
            center_y: f64::from(ego.y),
            size_m: 40.0,
            scale: 1,
        };
        gif.push(render::render(maps.ds_mean.grid(), &all_points, &view));
    }
    Ok(())
}
