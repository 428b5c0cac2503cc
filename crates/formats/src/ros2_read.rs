//! ROS 2 messages read back from CDR: the messages a recorded bag gives dsgrid —
//! `sensor_msgs/msg/PointCloud2` (any field layout that has float x, y, z), and the poses of
//! `tf2_msgs/msg/TFMessage` and `nav_msgs/msg/Odometry`.
//!
//! The decoder is bounds-checked throughout: a payload that ends early, a sequence longer
//! than the bytes left, a cloud whose `point_step × width × height` exceeds its data or a
//! field outside the point is an error naming the field and its byte offset in the payload —
//! never a panic or an allocation larger than the payload. Only little-endian CDR (what
//! `ros2 bag` writes on every common platform) is read; big-endian is refused by name.

/// Why a CDR payload cannot be decoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CdrError {
    /// The field being read.
    pub field: String,
    /// Byte offset in the payload.
    pub offset: usize,
    /// What was expected.
    pub expected: String,
}

impl std::fmt::Display for CdrError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} at byte {}: expected {}",
            self.field, self.offset, self.expected
        )
    }
}

impl std::error::Error for CdrError {}

/// A CDR (XCDR1, little-endian) reader: primitives aligned to their size, counted from the
/// first byte after the encapsulation header.
#[derive(Debug, Clone)]
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// A reader of `payload`, checking its encapsulation header.
    pub fn new(payload: &'a [u8]) -> Result<CdrReader<'a>, CdrError> {
        match payload.get(..4) {
            Some([0x00, 0x01, _, _]) => Ok(CdrReader {
                buf: payload,
                pos: 4,
            }),
            Some([0x00, 0x00, _, _]) => Err(CdrError {
                field: "encapsulation".into(),
                offset: 0,
                expected: "little-endian CDR (00 01); big-endian CDR (00 00) is not read".into(),
            }),
            _ => Err(CdrError {
                field: "encapsulation".into(),
                offset: 0,
                expected: "a CDR encapsulation header (00 01 00 00)".into(),
            }),
        }
    }

    fn error(&self, field: &str, expected: impl Into<String>) -> CdrError {
        CdrError {
            field: field.into(),
            offset: self.pos,
            expected: expected.into(),
        }
    }

    fn take(&mut self, n: usize, align: usize, field: &str) -> Result<&'a [u8], CdrError> {
        let pad = (align - (self.pos - 4) % align) % align;
        let start = self.pos + pad;
        match self.buf.get(start..start.saturating_add(n)) {
            Some(b) if start.checked_add(n).is_some() => {
                self.pos = start + n;
                Ok(b)
            }
            _ => Err(self.error(field, format!("{n} more bytes, the payload ends"))),
        }
    }

    /// A `uint8` (or `bool`).
    pub fn u8(&mut self, field: &str) -> Result<u8, CdrError> {
        Ok(self.take(1, 1, field)?[0])
    }

    /// A `uint32`.
    pub fn u32(&mut self, field: &str) -> Result<u32, CdrError> {
        let b = self.take(4, 4, field)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// An `int32`.
    pub fn i32(&mut self, field: &str) -> Result<i32, CdrError> {
        Ok(self.u32(field)? as i32)
    }

    /// A `float64`.
    pub fn f64(&mut self, field: &str) -> Result<f64, CdrError> {
        let b = self.take(8, 8, field)?;
        Ok(f64::from_le_bytes(b.try_into().expect("8 bytes")))
    }

    /// A sequence length, checked against the bytes left at `min_element` bytes each.
    pub fn length(&mut self, field: &str, min_element: usize) -> Result<usize, CdrError> {
        let n = self.u32(field)? as usize;
        let left = self.buf.len() - self.pos;
        if n.saturating_mul(min_element.max(1)) > left {
            return Err(self.error(
                field,
                format!("at most {left} bytes of elements, the sequence claims {n}"),
            ));
        }
        Ok(n)
    }

    /// A `string` (length with its NUL, the bytes, the NUL).
    pub fn string(&mut self, field: &str) -> Result<String, CdrError> {
        let n = self.length(field, 1)?;
        let b = self.take(n, 1, field)?;
        let text = b.strip_suffix(&[0]).unwrap_or(b);
        String::from_utf8(text.to_vec()).map_err(|_| self.error(field, "UTF-8 text"))
    }

    /// A `uint8[]`.
    pub fn bytes(&mut self, field: &str) -> Result<&'a [u8], CdrError> {
        let n = self.length(field, 1)?;
        self.take(n, 1, field)
    }

    /// A `uint8[n]`: a fixed-size array, without a length.
    pub fn array(&mut self, n: usize, field: &str) -> Result<&'a [u8], CdrError> {
        self.take(n, 1, field)
    }

    /// A `std_msgs/Header`: (stamp in ns after the epoch, frame id).
    pub fn header(&mut self) -> Result<(u64, String), CdrError> {
        let sec = self.i32("header.stamp.sec")?;
        let nanosec = self.u32("header.stamp.nanosec")?;
        if nanosec >= 1_000_000_000 {
            return Err(self.error("header.stamp.nanosec", "less than 10⁹"));
        }
        let frame = self.string("header.frame_id")?;
        let stamp = i64::from(sec) * 1_000_000_000 + i64::from(nanosec);
        Ok((stamp.max(0) as u64, frame))
    }

    /// A `geometry_msgs/Pose` or `Transform`: translation (x, y, z) and rotation (x, y, z, w).
    fn pose(&mut self, field: &str) -> Result<([f64; 3], [f64; 4]), CdrError> {
        let mut v = [0.0; 7];
        for x in &mut v {
            *x = self.f64(field)?;
        }
        Ok(([v[0], v[1], v[2]], [v[3], v[4], v[5], v[6]]))
    }
}

