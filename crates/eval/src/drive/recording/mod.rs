//! Recorded data through the same fusion: a recording file names, per sensor, its data — a
//! Velodyne capture (pcap or pcapng), or a topic of a ROS 2 bag (MCAP) carrying
//! `sensor_msgs/PointCloud2` clouds or the raw packets of `velodyne_msgs/VelodyneScan` —
//! and the sensor's mount, and where the poses of `base_link` in the map come from:
//!
//! - `Tum("poses.tum")`: a TUM trajectory, `t x y z qx qy qz qw` per line, `t` in seconds
//!   after the Unix epoch;
//! - `Kitti(poses: "poses.txt", times: "times.txt", start_time: T)`: KITTI odometry poses
//!   (3 × 4 row-major per line) with their times in seconds after `start_time` (Unix
//!   seconds, default 0); with `sensor: "front_left"` the poses are that sensor's, relative
//!   to its first (what KISS-ICP writes for a KITTI folder), and `base_link` follows through
//!   the mount;
//! - `Bag(file: "drive.mcap", topic: "/tf")`: the transforms `map → base_link` (frames named
//!   by `parent` and `child`) of a `tf2_msgs/TFMessage` topic, or every pose of a
//!   `nav_msgs/Odometry` topic;
//! - `Odometry`: LiDAR odometry on the recording's own scans (the map is then the first
//!   frame's `base_link`).
//!
//! Each return of a revolution (pcap) or cloud (bag) is placed with the pose at its firing
//! time — the first firing or the stamp plus the point's `time` — interpolated (linear in
//! position, spherical in rotation, between the two nearest poses), so the sweep is
//! deskewed (`dsgrid_fusion::deskew`), and fused by the DS pipeline of the config — the
//! simulator is not involved.
//!
//! ```ron
//! Recording(
//!     name: "drive",
//!     sensors: [
//!         (name: "front_left", pcap: "pcap/front_left.pcap", position: (1.2, 0.7, 1.9), pitch: 4, yaw: 20),
//!         (name: "front_right", bag: (file: "drive.mcap", topic: "/front_right/points"),
//!          position: (1.2, -0.7, 1.9), pitch: 4, yaw: -20),
//!     ],
//!     poses: Tum("poses.tum"),   // paths relative to the recording file
//! )
//! ```

mod bag_file;
pub mod ground_mount;
mod load;
mod map;
mod poses;
mod scans;
mod schema;
mod shared;
mod write;

pub use load::{load, Loaded};
pub use map::{geometry, map, MapOptions, Mapped, Revolution};
pub use poses::Poses;
pub use scans::{CaptureInfo, RecordingScans, SensorScan, TimedScan, PERIOD_REVOLUTIONS};
pub use schema::{
    is_recording, mount, BagTopic, DeclaredModel, ForcedModel, Height, PoseSource, RecordedSensor,
    Recording, Returns,
};
pub use shared::{absent_notice, shared_captures};
pub use write::write;
