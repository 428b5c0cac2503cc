//! # dsgrid-sim — scenario files and a ray-cast Velodyne LiDAR simulator
//!
//! **What it is.** A scenario file ([`Scenario`], RON) describes a world — ground plane,
//! boxes, cylinders, cones, capsules — movers on trajectories, and an ego vehicle carrying
//! one or more Velodyne LiDARs (VLP-16 by default; HDL-32E and VLP-32C by their `model`).
//! The [`Simulator`] turns it into [`Frame`]s, one per sensor revolution, at the sensor's full
//! resolution: for a VLP-16 a firing cycle of 16 lasers every 55.296 µs, 1808 or 1809 of them
//! per turn at 10 Hz, in its order and timing, each laser from its own origin (see
//! [`lidar`]). Each frame carries every return
//! in the world and the sensor frame with its laser origin, ring, laser id, azimuth, firing
//! time and range; the true and the estimated ego pose; and the pose, velocity and footprint
//! of every mover — the ground truth of the dynamic experiments.
//!
//! **How.** Rays are cast with parry3d: static objects in one BVH, the ground plane
//! analytically, movers directly (they are few). Work is parallel over azimuth columns with
//! one seeded random stream per column, so output is bit-identical for any thread count.
//! rapier3d is deliberately not used: a plain parry BVH measured several times faster for
//! the ray casts, and movers follow prescribed trajectories, so no dynamics are needed.
//!
//! **Errors.** A sensor's errors have a real unit's structure ([`sensor_errors`], fitted to
//! real VLP-16 captures): fixed per-laser range biases and intensity gains, a range error
//! along the azimuth that repeats every revolution, white noise growing with range and
//! incidence, an encoder error and jitter in the reported azimuth, weak echoes (dark, far,
//! grazing) lost, and at depth edges the beam's footprint split over two surfaces — mixed
//! points and lost returns. `errors: None` gives an ideal sensor with white noise only.
//!
//! **Limits.** Surfaces are diffuse reflectors (or retroreflectors); the sensor's own vehicle
//! is in the scene only as its `body`; the mount under the sensor is not. With rotation skew on,
//! the rays of one firing cycle share the pose of its first laser (VLP-16: 35 µs apart,
//! 0.4 mm at 10 m/s).
//!
//! ```
//! use dsgrid_sim::{Scenario, Simulator};
//! let text = r#"Scenario(
//!     name: "demo", duration: 0.1,
//!     ego: (trajectory: Stationary((x: 0, y: 0))),
//!     sensors: [(name: "top", position: (0, 0, 1.9), range_noise_std: 0, errors: None)],
//! )"#;
//! let scenario = Scenario::from_bytes(text.as_bytes(), "demo.ron").unwrap();
//! let frame = Simulator::new(&scenario).frame(0);
//! // On open flat ground only the downward lasers return, and the −1° laser meets the
//! // ground 1.9 m / sin 1° = 109 m away, beyond the 100 m range: 7 lasers × the 1809
//! // firing cycles of the first turn.
//! assert_eq!(frame.scans[0].len(), 7 * 1809);
//! ```

pub mod body;
pub mod error;
pub mod export;
pub mod fastcast;
mod frame;
pub mod ground;
pub mod kitti_export;
pub mod lidar;
mod load;
pub mod mcap_export;
pub mod motion;
pub mod pcap_export;
pub mod pcd;
mod scan;
pub mod scenario;
pub mod sensor_errors;
pub mod simulator;
mod streams;
pub mod validate;
pub mod world;

pub use error::{FieldError, OutputError, ScenarioError};
pub use pcd::{PcdCloud, VelodynePoint};
pub use scenario::Scenario;
pub use simulator::{Frame, MoverTruth, Scan, Simulator};