/// A point of a decoded cloud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudPoint {
    /// Position in the cloud's frame, metres.
    pub xyz: [f32; 3],
    /// The `intensity` (or `reflectivity`) field, 0 where the cloud has none.
    pub intensity: f32,
    /// Seconds after the stamp: the `time` or `t` field (float seconds, or an integer in ns),
    /// 0 where the cloud has none.
    pub time: f32,
}

/// A decoded `sensor_msgs/msg/PointCloud2`.
#[derive(Debug, Clone, PartialEq)]
pub struct Cloud {
    /// Header stamp, ns after the epoch.
    pub stamp_ns: u64,
    /// Frame of the points.
    pub frame_id: String,
    /// The points with finite x, y, z (a dense cloud's NaN padding left out).
    pub points: Vec<CloudPoint>,
}

/// A PointField of a cloud.
#[derive(Debug, Clone)]
struct Field {
    name: String,
    offset: usize,
    datatype: u8,
}

/// Size in bytes of a PointField datatype (1 INT8 … 8 FLOAT64), `None` for another value.
fn datatype_size(datatype: u8) -> Option<usize> {
    match datatype {
        1 | 2 => Some(1),
        3 | 4 => Some(2),
        5..=7 => Some(4),
        8 => Some(8),
        _ => None,
    }
}

/// One value of a field as f64.
fn value(bytes: &[u8], datatype: u8) -> f64 {
    let b = |n: usize| -> [u8; 8] {
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(&bytes[..n]);
        a
    };
    match datatype {
        1 => f64::from(bytes[0] as i8),
        2 => f64::from(bytes[0]),
        3 => f64::from(i16::from_le_bytes([bytes[0], bytes[1]])),
        4 => f64::from(u16::from_le_bytes([bytes[0], bytes[1]])),
        5 => f64::from(i32::from_le_bytes(b(4)[..4].try_into().expect("4"))),
        6 => f64::from(u32::from_le_bytes(b(4)[..4].try_into().expect("4"))),
        7 => f64::from(f32::from_le_bytes(b(4)[..4].try_into().expect("4"))),
        _ => f64::from_le_bytes(b(8)),
    }
}

