//! ROS 2 bags (MCAP, CDR) read as dsgrid's inputs: the point clouds of a
//! `sensor_msgs/msg/PointCloud2` topic, the raw data packets of a
//! `velodyne_msgs/msg/VelodyneScan` topic (what the ROS Velodyne drivers record; decoded as a
//! capture is, [`crate::recording::read_packets`]), and poses from a `tf2_msgs/msg/TFMessage` topic
//! (`/tf`: the transforms from one parent frame to one child frame) or a
//! `nav_msgs/msg/Odometry` topic. Messages are taken in the order of their header stamps.
//!
//! A topic that is not in the bag, or has another message type, is an error listing the
//! bag's topics and types; a message that does not decode is an error naming the topic, the
//! message's number on it and the field ([`crate::ros2_read`]). Chunks compressed with zstd
//! or lz4 are not read (dsgrid builds no C code): the error says how to rewrite the bag
//! uncompressed (`mcap recompress --compression none`, from the `mcap` CLI).

use crate::ros2_read::{self, CdrError, Cloud, StampedPose};

/// Why a bag cannot be read.
#[derive(Debug, Clone, PartialEq)]
pub enum BagError {
    /// Not a readable MCAP file.
    Mcap(String),
    /// The topic is not in the bag (or has no message).
    NoTopic {
        /// The topic asked for.
        topic: String,
        /// The bag's topics and their message types.
        available: Vec<(String, String)>,
    },
    /// The topic carries another message type or encoding.
    WrongType {
        /// The topic.
        topic: String,
        /// What it carries.
        found: String,
        /// What was expected.
        expected: String,
    },
    /// A message that does not decode.
    Message {
        /// The topic.
        topic: String,
        /// The message's number on the topic, from 0.
        index: usize,
        /// What is wrong.
        error: CdrError,
    },
}

impl std::fmt::Display for BagError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BagError::Mcap(m) => write!(f, "not a readable MCAP bag: {m}"),
            BagError::NoTopic { topic, available } => {
                write!(f, "no messages on topic {topic}; the bag has ")?;
                if available.is_empty() {
                    return write!(f, "no topic");
                }
                let list: Vec<String> = available
                    .iter()
                    .map(|(t, s)| format!("{t} ({s})"))
                    .collect();
                write!(f, "{}", list.join(", "))
            }
            BagError::WrongType {
                topic,
                found,
                expected,
            } => write!(f, "topic {topic} carries {found}, expected {expected}"),
            BagError::Message {
                topic,
                index,
                error,
            } => write!(f, "topic {topic}, message {index}: {error}"),
        }
    }
}

impl std::error::Error for BagError {}

fn mcap_error(e: mcap::McapError) -> BagError {
    match e {
        mcap::McapError::UnsupportedCompression(c) => BagError::Mcap(format!(
            "its chunks are compressed with {c}, which dsgrid does not read; rewrite it \
             uncompressed with `mcap recompress --compression none IN -o OUT`"
        )),
        e => BagError::Mcap(e.to_string()),
    }
}

/// The message type of a channel as `schema name [encoding]`.
fn type_of(channel: &mcap::Channel) -> String {
    let schema = channel
        .schema
        .as_ref()
        .map_or("no schema", |s| s.name.as_str());
    format!("{schema} [{}]", channel.message_encoding)
}

/// A message's type (its index in the types asked for) and payload.
type Payload<'a> = (usize, std::borrow::Cow<'a, [u8]>);

/// The payloads on `topic` whose schema is one of `types` (CDR-encoded), with the type's
/// index in `types`, in file order.
fn payloads<'a>(
    bytes: &'a [u8],
    topic: &str,
    types: &[&str],
) -> Result<Vec<Payload<'a>>, BagError> {
    let mut out = Vec::new();
    let mut available: Vec<(String, String)> = Vec::new();
    for message in mcap::MessageStream::new(bytes).map_err(mcap_error)? {
        let m = message.map_err(mcap_error)?;
        let channel = &m.channel;
        if channel.topic != topic {
            if !available.iter().any(|(t, _)| *t == channel.topic) {
                available.push((channel.topic.clone(), type_of(channel)));
            }
            continue;
        }
        let name = channel.schema.as_ref().map(|s| s.name.as_str());
        let kind = types.iter().position(|t| Some(*t) == name);
        match kind {
            Some(k) if channel.message_encoding == "cdr" => out.push((k, m.data)),
            _ => {
                return Err(BagError::WrongType {
                    topic: topic.into(),
                    found: type_of(channel),
                    expected: format!("{} [cdr]", types.join(" or ")),
                })
            }
        }
    }
    if out.is_empty() {
        available.sort();
        return Err(BagError::NoTopic {
            topic: topic.into(),
            available,
        });
    }
    Ok(out)
}

