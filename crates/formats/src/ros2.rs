//! ROS 2 messages as MCAP stores them: CDR-encoded payloads (XCDR1, little-endian, the
//! encoding `ros2 bag` writes) and `ros2msg` schema texts (the message definition followed by
//! each nested type's, separated by a line of 80 `=` and `MSG: package/Type`, as rosbag2
//! writes them). Only the messages dsgrid writes: `sensor_msgs/msg/PointCloud2`,
//! `tf2_msgs/msg/TFMessage`, `visualization_msgs/msg/MarkerArray` (the Humble definition)
//! and `nav_msgs/msg/OccupancyGrid`.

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

    /// A `float32`.
    pub fn f32(&mut self, v: f32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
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

/// A `sensor_msgs/msg/PointCloud2` of float32 fields `names` (one row, dense): `values`
/// holds the points one after the other, `names.len()` values each.
pub fn point_cloud2_f32(stamp_ns: u64, frame_id: &str, names: &[&str], values: &[f32]) -> Vec<u8> {
    let step = 4 * names.len();
    let n = values.len() / names.len().max(1);
    let mut c = Cdr::new();
    c.header(stamp_ns, frame_id).u32(1).u32(n as u32);
    c.u32(names.len() as u32);
    for (k, name) in names.iter().enumerate() {
        c.string(name).u32(4 * k as u32).u8(FLOAT32).u32(1);
    }
    c.u8(0).u32(step as u32).u32((step * n) as u32);
    let mut data = Vec::with_capacity(4 * values.len());
    for v in &values[..n * names.len()] {
        data.extend_from_slice(&v.to_le_bytes());
    }
    c.bytes(&data).u8(1);
    c.finish()
}

/// A map for a `nav_msgs/msg/OccupancyGrid`: row-major from the origin cell, rows along +y.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid<'a> {
    /// Stamp, ns after the Unix epoch (also the map load time).
    pub stamp_ns: u64,
    /// Frame of the map.
    pub frame_id: &'a str,
    /// Cell size, metres.
    pub resolution: f32,
    /// Cells per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Position of the corner of cell (0, 0), metres (the map is not rotated).
    pub origin: [f64; 3],
    /// Values: −1 unknown, 0–100 occupancy probability in percent.
    pub data: &'a [i8],
}

/// A `nav_msgs/msg/OccupancyGrid`.
pub fn occupancy_grid(map: &OccupancyGrid<'_>) -> Vec<u8> {
    let mut c = Cdr::new();
    c.header(map.stamp_ns, map.frame_id)
        .i32((map.stamp_ns / 1_000_000_000) as i32)
        .u32((map.stamp_ns % 1_000_000_000) as u32)
        .f32(map.resolution)
        .u32(map.width)
        .u32(map.height);
    for v in map.origin.iter().chain(&[0.0, 0.0, 0.0, 1.0]) {
        c.f64(*v);
    }
    let data: Vec<u8> = map.data.iter().map(|&v| v as u8).collect();
    c.bytes(&data);
    c.finish()
}

/// `ros2msg` schema of `nav_msgs/msg/OccupancyGrid`.
pub fn occupancy_grid_schema() -> String {
    format!(
        "std_msgs/Header header\nMapMetaData info\nint8[] data\n\
         {SEPARATOR}MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
         {SEPARATOR}MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n\
         {SEPARATOR}MSG: nav_msgs/MapMetaData\nbuiltin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\ngeometry_msgs/Pose origin\n\
         {SEPARATOR}MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n\
         {SEPARATOR}MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n\
         {SEPARATOR}MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    )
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

/// One `visualization_msgs/Marker` of a [`marker_array`]: a box (`CUBE`) or a line strip
/// (`LINE_STRIP`) added in a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Stamp, ns after the Unix epoch.
    pub stamp_ns: u64,
    /// Frame of the pose and points.
    pub frame_id: String,
    /// Namespace.
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// `CUBE` (1) or `LINE_STRIP` (4).
    pub kind: i32,
    /// Position (metres) and orientation (x, y, z, w).
    pub pose: ([f64; 3], [f64; 4]),
    /// Size of the box, or the line width in x, metres.
    pub scale: [f64; 3],
    /// Colour (r, g, b, a) in [0, 1].
    pub color: [f32; 4],
    /// How long it stays, ns (0: until replaced).
    pub lifetime_ns: u64,
    /// Line strip points, in `frame_id`.
    pub points: Vec<[f64; 3]>,
    /// A text shown with it.
    pub text: String,
}

/// `Marker.type` of an arrow (from `points[0]` to `points[1]`; scale: shaft diameter, head
/// diameter, head length).
pub const ARROW: i32 = 0;
/// `Marker.type` of a box.
pub const CUBE: i32 = 1;
/// `Marker.type` of a line strip.
pub const LINE_STRIP: i32 = 4;

/// A `visualization_msgs/msg/MarkerArray` (action ADD for every marker).
pub fn marker_array(markers: &[Marker]) -> Vec<u8> {
    let mut c = Cdr::new();
    c.u32(markers.len() as u32);
    for m in markers {
        c.header(m.stamp_ns, &m.frame_id)
            .string(&m.ns)
            .i32(m.id)
            .i32(m.kind)
            .i32(0); // ADD
        for v in m.pose.0.iter().chain(&m.pose.1).chain(&m.scale) {
            c.f64(*v);
        }
        for v in m.color {
            c.f32(v);
        }
        c.i32((m.lifetime_ns / 1_000_000_000) as i32)
            .u32((m.lifetime_ns % 1_000_000_000) as u32)
            .u8(0) // frame_locked
            .u32(m.points.len() as u32);
        for p in &m.points {
            for v in p {
                c.f64(*v);
            }
        }
        c.u32(0) // colors
            .string(&m.text)
            .string("") // mesh_resource
            .u8(0); // mesh_use_embedded_materials
    }
    c.finish()
}