/// Decodes a `sensor_msgs/msg/PointCloud2` payload.
pub fn decode_point_cloud2(payload: &[u8]) -> Result<Cloud, CdrError> {
    let mut r = CdrReader::new(payload)?;
    let (stamp_ns, frame_id) = r.header()?;
    let height = r.u32("height")? as usize;
    let width = r.u32("width")? as usize;
    // A PointField is at least 4 + 1 (name) + 4 + 1 + 4 bytes.
    let n_fields = r.length("fields", 13)?;
    let mut fields = Vec::with_capacity(n_fields);
    for i in 0..n_fields {
        let name = r.string(&format!("fields[{i}].name"))?;
        let offset = r.u32(&format!("fields[{i}].offset"))? as usize;
        let datatype = r.u8(&format!("fields[{i}].datatype"))?;
        let _count = r.u32(&format!("fields[{i}].count"))?;
        fields.push(Field {
            name,
            offset,
            datatype,
        });
    }
    let at = r.pos;
    if r.u8("is_bigendian")? != 0 {
        return Err(CdrError {
            field: "is_bigendian".into(),
            offset: at,
            expected: "little-endian point data (is_bigendian false)".into(),
        });
    }
    let point_step = r.u32("point_step")? as usize;
    let row_step = r.u32("row_step")? as usize;
    let data_at = r.pos;
    let data = r.bytes("data")?;
    let size_error = |expected: String| CdrError {
        field: "data".into(),
        offset: data_at,
        expected,
    };
    let rows_fit = row_step
        .checked_mul(height)
        .is_some_and(|n| n <= data.len());
    let row_holds = point_step.checked_mul(width).is_some_and(|n| n <= row_step);
    if !rows_fit || !row_holds {
        return Err(size_error(format!(
            "{height} rows of {row_step} bytes holding {width} points of {point_step} bytes; the data has {} bytes",
            data.len()
        )));
    }
    let find = |names: &[&str]| fields.iter().find(|f| names.contains(&f.name.as_str()));
    let mut layout = Vec::new();
    for (names, required) in [
        (&["x"][..], true),
        (&["y"][..], true),
        (&["z"][..], true),
        (&["intensity", "reflectivity"][..], false),
        (&["time", "t", "timestamp"][..], false),
    ] {
        match find(names) {
            Some(f) => {
                let size = datatype_size(f.datatype).ok_or_else(|| {
                    size_error(format!(
                        "a known datatype (1–8) for field {}, found {}",
                        f.name, f.datatype
                    ))
                })?;
                if f.offset.saturating_add(size) > point_step {
                    return Err(size_error(format!(
                        "field {} (offset {}, {size} bytes) inside the {point_step}-byte point",
                        f.name, f.offset
                    )));
                }
                layout.push(Some(f.clone()));
            }
            None if required => {
                return Err(size_error(format!(
                    "a field named {} (the cloud has {})",
                    names[0],
                    fields
                        .iter()
                        .map(|f| f.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )))
            }
            None => layout.push(None),
        }
    }
    let read = |p: &[u8], f: &Option<Field>| {
        f.as_ref()
            .map_or(0.0, |f| value(&p[f.offset..], f.datatype))
    };
    let time_scale = match &layout[4] {
        // Integer times count nanoseconds (Ouster's `t`, Hesai's and others' `timestamp`
        // in float seconds are float types).
        Some(f) if f.datatype < 7 => 1e-9,
        _ => 1.0,
    };
    let mut points = Vec::with_capacity(width.saturating_mul(height).min(data.len()));
    for row in 0..height {
        for col in 0..width {
            let start = row * row_step + col * point_step;
            let p = &data[start..start + point_step];
            let xyz = [
                read(p, &layout[0]) as f32,
                read(p, &layout[1]) as f32,
                read(p, &layout[2]) as f32,
            ];
            if xyz.iter().all(|v| v.is_finite()) {
                points.push(CloudPoint {
                    xyz,
                    intensity: read(p, &layout[3]) as f32,
                    time: (read(p, &layout[4]) * time_scale) as f32,
                });
            }
        }
    }
    Ok(Cloud {
        stamp_ns,
        frame_id,
        points,
    })
}

/// A stamped pose read from a message.
#[derive(Debug, Clone, PartialEq)]
pub struct StampedPose {
    /// Stamp, ns after the epoch.
    pub stamp_ns: u64,
    /// Parent frame.
    pub parent: String,
    /// Child frame.
    pub child: String,
    /// Translation, metres.
    pub translation: [f64; 3],
    /// Rotation (x, y, z, w).
    pub rotation: [f64; 4],
}

/// Decodes a `tf2_msgs/msg/TFMessage` payload.
pub fn decode_tf_message(payload: &[u8]) -> Result<Vec<StampedPose>, CdrError> {
    let mut r = CdrReader::new(payload)?;
    // A TransformStamped is at least 4 + 4 + 4 + 4 + 56 bytes.
    let n = r.length("transforms", 72)?;
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let (stamp_ns, parent) = r.header()?;
        let child = r.string("child_frame_id")?;
        let (translation, rotation) = r.pose("transform")?;
        out.push(StampedPose {
            stamp_ns,
            parent,
            child,
            translation,
            rotation,
        });
    }
    Ok(out)
}

