//! PCD v0.7 point-cloud files (the Point Cloud Library's format), as written by the usual
//! Velodyne ROS driver: fields `x y z intensity ring time` — float32 ×4, uint16, float32 —
//! points in the sensor frame, the sensor pose in `VIEWPOINT` (tx ty tz qw qx qy qz), and
//! `time` in seconds after the scan start.
//!
//! The writer emits `DATA binary`; the reader accepts `ascii` and `binary` with any field
//! layout (fields it does not know are skipped, a missing `intensity`, `ring` or `time`
//! reads as 0), so clouds recorded by other tools load too.

use std::path::Path;

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};

use crate::error::OutputError;
use crate::simulator::Scan;

/// One point of a Velodyne-style cloud.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelodynePoint {
    /// Position in the cloud's frame, metres.
    pub position: Point3<f32>,
    /// Intensity 0–255.
    pub intensity: f32,
    /// Ring (elevation order).
    pub ring: u16,
    /// Seconds after the scan start.
    pub time: f32,
}

/// A cloud read from or written to a PCD file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PcdCloud {
    /// Acquisition pose (`VIEWPOINT`).
    pub viewpoint: Isometry3<f32>,
    /// The points.
    pub points: Vec<VelodynePoint>,
}

impl PcdCloud {
    /// The cloud of a simulated scan: sensor-frame points, true sensor pose as viewpoint.
    pub fn from_scan(scan: &Scan) -> PcdCloud {
        let points = (0..scan.len())
            .map(|i| VelodynePoint {
                position: scan.points_in_sensor[i],
                intensity: scan.intensity[i],
                ring: u16::from(scan.ring[i]),
                time: scan.time_offset[i],
            })
            .collect();
        PcdCloud {
            viewpoint: scan.world_from_sensor,
            points,
        }
    }

    /// Encodes the cloud as a binary PCD v0.7 file.
    pub fn encode(&self) -> Vec<u8> {
        let t = self.viewpoint.translation.vector;
        let q = self.viewpoint.rotation.quaternion();
        let n = self.points.len();
        let header = format!(
            "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity ring time\nSIZE 4 4 4 4 2 4\nTYPE F F F F U F\nCOUNT 1 1 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT {} {} {} {} {} {} {}\nPOINTS {n}\nDATA binary\n",
            t.x, t.y, t.z, q.w, q.i, q.j, q.k
        );
        let mut out = Vec::with_capacity(header.len() + n * 22);
        out.extend_from_slice(header.as_bytes());
        for p in &self.points {
            for v in [p.position.x, p.position.y, p.position.z, p.intensity] {
                out.extend_from_slice(&v.to_le_bytes());
            }
            out.extend_from_slice(&p.ring.to_le_bytes());
            out.extend_from_slice(&p.time.to_le_bytes());
        }
        out
    }

    /// Writes the cloud atomically (temporary name, then rename).
    pub fn write(&self, path: &Path) -> Result<(), OutputError> {
        Ok(dsgrid_io::temp::write_atomic(path, &self.encode())?)
    }

    /// Reads a PCD file.
    pub fn read(path: &Path) -> Result<PcdCloud, OutputError> {
        let bytes = dsgrid_io::read::input_bytes(path).map_err(OutputError::Read)?;
        PcdCloud::decode(&bytes).map_err(|message| OutputError::Pcd {
            path: path.display().to_string(),
            message,
        })
    }

    /// Decodes PCD bytes (`ascii` or `binary` data).
    pub fn decode(bytes: &[u8]) -> Result<PcdCloud, String> {
        let mut header = Header::default();
        let mut pos = 0;
        let mut line_no = 0;
        let data_kind = loop {
            let end = bytes[pos..]
                .iter()
                .position(|&b| b == b'\n')
                .ok_or_else(|| {
                    format!("header ends before the DATA line (line {})", line_no + 1)
                })?;
            let line = std::str::from_utf8(&bytes[pos..pos + end])
                .map_err(|_| format!("line {}: header is not text", line_no + 1))?
                .trim();
            pos += end + 1;
            line_no += 1;
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut words = line.split_whitespace();
            let key = words.next().unwrap_or_default().to_ascii_uppercase();
            let rest: Vec<&str> = words.collect();
            if key == "DATA" {
                break rest
                    .first()
                    .map(|s| s.to_ascii_lowercase())
                    .unwrap_or_default();
            }
            header
                .set(&key, &rest)
                .map_err(|e| format!("line {line_no}: {e}"))?;
        };
        let layout = header.layout()?;
        let columns = match data_kind.as_str() {
            "binary" => layout.binary(&bytes[pos..], header.points)?,
            "ascii" => layout.ascii(&bytes[pos..], header.points)?,
            other => {
                return Err(format!(
                    "DATA {other:?} is not supported (expected ascii or binary)"
                ))
            }
        };
        let col = |name: &str| layout.names.iter().position(|n| n == name);
        let (x, y, z) = match (col("x"), col("y"), col("z")) {
            (Some(x), Some(y), Some(z)) => (x, y, z),
            _ => return Err("FIELDS must include x, y and z".into()),
        };
        let get = |c: Option<usize>, i: usize| c.map_or(0.0, |c| columns[c][i]);
        let (ci, cr, ct) = (col("intensity"), col("ring"), col("time"));
        let points = (0..header.points)
            .map(|i| VelodynePoint {
                position: Point3::new(
                    columns[x][i] as f32,
                    columns[y][i] as f32,
                    columns[z][i] as f32,
                ),
                intensity: get(ci, i) as f32,
                ring: get(cr, i) as u16,
                time: get(ct, i) as f32,
            })
            .collect();
        Ok(PcdCloud {
            viewpoint: header.viewpoint,
            points,
        })
    }
}

