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
