//! A recording's revolutions, every sensor's, in time order and one at a time: a pcap is
//! read from its file as the revolutions are taken (its reader holds a chunk of the file
//! and one revolution), so mapping a long drive does not hold the drive. A bag's topic is
//! decoded whole (the bag is read whole), then taken the same way.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use dsgrid_formats::recording::{self, Scans};
use dsgrid_formats::ros2::VelodynePoint;

use super::schema::{bad, DeclaredModel, RecordedSensor, Recording};
use crate::EvalError;

/// A scan's start time (s after the epoch) and its points in the sensor frame (intensity,
/// ring and the time after the scan's start where the source has them, else 0).
pub type TimedScan = (f64, Vec<VelodynePoint>);

/// One revolution of one sensor: (time, sensor, scan).
pub type SensorScan = (f64, usize, Vec<VelodynePoint>);

/// Revolutions of the first sensor read ahead to time the frames ([`RecordingScans::frame_period`]).
pub const PERIOD_REVOLUTIONS: usize = 21;

/// What a capture held besides its scans: the reader's summary and the GPS sentences.
#[derive(Debug, Clone)]
pub struct CaptureInfo {
    /// The sensor's name.
    pub sensor: String,
    /// The reader's summary lines ([`dsgrid_formats::recording::Capture::summary`]).
    pub summary: Vec<String>,
    /// The `$GPRMC` sentences of its position packets.
    pub positions: Vec<dsgrid_formats::recording::Position>,
}

/// Where one sensor's revolutions come from.
enum Source {
    /// A pcap, read as its revolutions are taken; each return's ring from the model's table.
    Capture {
        scans: Box<Scans<'static>>,
        rings: Vec<u16>,
        file: PathBuf,
    },
    /// Revolutions decoded up front (a bag's topic), in time order, and what the reader
    /// counted (none for point clouds).
    Listed(std::vec::IntoIter<TimedScan>, Option<CaptureInfo>),
}

/// One recorded sensor's revolutions, one at a time, with those read ahead.
pub(super) struct SensorScans {
    name: String,
    source: Source,
    ahead: VecDeque<TimedScan>,
    ended: bool,
}

impl SensorScans {
    /// Opens a recorded sensor's source: a pcap is checked and its model detected (a first
    /// pass over the file); a bag's topic is read and decoded.
    pub fn open(s: &RecordedSensor, dir: &Path) -> Result<SensorScans, EvalError> {
        let options = recording::ReadOptions {
            source: s.source,
            choice: s.returns.into(),
            model: s
                .model
                .as_ref()
                .and_then(|m| dsgrid_formats::velodyne::Model::parse(m.name())),
            force_model: s.model.as_ref().is_some_and(DeclaredModel::forced),
            strict: s.strict,
        };
        let source = if let Some(pcap) = &s.pcap {
            let file = dir.join(pcap);
            dsgrid_io::read::regular(&file)
                .map_err(|e| EvalError::from(dsgrid_fusion::FusionError::Read(e)))?;
            let scans =
                recording::open_capture(&file, &options).map_err(|e| bad(&file, e.to_string()))?;
            if let Some(w) = scans.model_warning() {
                eprintln!("warning: {}: sensor {}: {w}", file.display(), s.name);
            }
            let rings = rings(scans.model());
            Source::Capture {
                scans: Box::new(scans),
                rings,
                file,
            }
        } else {
            listed(s, dir, &options)?
        };
        Ok(SensorScans {
            name: s.name.clone(),
            source,
            ahead: VecDeque::new(),
            ended: false,
        })
    }

    /// Reads ahead until `n` revolutions wait (or the source ends).
    fn fill(&mut self, n: usize) -> Result<(), EvalError> {
        while self.ahead.len() < n && !self.ended {
            let next = match &mut self.source {
                Source::Capture { scans, rings, file } => scans
                    .next_scan()
                    .map_err(|e| bad(file, e.to_string()))?
                    .map(|(start_us, returns)| capture_scan(start_us, &returns, rings)),
                Source::Listed(list, _) => list.next(),
            };
            match next {
                Some(scan) => self.ahead.push_back(scan),
                None => self.ended = true,
            }
        }
        Ok(())
    }

    /// The next revolution's start time, if there is one.
    pub fn peek(&mut self) -> Result<Option<f64>, EvalError> {
        self.fill(1)?;
        Ok(self.ahead.front().map(|s| s.0))
    }

    /// The next revolution.
    pub fn next_scan(&mut self) -> Result<Option<TimedScan>, EvalError> {
        self.fill(1)?;
        Ok(self.ahead.pop_front())
    }

    /// What the capture's reader counted: complete once every revolution was taken.
    pub fn info(self) -> Option<CaptureInfo> {
        match self.source {
            Source::Capture { scans, .. } => {
                let capture = scans.capture();
                Some(CaptureInfo {
                    sensor: self.name,
                    summary: capture.summary(),
                    positions: capture.positions,
                })
            }
            Source::Listed(_, info) => info,
        }
    }
}