#[derive(Debug, Default)]
struct Header {
    fields: Vec<String>,
    sizes: Vec<usize>,
    types: Vec<char>,
    counts: Vec<usize>,
    width: usize,
    height: usize,
    points: usize,
    viewpoint: Isometry3<f32>,
}

fn numbers<T: std::str::FromStr>(key: &str, rest: &[&str]) -> Result<Vec<T>, String> {
    rest.iter()
        .map(|w| {
            w.parse::<T>()
                .map_err(|_| format!("{key}: {w:?} is not a valid number"))
        })
        .collect()
}

fn single(key: &str, rest: &[&str]) -> Result<usize, String> {
    match numbers::<usize>(key, rest)?.as_slice() {
        [v] => Ok(*v),
        _ => Err(format!("{key}: expected one number")),
    }
}

impl Header {
    fn set(&mut self, key: &str, rest: &[&str]) -> Result<(), String> {
        match key {
            "VERSION" => {}
            "FIELDS" => self.fields = rest.iter().map(|s| s.to_string()).collect(),
            "SIZE" => self.sizes = numbers(key, rest)?,
            "TYPE" => {
                self.types = rest
                    .iter()
                    .map(|t| match *t {
                        "F" | "I" | "U" => Ok(t.chars().next().unwrap_or('F')),
                        other => Err(format!("TYPE: {other:?} is not F, I or U")),
                    })
                    .collect::<Result<_, _>>()?
            }
            "COUNT" => self.counts = numbers(key, rest)?,
            "WIDTH" => self.width = single(key, rest)?,
            "HEIGHT" => self.height = single(key, rest)?,
            "POINTS" => self.points = single(key, rest)?,
            "VIEWPOINT" => {
                let v: Vec<f32> = numbers(key, rest)?;
                if v.len() != 7 {
                    return Err("VIEWPOINT: expected 7 numbers tx ty tz qw qx qy qz".into());
                }
                let q = Quaternion::new(v[3], v[4], v[5], v[6]);
                if q.norm().is_nan() || q.norm() <= 1e-6 {
                    return Err("VIEWPOINT: the quaternion has zero length".into());
                }
                self.viewpoint = Isometry3::from_parts(
                    Translation3::new(v[0], v[1], v[2]),
                    UnitQuaternion::from_quaternion(q),
                );
            }
            other => return Err(format!("unknown header key {other:?}")),
        }
        Ok(())
    }

    fn layout(&self) -> Result<Layout, String> {
        let n = self.fields.len();
        if n == 0 {
            return Err("no FIELDS line".into());
        }
        if self.sizes.len() != n || self.types.len() != n {
            return Err(format!(
                "FIELDS names {n} fields but SIZE has {} and TYPE {}",
                self.sizes.len(),
                self.types.len()
            ));
        }
        let counts = if self.counts.is_empty() {
            vec![1; n]
        } else {
            self.counts.clone()
        };
        if counts.len() != n {
            return Err(format!(
                "FIELDS names {n} fields but COUNT has {}",
                counts.len()
            ));
        }
        if let Some(i) = counts.iter().position(|&c| c == 0 || c > 65_536) {
            return Err(format!(
                "COUNT of field {}: expected 1..=65536, found {}",
                self.fields[i], counts[i]
            ));
        }
        if self.points != self.width.saturating_mul(self.height.max(1)) && self.width != 0 {
            return Err(format!(
                "POINTS {} differs from WIDTH × HEIGHT = {} × {}",
                self.points, self.width, self.height
            ));
        }
        let mut kinds = Vec::new();
        for (i, &count) in counts.iter().enumerate() {
            let kind = match (self.types[i], self.sizes[i]) {
                ('F', 4) => Kind::F32,
                ('F', 8) => Kind::F64,
                ('U', 1) => Kind::U8,
                ('U', 2) => Kind::U16,
                ('U', 4) => Kind::U32,
                ('I', 1) => Kind::I8,
                ('I', 2) => Kind::I16,
                ('I', 4) => Kind::I32,
                (t, s) => {
                    return Err(format!(
                        "field {}: TYPE {t} with SIZE {s} is not supported",
                        self.fields[i]
                    ))
                }
            };
            kinds.push((kind, count));
        }
        Ok(Layout {
            names: self.fields.clone(),
            kinds,
        })
    }
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    F32,
    F64,
    U8,
    U16,
    U32,
    I8,
    I16,
    I32,
}