/// The message type of raw Velodyne packets.
pub const VELODYNE_SCAN: &str = "velodyne_msgs/msg/VelodyneScan";
/// The message type of point clouds.
pub const POINT_CLOUD2: &str = "sensor_msgs/msg/PointCloud2";

/// The data packets of a `VelodyneScan` topic, in message order (by header stamp).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VelodynePackets {
    /// The topic.
    pub topic: String,
    /// Per packet its stamp, µs after the epoch, and its 1,206 bytes.
    pub packets: Vec<(u64, Vec<u8>)>,
    /// Per message, the number of its first packet.
    pub firsts: Vec<usize>,
}

/// What a sensor's topic carries: clouds or packets.
#[derive(Debug, Clone, PartialEq)]
pub enum SensorTopic {
    /// `sensor_msgs/msg/PointCloud2`, by stamp.
    Clouds(Vec<Cloud>),
    /// `velodyne_msgs/msg/VelodyneScan`.
    Packets(VelodynePackets),
}

/// A sensor's topic: point clouds or Velodyne packets, whichever it carries.
pub fn read_sensor_topic(bytes: &[u8], topic: &str) -> Result<SensorTopic, BagError> {
    let all = payloads(bytes, topic, &[POINT_CLOUD2, VELODYNE_SCAN])?;
    if all.iter().all(|(k, _)| *k == 0) {
        return read_clouds(bytes, topic).map(SensorTopic::Clouds);
    }
    let mut scans = Vec::with_capacity(all.len());
    for (index, (kind, data)) in all.iter().enumerate() {
        let error = |error| BagError::Message {
            topic: topic.into(),
            index,
            error,
        };
        if *kind != 1 {
            return Err(BagError::WrongType {
                topic: topic.into(),
                found: format!("{POINT_CLOUD2} and {VELODYNE_SCAN}"),
                expected: "one message type".into(),
            });
        }
        let (stamp, packets) = ros2_read::decode_velodyne_scan(data).map_err(error)?;
        let packets: Vec<(u64, Vec<u8>)> = packets
            .iter()
            .map(|p| (p.stamp_ns / 1_000, p.data.to_vec()))
            .collect();
        scans.push((stamp, index, packets));
    }
    scans.sort_by_key(|(stamp, index, _)| (*stamp, *index));
    let mut out = VelodynePackets {
        topic: topic.into(),
        ..VelodynePackets::default()
    };
    for (_, _, packets) in scans {
        out.firsts.push(out.packets.len());
        out.packets.extend(packets);
    }
    Ok(SensorTopic::Packets(out))
}