/// A bag topic's revolutions (its `VelodyneScan` packets decoded as a capture) or clouds,
/// in time order.
fn listed(
    s: &RecordedSensor,
    dir: &Path,
    options: &recording::ReadOptions,
) -> Result<Source, EvalError> {
    let bag = s.bag.as_ref().expect("validated: pcap or bag");
    let file = dir.join(&bag.file);
    let topic = dsgrid_formats::bag::read_sensor_topic(&super::bag_file::read(&file)?, &bag.topic)
        .map_err(|e| bad(&file, e.to_string()))?;
    let (mut list, info) = match topic {
        dsgrid_formats::bag::SensorTopic::Clouds(clouds) => {
            if s.model.is_some() {
                return Err(bad(
                    &file,
                    format!(
                        "sensor {}: model: declares the model of Velodyne packets, and topic \
                         {} carries point clouds",
                        s.name, bag.topic
                    ),
                ));
            }
            let list: Vec<TimedScan> = clouds.into_iter().map(cloud_scan).collect();
            (list, None)
        }
        dsgrid_formats::bag::SensorTopic::Packets(packets) => {
            let mut capture = recording::read_packets(&packets, options)
                .map_err(|e| bad(&file, e.to_string()))?;
            if let Some(w) = &capture.model_warning {
                eprintln!("warning: {}: sensor {}: {w}", file.display(), s.name);
            }
            let info = CaptureInfo {
                sensor: s.name.clone(),
                summary: capture.summary(),
                positions: std::mem::take(&mut capture.positions),
            };
            let rings = rings(capture.model);
            let list = capture
                .scans
                .iter()
                .zip(&capture.scan_start_us)
                .map(|(scan, &t)| capture_scan(t, scan, &rings))
                .collect();
            (list, Some(info))
        }
    };
    // Stable: scans of the same time keep their order.
    list.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(Source::Listed(list.into_iter(), info))
}

/// Each laser's ring in the model's table.
fn rings(model: dsgrid_formats::velodyne::Model) -> Vec<u16> {
    (0..model.lasers().len()).map(|k| model.ring(k)).collect()
}

/// A capture's revolution as a timed scan, each point's ring from the model's table.
fn capture_scan(
    start_us: f64,
    scan: &[dsgrid_formats::velodyne::Return],
    rings: &[u16],
) -> TimedScan {
    let first = scan.first().map_or(0.0, |r| r.time_us);
    let points = scan
        .iter()
        .map(|r| VelodynePoint {
            xyz: r.point,
            intensity: f32::from(r.reflectivity),
            ring: rings[usize::from(r.laser)],
            time: ((r.time_us - first) * 1e-6) as f32,
        })
        .collect();
    (start_us * 1e-6, points)
}

/// A bag's cloud as a timed scan (rings unknown: 0).
fn cloud_scan(c: dsgrid_formats::ros2_read::Cloud) -> TimedScan {
    let points = c
        .points
        .iter()
        .map(|p| VelodynePoint {
            xyz: p.xyz,
            intensity: p.intensity,
            ring: 0,
            time: p.time,
        })
        .collect();
    (c.stamp_ns as f64 * 1e-9, points)
}

/// Every sensor's revolutions merged in time order (sensors in their order at equal
/// times), taken one at a time.
pub struct RecordingScans {
    sensors: Vec<SensorScans>,
}

impl RecordingScans {
    /// Opens every sensor of a recording whose paths are relative to `dir`.
    pub fn open(recording: &Recording, dir: &Path) -> Result<RecordingScans, EvalError> {
        let sensors = recording
            .sensors
            .iter()
            .map(|s| SensorScans::open(s, dir))
            .collect::<Result<_, _>>()?;
        Ok(RecordingScans { sensors })
    }

    /// The median time between the first [`PERIOD_REVOLUTIONS`] revolutions of the first
    /// sensor (read ahead; 0.1 s with fewer than two).
    pub fn frame_period(&mut self) -> Result<f64, EvalError> {
        let Some(first) = self.sensors.first_mut() else {
            return Ok(0.1);
        };
        first.fill(PERIOD_REVOLUTIONS)?;
        let times: Vec<f64> = first.ahead.iter().map(|s| s.0).collect();
        let mut steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        steps.sort_by(f64::total_cmp);
        Ok(steps
            .get(steps.len() / 2)
            .copied()
            .filter(|d| *d > 0.0)
            .unwrap_or(0.1))
    }

    /// The start time of the first sensor's next revolution, if it has one.
    pub fn next_of_first(&mut self) -> Result<Option<f64>, EvalError> {
        match self.sensors.first_mut() {
            Some(s) => s.peek(),
            None => Ok(None),
        }
    }

    /// The next revolution of any sensor: the earliest, the first sensor's at equal times.
    pub fn next_scan(&mut self) -> Result<Option<SensorScan>, EvalError> {
        let mut best: Option<(f64, usize)> = None;
        for (k, s) in self.sensors.iter_mut().enumerate() {
            if let Some(t) = s.peek()? {
                if best.is_none_or(|(b, _)| t < b) {
                    best = Some((t, k));
                }
            }
        }
        let Some((_, k)) = best else { return Ok(None) };
        Ok(self.sensors[k].next_scan()?.map(|(t, scan)| (t, k, scan)))
    }

    /// What each capture's reader counted, in the sensors' order (bags of point clouds have
    /// none): complete once every revolution was taken.
    pub fn captures(self) -> Vec<CaptureInfo> {
        self.sensors
            .into_iter()
            .filter_map(SensorScans::info)
            .collect()
    }
}
