//! A simulation as a ROS 2 bag in MCAP (`dsgrid simulate --format mcap`), which Foxglove,
//! `ros2 bag`, rosbags and Rerun open without a ROS installation: per sensor a
//! `sensor_msgs/msg/PointCloud2` on `/<sensor>/points` (fields x y z intensity ring time, the
//! sensor frame, stamped at the frame time), `/tf` with `map → base_link` (the true pose)
//! and `map → base_link_estimated` (the pose handed to the fusion) per frame, and
//! `/tf_static` with `base_link → <sensor>` (the mounts) once, and the movers' ground truth on
//! `/movers` (`visualization_msgs/msg/MarkerArray`: per mover its footprint as a closed line
//! strip in `map`, named, lasting one frame). Messages are CDR with
//! `ros2msg` schemas ([`dsgrid_formats::ros2`]); stamps count from scenario time 0 at
//! [`crate::pcap_export::EPOCH_S`], as in the pcap.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use dsgrid_formats::ros2::{self, Transform, VelodynePoint};
use mcap::records::MessageHeader;
use nalgebra::Isometry3;

use crate::{Frame, Simulator};

/// Nanoseconds after the Unix epoch of scenario time `t`.
pub fn stamp_ns(t: f64) -> u64 {
    ((crate::pcap_export::EPOCH_S + t) * 1e9).round() as u64
}

fn transform(stamp: u64, parent: &str, child: &str, pose: &Isometry3<f32>) -> Transform {
    let t = pose.translation.vector.map(f64::from);
    let q = pose.rotation.quaternion().coords.map(f64::from);
    Transform {
        stamp_ns: stamp,
        parent: parent.into(),
        child: child.into(),
        translation: [t.x, t.y, t.z],
        rotation: [q.x, q.y, q.z, q.w],
    }
}

/// The bag being written.
pub struct McapStream<W: Write + Seek> {
    writer: mcap::Writer<W>,
    /// Schemas added by [`McapStream::channel`], by name.
    schemas: BTreeMap<String, u16>,
    clouds: Vec<u16>,
    tf: u16,
    movers: u16,
    frame_ns: u64,
    sequence: u32,
}

impl<W: Write + Seek> McapStream<W> {
    /// Starts the bag of a simulation: schemas, channels, and the mounts on `/tf_static`.
    pub fn new(out: W, sim: &Simulator) -> mcap::McapResult<Self> {
        let sensors: Vec<(String, Isometry3<f32>)> = sim
            .scenario()
            .sensors
            .iter()
            .map(|s| (s.name.clone(), crate::simulator::mount_of(s)))
            .collect();
        Self::for_sensors(
            out,
            &sensors,
            stamp_ns(sim.frame_time(0)),
            sim.scenario().frame_period(),
        )
    }