/// The clouds of a `sensor_msgs/msg/PointCloud2` topic, by stamp.
pub fn read_clouds(bytes: &[u8], topic: &str) -> Result<Vec<Cloud>, BagError> {
    let mut clouds = payloads(bytes, topic, &[POINT_CLOUD2])?
        .iter()
        .enumerate()
        .map(|(index, (_, data))| {
            ros2_read::decode_point_cloud2(data).map_err(|error| BagError::Message {
                topic: topic.into(),
                index,
                error,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    clouds.sort_by_key(|c| c.stamp_ns);
    Ok(clouds)
}

/// The poses of `child` in `parent` on a `tf2_msgs/msg/TFMessage` topic, or every pose of a
/// `nav_msgs/msg/Odometry` topic (whose frames are then reported in the poses), by stamp.
/// An empty result for a `/tf` topic is an error naming the frames found there.
pub fn read_poses(
    bytes: &[u8],
    topic: &str,
    parent: &str,
    child: &str,
) -> Result<Vec<StampedPose>, BagError> {
    let mut poses = Vec::new();
    let mut frames: Vec<(String, String)> = Vec::new();
    let types = ["tf2_msgs/msg/TFMessage", "nav_msgs/msg/Odometry"];
    for (index, (kind, data)) in payloads(bytes, topic, &types)?.iter().enumerate() {
        let error = |error| BagError::Message {
            topic: topic.into(),
            index,
            error,
        };
        if *kind == 1 {
            poses.push(ros2_read::decode_odometry(data).map_err(error)?);
            continue;
        }
        for t in ros2_read::decode_tf_message(data).map_err(error)? {
            if t.parent == parent && t.child == child {
                poses.push(t);
            } else if !frames.iter().any(|(p, c)| *p == t.parent && *c == t.child) {
                frames.push((t.parent, t.child));
            }
        }
    }
    if poses.is_empty() {
        let found: Vec<String> = frames.iter().map(|(p, c)| format!("{p} → {c}")).collect();
        return Err(BagError::NoTopic {
            topic: format!("{topic} (transform {parent} → {child})"),
            available: vec![(topic.into(), format!("transforms {}", found.join(", ")))],
        });
    }
    poses.sort_by_key(|p| p.stamp_ns);
    Ok(poses)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::{self, Cdr, VelodynePoint};
    use std::collections::BTreeMap;

    /// A `VelodyneScan` message of packets (stamp ns, fill byte), as a driver writes it.
    fn velodyne_scan(stamp_ns: u64, packets: &[(u64, u8)]) -> Vec<u8> {
        let mut c = Cdr::new();
        c.header(stamp_ns, "velodyne");
        c.u32(packets.len() as u32);
        for &(t, fill) in packets {
            c.i32((t / 1_000_000_000) as i32)
                .u32((t % 1_000_000_000) as u32);
            for _ in 0..1206 {
                c.u8(fill);
            }
        }
        c.finish()
    }

    /// A bag: `/points` clouds stamped 2 s then 1 s, `/packets` scans stamped 4 s then 3 s,
    /// and `/mixed` carrying one of each.
    fn bag() -> Vec<u8> {
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .profile("ros2")
            .create(std::io::Cursor::new(Vec::new()))
            .unwrap();
        let none = BTreeMap::new();
        let cloud = w
            .add_schema(
                POINT_CLOUD2,
                "ros2msg",
                ros2::point_cloud2_schema().as_bytes(),
            )
            .unwrap();
        let scan = w.add_schema(VELODYNE_SCAN, "ros2msg", b"").unwrap();
        let points = w.add_channel(cloud, "/points", "cdr", &none).unwrap();
        let packets = w.add_channel(scan, "/packets", "cdr", &none).unwrap();
        let mixed_cloud = w.add_channel(cloud, "/mixed", "cdr", &none).unwrap();
        let mixed_scan = w.add_channel(scan, "/mixed", "cdr", &none).unwrap();
        let p = |x: f32| VelodynePoint {
            xyz: [x, 0.0, 0.0],
            intensity: 1.0,
            ring: 3,
            time: 0.0,
        };
        let s = 1_000_000_000u64;
        let messages: [(u16, u64, Vec<u8>); 6] = [
            (points, 2 * s, ros2::point_cloud2(2 * s, "lidar", &[p(2.0)])),
            (points, s, ros2::point_cloud2(s, "lidar", &[p(1.0), p(1.5)])),
            (packets, 4 * s, velodyne_scan(4 * s, &[(4 * s + 7_000, 4)])),
            (
                packets,
                3 * s,
                velodyne_scan(3 * s, &[(3 * s, 1), (3 * s + 2_500, 2)]),
            ),
            (mixed_cloud, s, ros2::point_cloud2(s, "lidar", &[p(1.0)])),
            (mixed_scan, s, velodyne_scan(s, &[])),
        ];
        for (k, (channel, t, data)) in messages.iter().enumerate() {
            let header = mcap::records::MessageHeader {
                channel_id: *channel,
                sequence: k as u32,
                log_time: *t,
                publish_time: *t,
            };
            w.write_to_known_channel(&header, data).unwrap();
        }
        w.finish().unwrap();
        w.into_inner().into_inner()
    }

    #[test]
    fn a_sensor_topic_gives_its_clouds_or_its_packets_by_stamp() {
        let b = bag();
        let SensorTopic::Clouds(clouds) = read_sensor_topic(&b, "/points").unwrap() else {
            panic!("clouds expected");
        };
        let stamps: Vec<u64> = clouds.iter().map(|c| c.stamp_ns).collect();
        assert_eq!(stamps, [1_000_000_000, 2_000_000_000]);
        assert_eq!(clouds[0].points.len(), 2);
        assert_eq!(read_clouds(&b, "/points").unwrap(), clouds);
        let SensorTopic::Packets(p) = read_sensor_topic(&b, "/packets").unwrap() else {
            panic!("packets expected");
        };
        // By the messages' stamps; each packet's stamp in µs; message 1 starts at packet 2.
        assert_eq!(p.topic, "/packets");
        assert_eq!(p.firsts, [0, 2]);
        let times: Vec<u64> = p.packets.iter().map(|(t, _)| *t).collect();
        assert_eq!(times, [3_000_000, 3_000_002, 4_000_007]);
        let fills: Vec<u8> = p.packets.iter().map(|(_, d)| d[0]).collect();
        assert_eq!(fills, [1, 2, 4]);
        assert!(p.packets.iter().all(|(_, d)| d.len() == 1206));
        // A topic of two types, a missing topic: errors that say so.
        let e = read_sensor_topic(&b, "/mixed").unwrap_err().to_string();
        assert!(e.contains("/mixed") && e.contains(VELODYNE_SCAN), "{e}");
        let e = read_sensor_topic(&b, "/nothing").unwrap_err().to_string();
        assert!(
            e.contains("/packets (velodyne_msgs/msg/VelodyneScan [cdr])"),
            "{e}"
        );
        // Clouds asked of a packet topic: the type is named.
        let e = read_clouds(&b, "/packets").unwrap_err().to_string();
        assert!(
            e.contains("carries velodyne_msgs/msg/VelodyneScan [cdr]"),
            "{e}"
        );
    }
}
