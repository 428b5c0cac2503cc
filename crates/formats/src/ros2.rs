//! ROS 2 messages as MCAP stores them: CDR-encoded payloads (XCDR1, little-endian, the
//! encoding `ros2 bag` writes) and `ros2msg` schema texts (the message definition followed by
//! each nested type's, separated by a line of 80 `=` and `MSG: package/Type`, as rosbag2
//! writes them). Only the messages dsgrid writes: `sensor_msgs/msg/PointCloud2` and
//! `tf2_msgs/msg/TFMessage`.

/// A CDR (XCDR1, little-endian) encoder: primitives aligned to their size, counted from the
/// first byte after the 4-byte encapsulation header.
#[derive(Debug, Clone)]
pub struct Cdr {
    buf: Vec<u8>,
}

impl Default for Cdr {
    fn default() -> Self {
        Cdr::new()
    }
}

impl Cdr {
    /// A buffer holding the encapsulation header (CDR_LE).
    pub fn new() -> Cdr {
        Cdr {
            buf: vec![0x00, 0x01, 0x00, 0x00],
        }
    }

    fn align(&mut self, n: usize) {
        while (self.buf.len() - 4) % n != 0 {
            self.buf.push(0);
        }
    }

    /// A `uint8` (or `bool`).
    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }

    /// A `uint32`.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// An `int32`.
    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// A `float64`.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// A `string`: length with the terminating NUL, the bytes, the NUL.
    pub fn string(&mut self, s: &str) -> &mut Self {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        self
    }

    /// A `uint8[]`: length, bytes.
    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        self.u32(b.len() as u32);
        self.buf.extend_from_slice(b);
        self
    }

    /// A `std_msgs/Header`: stamp (s, ns) and frame id.
    pub fn header(&mut self, stamp_ns: u64, frame_id: &str) -> &mut Self {
        self.i32((stamp_ns / 1_000_000_000) as i32)
            .u32((stamp_ns % 1_000_000_000) as u32)
            .string(frame_id)
    }

    /// The encoded message.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// PointField datatype of `float32`.
pub const FLOAT32: u8 = 7;
/// PointField datatype of `uint16`.
pub const UINT16: u8 = 4;

/// Bytes per point of [`point_cloud2`]: x y z intensity (float32), ring (uint16), time
/// (float32), packed as the Velodyne ROS driver packs them.
pub const POINT_STEP: usize = 22;

/// One point of a Velodyne cloud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelodynePoint {
    /// Position in the cloud's frame, metres.
    pub xyz: [f32; 3],
    /// Intensity.
    pub intensity: f32,
    /// Ring (elevation order).
    pub ring: u16,
    /// Seconds after the cloud's stamp.
    pub time: f32,
}

/// A `sensor_msgs/msg/PointCloud2` of Velodyne points (fields x y z intensity ring time).
pub fn point_cloud2(stamp_ns: u64, frame_id: &str, points: &[VelodynePoint]) -> Vec<u8> {
    let mut c = Cdr::new();
    c.header(stamp_ns, frame_id).u32(1).u32(points.len() as u32);
    let fields: [(&str, u32, u8); 6] = [
        ("x", 0, FLOAT32),
        ("y", 4, FLOAT32),
        ("z", 8, FLOAT32),
        ("intensity", 12, FLOAT32),
        ("ring", 16, UINT16),
        ("time", 18, FLOAT32),
    ];
    c.u32(fields.len() as u32);
    for (name, offset, datatype) in fields {
        c.string(name).u32(offset).u8(datatype).u32(1);
    }
    c.u8(0) // is_bigendian
        .u32(POINT_STEP as u32)
        .u32((POINT_STEP * points.len()) as u32);
    let mut data = Vec::with_capacity(POINT_STEP * points.len());
    for p in points {
        for v in [p.xyz[0], p.xyz[1], p.xyz[2], p.intensity] {
            data.extend_from_slice(&v.to_le_bytes());
        }
        data.extend_from_slice(&p.ring.to_le_bytes());
        data.extend_from_slice(&p.time.to_le_bytes());
    }
    c.bytes(&data).u8(1); // is_dense
    c.finish()
}

/// One transform of a `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, PartialEq)]
pub struct Transform {
    /// Stamp, ns after the Unix epoch.
    pub stamp_ns: u64,
    /// Parent frame.
    pub parent: String,
    /// Child frame.
    pub child: String,
    /// Translation, metres.
    pub translation: [f64; 3],
    /// Rotation as a unit quaternion (x, y, z, w).
    pub rotation: [f64; 4],
}

/// A `tf2_msgs/msg/TFMessage`.
pub fn tf_message(transforms: &[Transform]) -> Vec<u8> {
    let mut c = Cdr::new();
    c.u32(transforms.len() as u32);
    for t in transforms {
        c.header(t.stamp_ns, &t.parent).string(&t.child);
        for v in t.translation {
            c.f64(v);
        }
        for v in t.rotation {
            c.f64(v);
        }
    }
    c.finish()
}

const SEPARATOR: &str =
    "================================================================================\n";

/// `ros2msg` schema of `sensor_msgs/msg/PointCloud2`.
pub fn point_cloud2_schema() -> String {
    format!(
        "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\nbool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n\
         {SEPARATOR}MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
         {SEPARATOR}MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n\
         {SEPARATOR}MSG: sensor_msgs/PointField\nuint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\nuint8 INT32=5\nuint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\nstring name\nuint32 offset\nuint8 datatype\nuint32 count\n"
    )
}

/// `ros2msg` schema of `tf2_msgs/msg/TFMessage`.
pub fn tf_message_schema() -> String {
    format!(
        "geometry_msgs/TransformStamped[] transforms\n\
         {SEPARATOR}MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\nTransform transform\n\
         {SEPARATOR}MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
         {SEPARATOR}MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n\
         {SEPARATOR}MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation\n\
         {SEPARATOR}MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n\
         {SEPARATOR}MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cdr_alignment_and_a_transform_by_hand() {
        let t = Transform {
            stamp_ns: 1_500_000_007,
            parent: "map".into(),
            child: "base_link".into(),
            translation: [1.0, 2.0, 3.0],
            rotation: [0.0, 0.0, 0.0, 1.0],
        };
        let b = tf_message(std::slice::from_ref(&t));
        // Header, count 1, sec 1, nanosec 500000007, "map\0" (len 4).
        assert_eq!(b[..4], [0, 1, 0, 0]);
        assert_eq!(u32::from_le_bytes(b[4..8].try_into().unwrap()), 1);
        assert_eq!(i32::from_le_bytes(b[8..12].try_into().unwrap()), 1);
        assert_eq!(
            u32::from_le_bytes(b[12..16].try_into().unwrap()),
            500_000_007
        );
        assert_eq!(b[16..24], [4, 0, 0, 0, b'm', b'a', b'p', 0]);
        // "base_link\0": length 10 at 24, bytes to 38; float64s align to 8 counted after the
        // 4-byte header (payload offset 34 pads to 40): the first starts at byte 44.
        assert_eq!(u32::from_le_bytes(b[24..28].try_into().unwrap()), 10);
        assert_eq!(&b[28..38], b"base_link\0");
        assert_eq!(f64::from_le_bytes(b[44..52].try_into().unwrap()), 1.0);
        assert_eq!(f64::from_le_bytes(b[92..100].try_into().unwrap()), 1.0);
        assert_eq!(b.len(), 100);
    }
}