/// `ros2msg` schema of `visualization_msgs/msg/MarkerArray` (ROS 2 Humble's Marker).
pub fn marker_array_schema() -> String {
    format!(
        "Marker[] markers\n\
         {SEPARATOR}MSG: visualization_msgs/Marker\nint32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\nint32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\nint32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\nstd_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring text\nstring mesh_resource\nbool mesh_use_embedded_materials\n\
         {SEPARATOR}MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
         {SEPARATOR}MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n\
         {SEPARATOR}MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n\
         {SEPARATOR}MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n\
         {SEPARATOR}MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n\
         {SEPARATOR}MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n\
         {SEPARATOR}MSG: std_msgs/ColorRGBA\nfloat32 r\nfloat32 g\nfloat32 b\nfloat32 a\n\
         {SEPARATOR}MSG: builtin_interfaces/Duration\nint32 sec\nuint32 nanosec\n"
    )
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

    #[test]
    fn an_occupancy_grid_and_a_float_cloud_by_hand() {
        let data = [-1i8, 0, 100, 37, 5, -1];
        let b = occupancy_grid(&OccupancyGrid {
            stamp_ns: 3_000_000_005,
            frame_id: "map",
            resolution: 0.1,
            width: 3,
            height: 2,
            origin: [-4.0, 2.5, 0.0],
            data: &data,
        });
        let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap());
        let f64_at = |o: usize| f64::from_le_bytes(b[o..o + 8].try_into().unwrap());
        // Header (3 s, 5 ns, "map"), load time 3 s 5 ns at 20, resolution at 28, width 3,
        // height 2, the origin's doubles from payload offset 40 (byte 44).
        assert_eq!((u32_at(4), u32_at(8), u32_at(12)), (3, 5, 4));
        assert_eq!((u32_at(20), u32_at(24)), (3, 5));
        assert_eq!(f32::from_le_bytes(b[28..32].try_into().unwrap()), 0.1);
        assert_eq!((u32_at(32), u32_at(36)), (3, 2));
        assert_eq!((f64_at(44), f64_at(52), f64_at(44 + 48)), (-4.0, 2.5, 1.0));
        assert_eq!(u32_at(100), 6);
        assert_eq!(b[104..110], [255, 0, 100, 37, 5, 255]);
        assert_eq!(b.len(), 110);
        let c = point_cloud2_f32(
            7,
            "map",
            &["x", "y", "z", "intensity"],
            &[1.0, 2.0, 0.5, 9.0, 3.0, 4.0, 0.25, 8.0],
        );
        let cloud = crate::ros2_read::decode_point_cloud2(&c).unwrap();
        assert_eq!(cloud.points.len(), 2);
        assert_eq!(cloud.points[1].xyz, [3.0, 4.0, 0.25]);
        assert_eq!(cloud.points[1].intensity, 8.0);
    }

    #[test]
    fn a_marker_array_by_hand() {
        let m = Marker {
            stamp_ns: 2_000_000_000,
            frame_id: "map".into(),
            ns: "m".into(),
            id: 7,
            kind: LINE_STRIP,
            pose: ([0.0; 3], [0.0, 0.0, 0.0, 1.0]),
            scale: [0.05, 0.0, 0.0],
            color: [1.0, 0.5, 0.0, 1.0],
            lifetime_ns: 100_000_000,
            points: vec![[1.0, 2.0, 0.0], [3.0, 4.0, 0.0]],
            text: "box".into(),
        };
        let b = marker_array(&[m]);
        let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap());
        let f64_at = |o: usize| f64::from_le_bytes(b[o..o + 8].try_into().unwrap());
        // count, sec 2, nanosec 0, "map", "m" (len 2 at 24, 2 bytes, pad to 32), id 7 at 32,
        // type 4, action 0, then the pose's doubles from payload offset 40 (byte 44).
        assert_eq!((u32_at(4), u32_at(8), u32_at(12), u32_at(16)), (1, 2, 0, 4));
        assert_eq!(
            (u32_at(24), u32_at(32), u32_at(36), u32_at(40)),
            (2, 7, 4, 0)
        );
        assert_eq!(f64_at(44 + 6 * 8), 1.0); // orientation w
        assert_eq!(f64_at(44 + 7 * 8), 0.05); // scale x
                                              // colour (4 × f32 at 124), lifetime (0 s, 1e8 ns), frame_locked, 2 points from 152.
        assert_eq!(f32::from_le_bytes(b[128..132].try_into().unwrap()), 0.5);
        assert_eq!((u32_at(140), u32_at(144), b[148]), (0, 100_000_000, 0));
        assert_eq!(u32_at(152), 2);
        assert_eq!((f64_at(156), f64_at(156 + 24 + 8)), (1.0, 4.0));
        // colours 0, text "box", mesh_resource "", mesh_use_embedded_materials.
        let tail = 156 + 48;
        assert_eq!((u32_at(tail), u32_at(tail + 4)), (0, 4));
        assert_eq!(&b[tail + 8..tail + 12], b"box\0");
        assert_eq!(
            (u32_at(tail + 12), b[tail + 16], b.len()),
            (1, 0, tail + 18)
        );
    }
}
