//! A recording fused (and tracked) frame by frame: its sensors' scans in time order, each
//! placed with the interpolated pose, into the DS pipeline and, with a tracker, the HBOF.

use std::path::Path;

use dsgrid_fusion::deskew::Sweep;
use dsgrid_fusion::{EvidentialGrid, GridGeometry, Pipeline, PipelineConfig};
use nalgebra::{Isometry3, Point3};

use super::load::Loaded;
use super::scans::{CaptureInfo, RecordingScans};
use super::schema::{bad, mount};
use crate::EvalError;

/// One revolution fused: what the ground separation found in it, and the map's cells by
/// state within the map's reach (the margin) of the sensor after it — why a map is unknown
/// where it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Revolution {
    /// The sensor (index in the recording).
    pub sensor: usize,
    /// Its start time, s after the epoch.
    pub time: f64,
    /// Returns.
    pub returns: usize,
    /// Of them labelled ground.
    pub ground: usize,
    /// Of them labelled obstacle.
    pub obstacle: usize,
    /// Cells within reach of the sensor: occupied, empty, unknown.
    pub cells: [usize; 3],
    /// Of them, those whose state this revolution changed (the map's stability).
    pub changed: usize,
}

/// What [`map`] made.
pub struct Mapped {
    /// The DS grid after every revolution.
    pub grid: EvidentialGrid,
    /// Revolutions fused, per sensor.
    pub scans: Vec<usize>,
    /// Revolutions left out, per sensor: outside the poses' time span.
    pub unposed: Vec<usize>,
    /// Returns fused.
    pub points: usize,
    /// Frames: revolutions of the first sensor, with the other sensors' scans since.
    pub frames: usize,
    /// With a tracker: per frame its clusters of dynamic cells, `(frame, time, cluster)`.
    pub clusters: Option<Vec<(usize, f64, dsgrid_fusion::cluster::Cluster)>>,
    /// What each capture's reader counted (bags of point clouds have none).
    pub captures: Vec<CaptureInfo>,
    /// Every revolution fused, in time order.
    pub revolutions: Vec<Revolution>,
}

/// How a recording is mapped: the DS pipeline, how far past the poses the map reaches, and
/// optionally a tracker (its settings with their own grid) and a bag to write.
pub struct MapOptions<'a> {
    /// The DS pipeline.
    pub config: &'a PipelineConfig,
    /// Margin around the poses' extent, metres.
    pub margin: f64,
    /// Tracker settings: the HBOF runs on their grid, frame by frame.
    pub tracker: Option<&'a crate::drive::tracking::TrackingConfig>,
    /// Where to write the run's bag (its folder must exist): clouds, poses, the map and
    /// cells once a second, tracker markers ([`crate::bag_sink`]).
    pub bag: Option<&'a Path>,
}

/// The grid of a recording: the poses' extent plus `margin` metres.
pub fn geometry(loaded: &Loaded, config: &PipelineConfig, margin: f64) -> GridGeometry {
    let (x0, y0, x1, y1) = loaded.poses.extent();
    GridGeometry::centered(
        (x0 + x1) / 2.0,
        (y0 + y1) / 2.0,
        x1 - x0 + 2.0 * margin,
        y1 - y0 + 2.0 * margin,
        config.grid.resolution,
    )
}