    /// Starts a bag of `sensors` (name, mount in `base_link`): a cloud channel per sensor,
    /// `/tf`, `/movers`, and the mounts on `/tf_static` stamped `stamp`; markers last
    /// `frame_period` seconds.
    pub fn for_sensors(
        out: W,
        sensors: &[(String, Isometry3<f32>)],
        stamp: u64,
        frame_period: f64,
    ) -> mcap::McapResult<Self> {
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            // The data section's CRC would be a second pass over every byte; MCAP allows 0
            // (not computed), and each chunk keeps its own CRC.
            .calculate_data_section_crc(false)
            .profile("ros2")
            .library("dsgrid")
            .create(out)?;
        let no_metadata = BTreeMap::new();
        let cloud_schema = writer.add_schema(
            "sensor_msgs/msg/PointCloud2",
            "ros2msg",
            ros2::point_cloud2_schema().as_bytes(),
        )?;
        let tf_schema = writer.add_schema(
            "tf2_msgs/msg/TFMessage",
            "ros2msg",
            ros2::tf_message_schema().as_bytes(),
        )?;
        let clouds = sensors
            .iter()
            .map(|(name, _)| {
                writer.add_channel(
                    cloud_schema,
                    &format!("/{name}/points"),
                    "cdr",
                    &no_metadata,
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        let tf = writer.add_channel(tf_schema, "/tf", "cdr", &no_metadata)?;
        let tf_static = writer.add_channel(tf_schema, "/tf_static", "cdr", &no_metadata)?;
        let marker_schema = writer.add_schema(
            "visualization_msgs/msg/MarkerArray",
            "ros2msg",
            ros2::marker_array_schema().as_bytes(),
        )?;
        let movers = writer.add_channel(marker_schema, "/movers", "cdr", &no_metadata)?;
        let mounts: Vec<Transform> = sensors
            .iter()
            .map(|(name, mount)| transform(stamp, "base_link", name, mount))
            .collect();
        let mut schemas = BTreeMap::new();
        schemas.insert("sensor_msgs/msg/PointCloud2".to_string(), cloud_schema);
        schemas.insert("tf2_msgs/msg/TFMessage".to_string(), tf_schema);
        schemas.insert(
            "visualization_msgs/msg/MarkerArray".to_string(),
            marker_schema,
        );
        let mut stream = McapStream {
            writer,
            schemas,
            clouds,
            tf,
            movers,
            frame_ns: (frame_period * 1e9).round() as u64,
            sequence: 0,
        };
        stream.message(tf_static, stamp, &ros2::tf_message(&mounts))?;
        Ok(stream)
    }

    /// Adds the cloud of sensor `k` (its index in the sensors), in its frame.
    pub fn cloud(
        &mut self,
        k: usize,
        stamp: u64,
        frame_id: &str,
        points: &[VelodynePoint],
    ) -> mcap::McapResult<()> {
        let channel = self.clouds[k];
        self.message(channel, stamp, &ros2::point_cloud2(stamp, frame_id, points))
    }

    /// Adds `map → child` transforms on `/tf`.
    pub fn poses(&mut self, stamp: u64, poses: &[(&str, &Isometry3<f32>)]) -> mcap::McapResult<()> {
        let list: Vec<Transform> = poses
            .iter()
            .map(|(child, pose)| transform(stamp, "map", child, pose))
            .collect();
        let tf = self.tf;
        self.message(tf, stamp, &ros2::tf_message(&list))
    }

    /// Adds a channel of CDR messages on `topic` whose type is `schema_name` (`ros2msg`
    /// text `schema`); returns its id for [`McapStream::message`].
    pub fn channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
    ) -> mcap::McapResult<u16> {
        let id = match self.schemas.get(schema_name) {
            Some(&id) => id,
            None => {
                let id = self
                    .writer
                    .add_schema(schema_name, "ros2msg", schema.as_bytes())?;
                self.schemas.insert(schema_name.into(), id);
                id
            }
        };
        self.writer.add_channel(id, topic, "cdr", &BTreeMap::new())
    }

    /// Writes a message on `channel`, logged and published at `stamp` (ns after the epoch).
    pub fn message(&mut self, channel: u16, stamp: u64, data: &[u8]) -> mcap::McapResult<()> {
        self.sequence += 1;
        self.writer.write_to_known_channel(
            &MessageHeader {
                channel_id: channel,
                sequence: self.sequence,
                log_time: stamp,
                publish_time: stamp,
            },
            data,
        )
    }

    /// Adds a frame: its clouds and the ego's true and estimated pose.
    pub fn add_frame(&mut self, frame: &Frame) -> mcap::McapResult<()> {
        let stamp = stamp_ns(frame.time);
        self.poses(
            stamp,
            &[
                ("base_link", &frame.ego_true),
                ("base_link_estimated", &frame.ego_estimated),
            ],
        )?;
        if !frame.movers.is_empty() {
            let markers: Vec<ros2::Marker> = frame
                .movers
                .iter()
                .map(|m| {
                    let mut points: Vec<[f64; 3]> = m
                        .footprint
                        .iter()
                        .map(|p| [f64::from(p.x), f64::from(p.y), 0.05])
                        .collect();
                    points.extend(points.first().copied());
                    ros2::Marker {
                        stamp_ns: stamp,
                        frame_id: "map".into(),
                        ns: "movers".into(),
                        id: m.id as i32,
                        kind: ros2::LINE_STRIP,
                        pose: ([0.0; 3], [0.0, 0.0, 0.0, 1.0]),
                        scale: [0.05, 0.0, 0.0],
                        color: [1.0, 0.3, 0.1, 1.0],
                        lifetime_ns: self.frame_ns,
                        points,
                        text: m.name.clone(),
                    }
                })
                .collect();
            let channel = self.movers;
            self.message(channel, stamp, &ros2::marker_array(&markers))?;
        }
        for (k, scan) in frame.scans.iter().enumerate() {
            let points: Vec<VelodynePoint> = (0..scan.len())
                .map(|i| {
                    let p = scan.points_in_sensor[i];
                    VelodynePoint {
                        xyz: [p.x, p.y, p.z],
                        intensity: scan.intensity[i],
                        ring: u16::from(scan.ring[i]),
                        time: scan.time_offset[i],
                    }
                })
                .collect();
            self.cloud(k, stamp, &scan.sensor_name, &points)?;
        }
        Ok(())
    }

    /// Writes the summary and returns the writer.
    pub fn finish(mut self) -> mcap::McapResult<W> {
        self.writer.finish()?;
        Ok(self.writer.into_inner())
    }
}
