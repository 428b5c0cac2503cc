//! The ROS 2 bag of a `dsgrid run` (`--bag`): `bag/run.mcap` holds what the simulation bag
//! of `dsgrid simulate --format mcap` holds (clouds per sensor, `/tf`, `/tf_static`,
//! `/movers`), and what the run computed:
//!
//! - `/map/<algorithm>`: the fused map of every mapping algorithm (`ds_mean`,
//!   `ds_per_point`, `zdiff`, `log_odds`) as `nav_msgs/msg/OccupancyGrid` in `map` — the DS
//!   grids with the values of their map_server export, the log-odds grid as its probability
//!   in percent (−1 where never observed), the Z-difference detector 100 / 0;
//! - `/cells`: the DS grid's cells with evidence (m(O) + m(F) ≥ [`LAYER_MIN_MASS`]) as a
//!   `sensor_msgs/msg/PointCloud2` at the cell centres (fields x y z m_occupied m_free);
//!
//! and, for a scenario with movers, what the tracker estimated:
//!
//! - `/tracking/velocities`: a `visualization_msgs/msg/MarkerArray` arrow per dynamic cell
//!   (the cells the labelling rule calls dynamic, [`LabelRule::dynamic_cells`](dsgrid_fusion::label::LabelRule::dynamic_cells)), from the cell centre along its mean velocity over one second;
//! - `/tracking/clusters`: per cluster of dynamic cells its axis-aligned footprint (a line
//!   strip) and its mean velocity (an arrow from the centroid);
//! - `/tracking/cells`: the tracker grid's cells with evidence or a velocity (x y z
//!   m_occupied m_free vx vy dynamic_mass; 0 where the cell is not dynamic).
//!
//! The maps and cell layers are written once per second of the run and at its last frame
//! ([`MAP_PERIOD_S`]) — a map per frame would be most of the bag; the clouds, poses and
//! tracker markers every frame. The bag is written under a temporary name and renamed when
//! complete.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use dsgrid_formats::ros2;
use dsgrid_fusion::cluster::Cluster;
use dsgrid_fusion::tracker::CellVelocity;
#[cfg(doc)]
use dsgrid_fusion::tracker::Tracker;
use dsgrid_fusion::{EvidentialGrid, GridGeometry};
use dsgrid_sim::mcap_export::{stamp_ns, McapStream};
use dsgrid_sim::{Frame, Simulator};

use crate::EvalError;

/// Seconds between two maps (and cell layers) in the bag.
pub const MAP_PERIOD_S: f64 = 1.0;

/// Least m(O) + m(F) of a cell in the cell layers: the grid keeps every cell it ever
/// observed, and most of a long run's are decayed to near Ω (in urban_static 636,000 cells
/// per layer, 12.7 MB, without this bound).
pub const LAYER_MIN_MASS: f64 = 0.01;

/// Height of the cell layers' points and the markers above the ground, metres.
const LAYER_Z_M: f32 = 0.05;

/// The bag being written.
pub struct RunBag {
    path: PathBuf,
    tmp: dsgrid_io::temp::TempFile,
    stream: McapStream<BufWriter<File>>,
    maps: Vec<(String, u16)>,
    channels: std::collections::BTreeMap<&'static str, u16>,
    frame_period: f64,
    /// Stamp (ns after the epoch) of a time: scenario seconds for a simulation, Unix seconds
    /// for a recording.
    stamp: fn(f64) -> u64,
}