/// Fuses every revolution of every capture, in time order, into a DS grid over the poses'
/// extent plus the margin — or, with the config's `grid.follow_vehicle`, its window, moved
/// before each revolution to the point (`center_x`, `center_y`) of the vehicle's frame at
/// that revolution's pose — with one cycle (decay step) per revolution of the first sensor.
/// With a tracker, each such frame — the first sensor's revolution with the other sensors'
/// scans since the last — also steps the tracker on its grid (moved before the frame the
/// same way when the tracker config's grid follows the vehicle).
pub fn map(loaded: &Loaded, options: MapOptions<'_>) -> Result<Mapped, EvalError> {
    let MapOptions {
        config,
        margin,
        tracker,
        bag,
    } = options;
    let follow = config.grid.follow();
    let geometry = match follow {
        Some(_) => crate::drive::mapping::window_geometry(&config.grid),
        None => geometry(loaded, config, margin),
    };
    crate::drive::mapping::check_budget(&geometry, None)?;
    let mut scans = RecordingScans::open(&loaded.recording, &loaded.dir)?;
    let dt = scans.frame_period()?;
    let mut bag = open_bag(loaded, bag, &mut scans, dt)?;
    let tracker_follow = tracker.and_then(|tc| tc.grid.follow());
    let mut mapper = tracker_mapper(tracker, config, dt)?;
    let n = loaded.recording.sensors.len();
    let (mut fused, mut unposed, mut points) = (vec![0; n], vec![0; n], 0);
    let mut pipeline = Pipeline::new(config, geometry);
    let mounts: Vec<Isometry3<f64>> = loaded.recording.sensors.iter().map(mount).collect();
    let mut frame = 0;
    let mut pending: Vec<crate::bridge::WorldScan> = Vec::new();
    let mut clusters = tracker.map(|_| Vec::new());
    let mut revolutions = Vec::new();
    // Every cell's state after the last revolution that reached it (2: unknown).
    let mut states = vec![2u8; geometry.len()];
    // The first and last revolution's start of any sensor, posed or not.
    let mut span: Option<(f64, f64)> = None;
    while let Some((t, k, scan)) = scans.next_scan()? {
        span = Some(span.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
        let Some(pose) = loaded.poses.at(t) else {
            unposed[k] += 1;
            continue;
        };
        // The point a following grid is centred on, in the world, at this pose.
        let ahead =
            |offset: Option<[f64; 2]>| offset.map(|[dx, dy]| pose * Point3::new(dx, dy, 0.0));
        if let Some(at) = ahead(follow) {
            let before = *pipeline.grid().geometry();
            pipeline.follow(at.x, at.y);
            shift_states(&mut states, &before, pipeline.grid().geometry());
        }
        if pending.is_empty() {
            // The first scan of a frame: a following tracker grid moves here.
            if let (Some(m), Some(at)) = (mapper.as_mut(), ahead(tracker_follow)) {
                m.follow(at.x, at.y);
            }
        }
        let (world, origin) = deskewed(loaded, &mounts[k], t, &scan);
        pipeline.add_scan(&world, &origin);
        let (cells, changed) = cells_near(pipeline.grid(), &origin[0], margin, &mut states);
        let labels = pipeline.labels();
        let count = |l| labels.iter().filter(|&&x| x == l).count();
        revolutions.push(Revolution {
            sensor: k,
            time: t,
            returns: world.len(),
            ground: count(dsgrid_fusion::ground::Label::Ground),
            obstacle: count(dsgrid_fusion::ground::Label::Obstacle),
            cells,
            changed,
        });
        fused[k] += 1;
        points += world.len();
        if let Some(bag) = bag.as_mut() {
            if k == 0 {
                bag.pose(t, &pose.cast::<f32>())?;
            }
            bag.cloud(k, t, &loaded.recording.sensors[k].name, &scan)?;
        }
        if mapper.is_some() {
            pending.push((world, origin));
        }
        if k != 0 {
            continue;
        }
        // The end of a frame: the first sensor's revolution; the last frame is the one
        // after which the first sensor has no posed revolution.
        pipeline.end_cycle();
        let last = scans
            .next_of_first()?
            .is_none_or(|next| loaded.poses.at(next).is_none());
        if let Some(m) = mapper.as_mut() {
            let rule = tracker.map(|tc| tc.label).unwrap_or_default();
            let found = track_frame(m, &rule, &mut pending, bag.as_mut(), (frame, t, last))?;
            if let Some(c) = clusters.as_mut() {
                c.extend(found.into_iter().map(|cl| (frame, t, cl)));
            }
        }
        if let Some(bag) = bag.as_mut() {
            if bag.map_due(frame, last) {
                let g = *pipeline.grid().geometry();
                bag.map("ds", t, &g, &pipeline.grid().to_occupancy_grid())?;
                bag.cells(t, pipeline.grid())?;
            }
        }
        frame += 1;
    }
    if frame == 0 {
        return Err(nothing_fused(loaded, span));
    }
    if let Some(bag) = bag {
        bag.finish()?;
    }
    Ok(Mapped {
        grid: pipeline.into_grid(),
        scans: fused,
        unposed,
        points,
        frames: frame,
        clusters,
        captures: scans.captures(),
        revolutions,
    })
}

/// The tracker stepped with a frame's scans (`pending`, emptied): the clusters of the cells
/// `rule` calls dynamic, with the cells and clusters in the bag.
fn track_frame(
    m: &mut crate::dynamic::DynamicMapper,
    rule: &dsgrid_fusion::label::LabelRule,
    pending: &mut Vec<crate::bridge::WorldScan>,
    bag: Option<&mut crate::bag_sink::RunBag>,
    (frame, t, last): (usize, f64, bool),
) -> Result<Vec<dsgrid_fusion::cluster::Cluster>, EvalError> {
    m.add_frame(pending);
    pending.clear();
    let cells = rule.dynamic_cells(m.tracker());
    let tg = *m.grid().geometry();
    let found = dsgrid_fusion::cluster::cluster_velocities(&cells, &tg);
    if let Some(bag) = bag {
        let layers = bag.map_due(frame, last);
        bag.tracking(t, m.grid(), &cells, &found, layers)?;
    }
    Ok(found)
}

/// The run's bag at `path`, if any: the sensors' mounts, from the first revolution on.
fn open_bag(
    loaded: &Loaded,
    bag: Option<&Path>,
    scans: &mut RecordingScans,
    dt: f64,
) -> Result<Option<crate::bag_sink::RunBag>, EvalError> {
    Ok(match bag {
        Some(path) => {
            let sensors: Vec<(String, nalgebra::Isometry3<f32>)> = loaded
                .recording
                .sensors
                .iter()
                .map(|s| (s.name.clone(), mount(s).cast::<f32>()))
                .collect();
            let start = scans.next_of_first()?.unwrap_or(0.0);
            Some(crate::bag_sink::RunBag::for_sensors(
                path, &sensors, start, dt,
            )?)
        }
        None => None,
    })
}

/// The tracker's mapper on its own grid, if a tracker is given, its budget checked.
fn tracker_mapper(
    tracker: Option<&crate::drive::tracking::TrackingConfig>,
    config: &dsgrid_fusion::PipelineConfig,
    dt: f64,
) -> Result<Option<crate::dynamic::DynamicMapper>, EvalError> {
    Ok(match tracker {
        Some(tc) => {
            let g = tc.geometry();
            crate::dynamic::check_budget(
                &g,
                tc.spec().particles(),
                "the tracker's grid and particles",
            )?;
            let pipeline = tc.pipeline(config);
            pipeline.validate("the pipeline config with the tracker's free_space")?;
            Some(crate::dynamic::DynamicMapper::new(
                &pipeline,
                tc.spec(),
                g,
                dt,
            ))
        }
        None => None,
    })
}

/// Why a recording fused no frame: its captures hold no revolution, or none of their
/// revolutions (spanning `span`, Unix seconds) falls within the poses' span.
fn nothing_fused(loaded: &Loaded, span: Option<(f64, f64)>) -> EvalError {
    let captures: Vec<String> = loaded
        .recording
        .sensors
        .iter()
        .map(|s| {
            s.pcap
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_else(|| format!("{}'s bag topic", s.name))
        })
        .collect();
    let message = match (span, loaded.poses.times()) {
        (None, _) => format!(
            "no revolution to fuse: the captures ({}) hold no complete revolution of data packets",
            captures.join(", ")
        ),
        (Some((a, b)), [first, .., last]) | (Some((a, b)), [first @ last]) => {
            let how = if *first > b {
                format!(
                    "the poses begin {} after the last revolution (expected poses on the captures' clock)",
                    duration(first - b)
                )
            } else if *last < a {
                format!(
                    "the poses end {} before the first revolution (expected poses on the captures' clock)",
                    duration(a - last)
                )
            } else {
                "no revolution of the first sensor falls within them".to_string()
            };
            format!(
                "no revolution to fuse: the captures' revolutions start from {} to {} s (Unix time), the poses span {} to {} s: {how}",
                readable_time(a),
                readable_time(b),
                readable_time(*first),
                readable_time(*last),
            )
        }
        (Some(_), []) => "no revolution to fuse: the poses are empty".to_string(),
    };
    bad(&loaded.path, message)
}

/// A Unix time to the millisecond.
fn readable_time(t: f64) -> String {
    format!("{t:.3}")
}

/// A duration in the unit that reads best: seconds, hours or days.
fn duration(s: f64) -> String {
    if s < 3600.0 {
        format!("{s:.1} s")
    } else if s < 2.0 * 86_400.0 {
        format!("{:.1} hours", s / 3600.0)
    } else {
        format!("{:.1} days", s / 86_400.0)
    }
}

/// A revolution's returns in the world, each placed with the sensor's pose at its firing
/// time (`start` plus the point's time) — the poses interpolated, through the mount — and
/// their laser origins. A time past the poses' end keeps the last pose they give.
fn deskewed(
    loaded: &Loaded,
    mount: &Isometry3<f64>,
    start: f64,
    scan: &[dsgrid_formats::ros2::VelodynePoint],
) -> crate::bridge::WorldScan {
    let times: Vec<f32> = scan.iter().map(|p| p.time).collect();
    let (lo, hi) = times
        .iter()
        .filter(|t| t.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    let lo = if lo.is_finite() { lo } else { 0.0 };
    let mut last = loaded
        .poses
        .at(start)
        .map(|p| (p * mount).cast::<f32>())
        .unwrap_or_else(Isometry3::identity);
    let sweep = Sweep::sampled(lo, hi, |s| {
        if let Some(p) = loaded.poses.at(start + f64::from(s)) {
            last = (p * mount).cast::<f32>();
        }
        last
    });
    let points: Vec<Point3<f32>> = scan.iter().map(|p| Point3::from(p.xyz)).collect();
    sweep.place_all(&points, &times)
}

/// Moves the per-cell `states` (row-major over `before`) with a grid that followed the
/// vehicle to `after` (same size and resolution, origin moved by whole cells): a cell still
/// in the grid keeps its state, one that enters is unknown (2).
fn shift_states(states: &mut [u8], before: &GridGeometry, after: &GridGeometry) {
    if before == after {
        return;
    }
    let res = before.resolution;
    let dc = ((after.origin_x - before.origin_x) / res).round() as i64;
    let dr = ((after.origin_y - before.origin_y) / res).round() as i64;
    let (w, h) = (after.width as i64, after.height as i64);
    let old = states.to_vec();
    for r in 0..h {
        for c in 0..w {
            let (oc, or) = (c + dc, r + dr);
            states[(r * w + c) as usize] = if (0..w).contains(&oc) && (0..h).contains(&or) {
                old[(or * w + oc) as usize]
            } else {
                2
            };
        }
    }
}

/// The cells of `grid` by state — occupied, empty, unknown — in the square of half-side
/// `reach` metres around `at`, and how many of them differ from `states` (each cell's state
/// when last counted: 0 occupied, 1 empty, 2 unknown), which they then replace. Only the
/// written cells are visited: a cell never written is unknown and has always been.
fn cells_near(
    grid: &EvidentialGrid,
    at: &Point3<f32>,
    reach: f64,
    states: &mut [u8],
) -> ([usize; 3], usize) {
    let g = grid.geometry();
    let (x, y) = (f64::from(at.x), f64::from(at.y));
    let (mut out, mut changed) = ([0; 3], 0);
    let Some((cols, rows)) = g.cell_span(x - reach, y - reach, x + reach, y + reach) else {
        return (out, changed);
    };
    let area = cols.clone().count() * rows.clone().count();
    grid.for_each_observed_in(cols, rows, |i, m| {
        let k = match m.state() {
            dsgrid_fusion::CellState::Occupied => 0,
            dsgrid_fusion::CellState::Empty => 1,
            dsgrid_fusion::CellState::Unknown => 2,
        };
        out[usize::from(k)] += 1;
        changed += usize::from(states[i] != k);
        states[i] = k;
    });
    // Every cell not occupied or empty is unknown, written or not.
    out[2] = area - out[0] - out[1];
    (out, changed)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid moved by (+1, −1) cells: each state moves with its world cell, the cells
    /// that enter are unknown, and an unmoved grid keeps them all.
    #[test]
    fn states_move_with_their_cells() {
        let before = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 0.5,
            width: 3,
            height: 2,
        };
        let after = GridGeometry {
            origin_x: 0.5,
            origin_y: -0.5,
            ..before
        };
        let mut states = vec![0, 1, 0, 1, 0, 1];
        shift_states(&mut states, &before, &before);
        assert_eq!(states, [0, 1, 0, 1, 0, 1]);
        shift_states(&mut states, &before, &after);
        // New row 0 is below the old grid; new row 1 is old row 0 shifted by a column.
        assert_eq!(states, [2, 2, 2, 1, 0, 2]);
    }
}