impl Kind {
    fn size(self) -> usize {
        match self {
            Kind::U8 | Kind::I8 => 1,
            Kind::U16 | Kind::I16 => 2,
            Kind::F32 | Kind::U32 | Kind::I32 => 4,
            Kind::F64 => 8,
        }
    }

    fn read(self, b: &[u8]) -> f64 {
        match self {
            Kind::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Kind::F64 => f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]),
            Kind::U8 => f64::from(b[0]),
            Kind::I8 => f64::from(b[0] as i8),
            Kind::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            Kind::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            Kind::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Kind::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        }
    }
}

struct Layout {
    names: Vec<String>,
    kinds: Vec<(Kind, usize)>,
}

impl Layout {
    fn stride(&self) -> usize {
        self.kinds.iter().map(|(k, c)| k.size() * c).sum()
    }

    /// One column per field (the first element of multi-count fields).
    fn binary(&self, data: &[u8], points: usize) -> Result<Vec<Vec<f64>>, String> {
        let stride = self.stride();
        let need = stride
            .checked_mul(points)
            .ok_or_else(|| format!("POINTS {points} is too large"))?;
        if data.len() < need {
            return Err(format!(
                "binary data holds {} bytes but {points} points of {stride} bytes need {need}",
                data.len()
            ));
        }
        let mut columns = vec![Vec::with_capacity(points); self.kinds.len()];
        for p in 0..points {
            let mut off = p * stride;
            for (f, (kind, count)) in self.kinds.iter().enumerate() {
                columns[f].push(kind.read(&data[off..]));
                off += kind.size() * count;
            }
        }
        Ok(columns)
    }

    fn ascii(&self, data: &[u8], points: usize) -> Result<Vec<Vec<f64>>, String> {
        let text = std::str::from_utf8(data).map_err(|_| "ascii data is not text".to_string())?;
        let mut columns = vec![Vec::with_capacity(points.min(1 << 20)); self.kinds.len()];
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        for p in 0..points {
            let line = lines
                .next()
                .ok_or_else(|| format!("ascii data ends after {p} of {points} points"))?;
            let values: Vec<&str> = line.split_whitespace().collect();
            let mut k = 0;
            for (f, (_, count)) in self.kinds.iter().enumerate() {
                let w = values
                    .get(k)
                    .ok_or_else(|| format!("point {p}: too few values"))?;
                let v: f64 = w
                    .parse()
                    .map_err(|_| format!("point {p}: {w:?} is not a number"))?;
                columns[f].push(v);
                k += count;
            }
        }
        Ok(columns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_hand_written_ascii_file() {
        let text = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity ring time\nSIZE 4 4 4 4 2 4\nTYPE F F F F U F\nCOUNT 1 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 1 2 3 1 0 0 0\nPOINTS 2\nDATA ascii\n1.5 -2 0.25 7 3 0.01\n4 5 6 255 15 0.09\n";
        let c = PcdCloud::decode(text.as_bytes()).unwrap();
        assert_eq!(c.points.len(), 2);
        assert_eq!(c.points[0].position, Point3::new(1.5, -2.0, 0.25));
        assert_eq!(c.points[1].ring, 15);
        assert_eq!(c.points[1].intensity, 255.0);
        assert!((c.points[1].time - 0.09).abs() < 1e-7);
        assert_eq!(c.viewpoint.translation.vector.z, 3.0);
    }

    #[test]
    fn binary_header_is_the_velodyne_layout() {
        let cloud = PcdCloud {
            viewpoint: Isometry3::identity(),
            points: vec![VelodynePoint::default(); 3],
        };
        let bytes = cloud.encode();
        let text = String::from_utf8_lossy(&bytes);
        assert!(
            text.contains("FIELDS x y z intensity ring time\nSIZE 4 4 4 4 2 4\nTYPE F F F F U F\n")
        );
        assert!(text.contains("VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA binary\n"));
        let header_len = text.find("DATA binary\n").unwrap() + "DATA binary\n".len();
        assert_eq!(bytes.len() - header_len, 3 * 22);
    }

    #[test]
    fn truncated_and_garbage_files_are_errors() {
        assert!(PcdCloud::decode(b"").is_err());
        assert!(PcdCloud::decode(b"\x00\xff\x10garbage").is_err());
        let cloud = PcdCloud {
            viewpoint: Isometry3::identity(),
            points: vec![VelodynePoint::default(); 4],
        };
        let bytes = cloud.encode();
        let err = PcdCloud::decode(&bytes[..bytes.len() - 5]).unwrap_err();
        assert!(err.contains("need"), "{err}");
    }
}