/// Nanoseconds of Unix seconds.
fn unix_ns(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

fn error(path: &Path, e: impl std::fmt::Display) -> EvalError {
    EvalError::Output(dsgrid_sim::OutputError::Io {
        path: path.display().to_string(),
        cause: std::io::Error::other(e.to_string()),
    })
}

impl RunBag {
    /// Starts `path` (its folder must exist) for the run of `sim`.
    pub fn create(path: &Path, sim: &Simulator) -> Result<RunBag, EvalError> {
        Self::start(path, sim.scenario().frame_period(), stamp_ns, |w| {
            McapStream::new(w, sim)
        })
    }

    /// Starts `path` for a recording of `sensors` (name, mount), its first frame at `time`
    /// (s after the epoch), `frame_period` seconds apart.
    pub fn for_sensors(
        path: &Path,
        sensors: &[(String, nalgebra::Isometry3<f32>)],
        time: f64,
        frame_period: f64,
    ) -> Result<RunBag, EvalError> {
        let stamp = unix_ns(time);
        Self::start(path, frame_period, unix_ns, |w| {
            McapStream::for_sensors(w, sensors, stamp, frame_period)
        })
    }

    fn start<E: std::fmt::Display>(
        path: &Path,
        frame_period: f64,
        stamp: fn(f64) -> u64,
        open: impl FnOnce(BufWriter<File>) -> Result<McapStream<BufWriter<File>>, E>,
    ) -> Result<RunBag, EvalError> {
        let tmp = dsgrid_io::temp::TempFile::new(path);
        let file = tmp.create().map_err(|e| error(path, e))?;
        let stream = open(BufWriter::with_capacity(1 << 22, file)).map_err(|e| error(path, e))?;
        Ok(RunBag {
            path: path.to_path_buf(),
            tmp,
            stream,
            maps: Vec::new(),
            channels: Default::default(),
            frame_period,
            stamp,
        })
    }

    /// A recorded cloud of sensor `k` (named `name`) at `time` (s after the epoch).
    pub fn cloud(
        &mut self,
        k: usize,
        time: f64,
        name: &str,
        points: &[ros2::VelodynePoint],
    ) -> Result<(), EvalError> {
        let stamp = (self.stamp)(time);
        self.stream
            .cloud(k, stamp, name, points)
            .map_err(|e| error(&self.path, e))
    }

    /// A recorded pose of `base_link` at `time`.
    pub fn pose(&mut self, time: f64, pose: &nalgebra::Isometry3<f32>) -> Result<(), EvalError> {
        let stamp = (self.stamp)(time);
        self.stream
            .poses(stamp, &[("base_link", pose)])
            .map_err(|e| error(&self.path, e))
    }

    /// Whether frame `k` (`last`: the run's last) gets maps and cell layers: one per
    /// [`MAP_PERIOD_S`] and the last.
    pub fn map_due(&self, k: usize, last: bool) -> bool {
        let every = (MAP_PERIOD_S / self.frame_period).round().max(1.0) as usize;
        k % every == 0 || last
    }

    fn channel(
        &mut self,
        topic: &'static str,
        kind: &str,
        schema: fn() -> String,
    ) -> Result<u16, EvalError> {
        if let Some(&c) = self.channels.get(topic) {
            return Ok(c);
        }
        let c = self
            .stream
            .channel(topic, kind, &schema())
            .map_err(|e| error(&self.path, e))?;
        self.channels.insert(topic, c);
        Ok(c)
    }

    fn write(&mut self, channel: u16, time: f64, data: &[u8]) -> Result<(), EvalError> {
        self.stream
            .message(channel, (self.stamp)(time), data)
            .map_err(|e| error(&self.path, e))
    }

    /// A simulated frame: clouds, poses, movers.
    pub fn frame(&mut self, frame: &Frame) -> Result<(), EvalError> {
        self.stream
            .add_frame(frame)
            .map_err(|e| error(&self.path, e))
    }

    /// The map of `algorithm` at `time` (nav_msgs values, row-major from the origin cell).
    pub fn map(
        &mut self,
        algorithm: &str,
        time: f64,
        g: &GridGeometry,
        values: &[i8],
    ) -> Result<(), EvalError> {
        let channel = match self.maps.iter().find(|(a, _)| a == algorithm) {
            Some(&(_, c)) => c,
            None => {
                let c = self
                    .stream
                    .channel(
                        &format!("/map/{algorithm}"),
                        "nav_msgs/msg/OccupancyGrid",
                        &ros2::occupancy_grid_schema(),
                    )
                    .map_err(|e| error(&self.path, e))?;
                self.maps.push((algorithm.into(), c));
                c
            }
        };
        let data = ros2::occupancy_grid(&ros2::OccupancyGrid {
            stamp_ns: (self.stamp)(time),
            frame_id: "map",
            resolution: g.resolution as f32,
            width: g.width as u32,
            height: g.height as u32,
            origin: [g.origin_x, g.origin_y, 0.0],
            data: values,
        });
        self.write(channel, time, &data)
    }

    /// The DS grid's observed cells on `/cells`.
    pub fn cells(&mut self, time: f64, grid: &EvidentialGrid) -> Result<(), EvalError> {
        self.layers("/cells", time, grid, None)
    }

    /// The cell layers of `grid` on `topic`: x y z m_occupied m_free per cell with evidence,
    /// and with `velocities` also vx vy dynamic_mass (0 where the cell is not dynamic; a
    /// dynamic cell is kept whatever its evidence).
    fn layers(
        &mut self,
        topic: &'static str,
        time: f64,
        grid: &EvidentialGrid,
        velocities: Option<&[CellVelocity]>,
    ) -> Result<(), EvalError> {
        let g = *grid.geometry();
        let velocity: std::collections::HashMap<u32, &CellVelocity> = velocities
            .unwrap_or_default()
            .iter()
            .map(|c| (c.index, c))
            .collect();
        let mut values = Vec::new();
        grid.for_each_observed(|i, m| {
            let v = velocity.get(&(i as u32));
            if v.is_none() && m.occupied + m.free < LAYER_MIN_MASS {
                return;
            }
            let (x, y) = g.center_of(i % g.width, i / g.width);
            values.extend([
                x as f32,
                y as f32,
                LAYER_Z_M,
                m.occupied as f32,
                m.free as f32,
            ]);
            if velocities.is_some() {
                let (vx, vy, dm) =
                    v.map_or((0.0, 0.0, 0.0), |v| (v.mean[0], v.mean[1], v.dynamic_mass));
                values.extend([vx as f32, vy as f32, dm as f32]);
            }
        });
        let names: &[&str] = if velocities.is_some() {
            &[
                "x",
                "y",
                "z",
                "m_occupied",
                "m_free",
                "vx",
                "vy",
                "dynamic_mass",
            ]
        } else {
            &["x", "y", "z", "m_occupied", "m_free"]
        };
        let c = self.channel(
            topic,
            "sensor_msgs/msg/PointCloud2",
            ros2::point_cloud2_schema,
        )?;
        let stamp = (self.stamp)(time);
        self.write(
            c,
            time,
            &ros2::point_cloud2_f32(stamp, "map", names, &values),
        )
    }

    /// The tracker's estimate at `time`: arrows per dynamic cell (`cells`, from
    /// [`LabelRule::dynamic_cells`](dsgrid_fusion::label::LabelRule::dynamic_cells)), clusters, and, when `layers` (once per
    /// [`MAP_PERIOD_S`]), its cell layers.
    pub fn tracking(
        &mut self,
        time: f64,
        grid: &EvidentialGrid,
        cells: &[CellVelocity],
        clusters: &[Cluster],
        layers: bool,
    ) -> Result<(), EvalError> {
        let g = *grid.geometry();
        let stamp = (self.stamp)(time);
        let lifetime = (self.frame_period * 1e9).round() as u64;
        let marker =
            |id: usize, ns: &str, kind: i32, points: Vec<[f64; 3]>, scale: [f64; 3], color| {
                ros2::Marker {
                    stamp_ns: stamp,
                    frame_id: "map".into(),
                    ns: ns.into(),
                    id: id as i32,
                    kind,
                    pose: ([0.0; 3], [0.0, 0.0, 0.0, 1.0]),
                    scale,
                    color,
                    lifetime_ns: lifetime,
                    points,
                    text: String::new(),
                }
            };
        let z = f64::from(LAYER_Z_M);
        let arrow = |from: [f64; 2], v: [f64; 2]| {
            vec![[from[0], from[1], z], [from[0] + v[0], from[1] + v[1], z]]
        };
        let arrows: Vec<ros2::Marker> = cells
            .iter()
            .map(|c| {
                let (x, y) = g.center_of(c.index as usize % g.width, c.index as usize / g.width);
                marker(
                    c.index as usize,
                    "cells",
                    ros2::ARROW,
                    arrow([x, y], c.mean),
                    [0.02, 0.05, 0.05],
                    [0.1, 0.6, 1.0, 1.0],
                )
            })
            .collect();
        let mut groups = Vec::new();
        for (k, cl) in clusters.iter().enumerate() {
            let [x0, y0, x1, y1] = cl.footprint;
            let ring = vec![
                [x0, y0, z],
                [x1, y0, z],
                [x1, y1, z],
                [x0, y1, z],
                [x0, y0, z],
            ];
            groups.push(marker(
                k,
                "footprints",
                ros2::LINE_STRIP,
                ring,
                [0.04, 0.0, 0.0],
                [1.0, 0.8, 0.0, 1.0],
            ));
            groups.push(marker(
                k,
                "velocities",
                ros2::ARROW,
                arrow(cl.centroid, cl.velocity),
                [0.08, 0.2, 0.2],
                [1.0, 0.8, 0.0, 1.0],
            ));
        }
        let c = self.channel(
            "/tracking/velocities",
            "visualization_msgs/msg/MarkerArray",
            ros2::marker_array_schema,
        )?;
        self.write(c, time, &ros2::marker_array(&arrows))?;
        let c = self.channel(
            "/tracking/clusters",
            "visualization_msgs/msg/MarkerArray",
            ros2::marker_array_schema,
        )?;
        self.write(c, time, &ros2::marker_array(&groups))?;
        if !layers {
            return Ok(());
        }
        self.layers("/tracking/cells", time, grid, Some(cells))
    }

    /// Writes the summary and renames the bag into place.
    pub fn finish(self) -> Result<PathBuf, EvalError> {
        let out = self.stream.finish().map_err(|e| error(&self.path, e))?;
        drop(out.into_inner().map_err(|e| error(&self.path, e.error()))?);
        self.tmp.commit().map_err(|e| error(&self.path, e))?;
        Ok(self.path)
    }
}