/// Decodes the pose of a `nav_msgs/msg/Odometry` payload (`pose.pose` of `child_frame_id`
/// in `header.frame_id`; covariance and twist are not read).
pub fn decode_odometry(payload: &[u8]) -> Result<StampedPose, CdrError> {
    let mut r = CdrReader::new(payload)?;
    let (stamp_ns, parent) = r.header()?;
    let child = r.string("child_frame_id")?;
    let (translation, rotation) = r.pose("pose.pose")?;
    Ok(StampedPose {
        stamp_ns,
        parent,
        child,
        translation,
        rotation,
    })
}

/// One `velodyne_msgs/msg/VelodynePacket`: its stamp and the 1,206 bytes the sensor sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelodynePacket<'a> {
    /// The packet's stamp, ns after the epoch.
    pub stamp_ns: u64,
    /// The data packet.
    pub data: &'a [u8],
}

/// Decodes a `velodyne_msgs/msg/VelodyneScan` (what the ROS Velodyne drivers record): a
/// `std_msgs/Header` and `VelodynePacket[] packets`, each a `builtin_interfaces/Time stamp`
/// and `uint8[1206] data`. Returns the header's stamp (ns) and the packets.
pub fn decode_velodyne_scan(payload: &[u8]) -> Result<(u64, Vec<VelodynePacket<'_>>), CdrError> {
    let mut r = CdrReader::new(payload)?;
    let (stamp, _frame) = r.header()?;
    let n = r.length("packets", 8 + crate::velodyne::packet::PACKET_BYTES)?;
    let mut packets = Vec::with_capacity(n);
    for _ in 0..n {
        let sec = r.i32("packets[].stamp.sec")?;
        let nanosec = r.u32("packets[].stamp.nanosec")?;
        if sec < 0 || nanosec >= 1_000_000_000 {
            return Err(r.error(
                "packets[].stamp",
                "a time after the epoch with nanosec below 10⁹",
            ));
        }
        let data = r.array(crate::velodyne::packet::PACKET_BYTES, "packets[].data")?;
        packets.push(VelodynePacket {
            stamp_ns: sec as u64 * 1_000_000_000 + u64::from(nanosec),
            data,
        });
    }
    Ok((stamp, packets))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::{self, Cdr, VelodynePoint};

    /// A `VelodyneScan` of `n` packets, packet k filled with byte k, as a driver writes it.
    fn velodyne_scan(n: usize) -> Vec<u8> {
        let mut b = vec![0, 1, 0, 0];
        let align = |b: &mut Vec<u8>, a: usize| {
            while (b.len() - 4) % a != 0 {
                b.push(0);
            }
        };
        b.extend_from_slice(&7i32.to_le_bytes());
        b.extend_from_slice(&9u32.to_le_bytes());
        b.extend_from_slice(&9u32.to_le_bytes());
        b.extend_from_slice(b"velodyne\0");
        align(&mut b, 4);
        b.extend_from_slice(&(n as u32).to_le_bytes());
        for k in 0..n {
            align(&mut b, 4);
            b.extend_from_slice(&(100 + k as i32).to_le_bytes());
            b.extend_from_slice(&500u32.to_le_bytes());
            b.extend(std::iter::repeat_n(k as u8, 1206));
        }
        b
    }

    #[test]
    fn a_velodyne_scan_gives_its_packets_and_a_cut_one_names_the_field() {
        let b = velodyne_scan(3);
        // Packets 1 and 2 start 2 bytes after a 1,214-byte packet: aligned to 4.
        assert_eq!(b.len(), 32 + 1214 + 2 * 1216);
        let (stamp, packets) = decode_velodyne_scan(&b).unwrap();
        assert_eq!(stamp, 7_000_000_009);
        assert_eq!(packets.len(), 3);
        for (k, p) in packets.iter().enumerate() {
            assert_eq!(p.stamp_ns, (100 + k as u64) * 1_000_000_000 + 500);
            assert!(p.data.len() == 1206 && p.data.iter().all(|&x| x == k as u8));
        }
        let e = decode_velodyne_scan(&b[..b.len() - 1]).unwrap_err();
        assert_eq!(e.field, "packets[].data");
        // A count the bytes cannot hold is refused before any allocation.
        let mut lying = velodyne_scan(1);
        lying[28..32].copy_from_slice(&1_000_000u32.to_le_bytes());
        assert_eq!(decode_velodyne_scan(&lying).unwrap_err().field, "packets");
        // A stamp before the epoch, or with 10⁹ ns or more, is refused.
        for (at, value) in [(32, (-1i32) as u32), (36, 1_000_000_000u32)] {
            let mut bad = velodyne_scan(1);
            bad[at..at + 4].copy_from_slice(&value.to_le_bytes());
            assert_eq!(
                decode_velodyne_scan(&bad).unwrap_err().field,
                "packets[].stamp"
            );
        }
        let mut edge = velodyne_scan(1);
        edge[36..40].copy_from_slice(&999_999_999u32.to_le_bytes());
        edge[32..36].copy_from_slice(&0i32.to_le_bytes());
        assert_eq!(
            decode_velodyne_scan(&edge).unwrap().1[0].stamp_ns,
            999_999_999
        );
    }

    fn cloud() -> Vec<VelodynePoint> {
        (0..5)
            .map(|i| VelodynePoint {
                xyz: [i as f32, -2.5 * i as f32, 0.25],
                intensity: 10.0 * i as f32,
                ring: i as u16,
                time: 1e-3 * i as f32,
            })
            .collect()
    }

    #[test]
    fn the_clouds_dsgrid_writes_read_back() {
        let points = cloud();
        let c =
            decode_point_cloud2(&ros2::point_cloud2(1_234_567_890_123, "lidar", &points)).unwrap();
        assert_eq!(c.stamp_ns, 1_234_567_890_123);
        assert_eq!(c.frame_id, "lidar");
        assert_eq!(c.points.len(), points.len());
        for (a, b) in c.points.iter().zip(&points) {
            assert_eq!(a.xyz, b.xyz);
            assert_eq!(a.intensity, b.intensity);
            assert_eq!(a.time, b.time);
        }
    }

    /// A cloud in another layout: 2 rows, float64 x y z at offsets 8/16/24 of a 40-byte
    /// point, uint8 reflectivity at 0, uint32 `t` in ns at 32, rows padded by 4 bytes, one
    /// NaN point.
    fn foreign_cloud() -> Vec<u8> {
        let mut c = Cdr::new();
        c.header(5_000_000_001, "os_sensor").u32(2).u32(2);
        let fields: [(&str, u32, u8); 5] = [
            ("reflectivity", 0, 2),
            ("x", 8, 8),
            ("y", 16, 8),
            ("z", 24, 8),
            ("t", 32, 6),
        ];
        c.u32(5);
        for (name, offset, datatype) in fields {
            c.string(name).u32(offset).u8(datatype).u32(1);
        }
        c.u8(0).u32(40).u32(84);
        let mut data = Vec::new();
        for row in 0..2 {
            for col in 0..2 {
                let k = (row * 2 + col) as f64;
                let mut p = [0u8; 40];
                p[0] = 7 * k as u8;
                let x = if k == 3.0 { f64::NAN } else { k };
                p[8..16].copy_from_slice(&x.to_le_bytes());
                p[16..24].copy_from_slice(&(k + 0.5).to_le_bytes());
                p[24..32].copy_from_slice(&(-k).to_le_bytes());
                p[32..36].copy_from_slice(&(1000 * k as u32).to_le_bytes());
                data.extend_from_slice(&p);
            }
            data.extend_from_slice(&[0; 4]);
        }
        c.bytes(&data).u8(0);
        c.finish()
    }

    #[test]
    fn other_layouts_rows_and_types_are_read() {
        let c = decode_point_cloud2(&foreign_cloud()).unwrap();
        assert_eq!(c.stamp_ns, 5_000_000_001);
        assert_eq!(c.points.len(), 3, "the NaN point is left out");
        let p = c.points[2];
        assert_eq!(p.xyz, [2.0, 2.5, -2.0]);
        assert_eq!(p.intensity, 14.0);
        assert!((p.time - 2e-6).abs() < 1e-12, "{}", p.time);
    }

    #[test]
    fn every_truncation_and_bad_size_is_an_error_naming_a_field() {
        let full = foreign_cloud();
        for n in 0..full.len() - 1 {
            let e = decode_point_cloud2(&full[..n]).unwrap_err();
            assert!(e.offset <= n.max(4), "{e}");
        }
        // A width that claims more points than the data holds.
        let mut big = full.clone();
        let at = 4 + 4 + 4 + 4 + "os_sensor\0".len() + 2 + 4; // width, after the padding
        big[at..at + 4].copy_from_slice(&1_000_000u32.to_le_bytes());
        let e = decode_point_cloud2(&big).unwrap_err();
        assert_eq!(e.field, "data", "{e}");
        // A cloud without z.
        let mut c = Cdr::new();
        c.header(0, "f").u32(1).u32(0).u32(1);
        c.string("x").u32(0).u8(7).u32(1);
        c.u8(0).u32(4).u32(0).bytes(&[]).u8(1);
        let e = decode_point_cloud2(&c.finish()).unwrap_err();
        assert!(e.expected.contains("field named y"), "{e}");
        // Big-endian encapsulation.
        let mut be = full.clone();
        be[1] = 0;
        assert_eq!(decode_point_cloud2(&be).unwrap_err().field, "encapsulation");
    }

    #[test]
    fn transforms_and_odometry_read_back() {
        let t = ros2::Transform {
            stamp_ns: 7_000_000_123,
            parent: "map".into(),
            child: "base_link".into(),
            translation: [1.0, -2.0, 0.5],
            rotation: [0.0, 0.0, 0.6, 0.8],
        };
        let tf = decode_tf_message(&ros2::tf_message(&[t.clone(), t.clone()])).unwrap();
        assert_eq!(tf.len(), 2);
        assert_eq!(tf[1].child, "base_link");
        assert_eq!(tf[1].parent, "map");
        assert_eq!(tf[1].stamp_ns, 7_000_000_123);
        assert_eq!(tf[1].translation, t.translation);
        assert_eq!(tf[1].rotation, t.rotation);
        let mut c = Cdr::new();
        c.header(9, "odom").string("base_link");
        for v in [3.0, 4.0, 0.0, 0.0, 0.0, 0.0, 1.0] {
            c.f64(v);
        }
        let o = decode_odometry(&c.finish()).unwrap();
        assert_eq!((o.parent.as_str(), o.child.as_str()), ("odom", "base_link"));
        assert_eq!(o.translation, [3.0, 4.0, 0.0]);
        assert_eq!(o.rotation, [0.0, 0.0, 0.0, 1.0]);
        // A sequence claiming more transforms than bytes.
        let mut c = Cdr::new();
        c.u32(1_000_000);
        assert_eq!(
            decode_tf_message(&c.finish()).unwrap_err().field,
            "transforms"
        );
    }
}
