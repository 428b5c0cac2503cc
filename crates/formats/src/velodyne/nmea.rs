//! The NMEA sentence of a Velodyne position packet (UDP port 8308, 512 bytes): the GPS
//! receiver's `$GPRMC` ("recommended minimum": time, fix, position, speed over ground,
//! course) copied into the packet as ASCII (VLP-16 manual §9.4: from byte 206; the
//! HDL-32E's at the same place). The sentence is found by its `$GPRMC` or `$GNRMC` start
//! wherever it is, ends at its `*hh` checksum (the XOR of the bytes between `$` and `*`),
//! and is refused when the checksum disagrees.
//!
//! `$GPRMC,hhmmss.ss,A,ddmm.mmmm,N,dddmm.mmmm,E,speed_kn,course_deg,ddmmyy,mag,E*hh`

/// One `$GPRMC` sentence.
#[derive(Debug, Clone, PartialEq)]
pub struct Rmc {
    /// UTC time of day of the fix, seconds.
    pub time_of_day_s: f64,
    /// Whether the receiver had a fix (status `A`, not `V`).
    pub valid: bool,
    /// Latitude, degrees north (NaN when empty).
    pub latitude_deg: f64,
    /// Longitude, degrees east (NaN when empty).
    pub longitude_deg: f64,
    /// Speed over ground, m/s (from knots; NaN when empty).
    pub speed_mps: f64,
    /// Course over ground, degrees clockwise from true north (NaN when empty).
    pub course_deg: f64,
    /// Date as (year, month, day), if given (two-digit years 80–99 are 1980–1999).
    pub date: Option<(u16, u8, u8)>,
}

/// Metres per second in a knot.
pub const KNOT_MPS: f64 = 1852.0 / 3600.0;

/// The `$GPRMC` sentence in a position packet's payload: `None` where there is none, an
/// error where one is there but cannot be read.
pub fn find_rmc(payload: &[u8]) -> Option<Result<Rmc, String>> {
    let start = payload
        .windows(6)
        .position(|w| w == b"$GPRMC" || w == b"$GNRMC")?;
    let rest = &payload[start..];
    let end = rest
        .iter()
        .position(|&b| b == b'\r' || b == b'\n' || b == 0)
        .unwrap_or(rest.len());
    Some(parse_rmc(&rest[..end]))
}

/// Parses one sentence, `$GPRMC,…*hh`.
pub fn parse_rmc(sentence: &[u8]) -> Result<Rmc, String> {
    let text =
        std::str::from_utf8(sentence).map_err(|_| "the sentence is not ASCII".to_string())?;
    let (body, sum) = text
        .strip_prefix('$')
        .and_then(|t| t.split_once('*'))
        .ok_or_else(|| format!("{text:?}: expected $…*hh"))?;
    let expected = u8::from_str_radix(sum.get(..2).unwrap_or(sum), 16)
        .map_err(|_| format!("{text:?}: checksum {sum:?} is not two hex digits"))?;
    let actual = body.bytes().fold(0u8, |a, b| a ^ b);
    if actual != expected {
        return Err(format!(
            "{text:?}: checksum 0x{expected:02X}, the sentence sums to 0x{actual:02X}"
        ));
    }
    let f: Vec<&str> = body.split(',').collect();
    if f.len() < 10 {
        return Err(format!(
            "{text:?}: {} fields, expected at least 10",
            f.len()
        ));
    }
    let num = |s: &str, what: &str| -> Result<f64, String> {
        if s.is_empty() {
            Ok(f64::NAN)
        } else {
            s.parse::<f64>()
                .map_err(|_| format!("{text:?}: {what} {s:?} is not a number"))
        }
    };
    let time = f[1];
    let time_of_day_s = if time.len() >= 6 {
        let h = num(&time[0..2], "hours")?;
        let m = num(&time[2..4], "minutes")?;
        let s = num(&time[4..], "seconds")?;
        h * 3600.0 + m * 60.0 + s
    } else {
        return Err(format!("{text:?}: time {time:?}, expected hhmmss"));
    };
    // ddmm.mmmm / dddmm.mmmm with a hemisphere letter.
    let angle = |v: &str, hemisphere: &str, degree_digits: usize, what: &str| {
        if v.len() < degree_digits {
            return num(v, what);
        }
        let deg = num(&v[..degree_digits], what)?;
        let min = num(&v[degree_digits..], what)?;
        let sign = if matches!(hemisphere, "S" | "W") {
            -1.0
        } else {
            1.0
        };
        Ok::<f64, String>(sign * (deg + min / 60.0))
    };
    let date = f[9];
    let date = (date.len() == 6)
        .then(|| {
            let d: u8 = date[0..2].parse().ok()?;
            let m: u8 = date[2..4].parse().ok()?;
            let y: u16 = date[4..6].parse().ok()?;
            Some((if y < 80 { 2000 + y } else { 1900 + y }, m, d))
        })
        .flatten();
    Ok(Rmc {
        time_of_day_s,
        valid: f[2] == "A",
        latitude_deg: angle(f[3], f[4], 2, "latitude")?,
        longitude_deg: angle(f[5], f[6], 3, "longitude")?,
        speed_mps: num(f[7], "speed")? * KNOT_MPS,
        course_deg: num(f[8], "course")?,
        date,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sentence_and_its_checksum() {
        // The NMEA standard's example sentence.
        let s = b"$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A";
        let r = parse_rmc(s).unwrap();
        assert_eq!(r.time_of_day_s, 12.0 * 3600.0 + 35.0 * 60.0 + 19.0);
        assert!(r.valid);
        assert!((r.latitude_deg - (48.0 + 7.038 / 60.0)).abs() < 1e-12);
        assert!((r.longitude_deg - (11.0 + 31.0 / 60.0)).abs() < 1e-12);
        assert!((r.speed_mps - 22.4 * 1852.0 / 3600.0).abs() < 1e-12);
        assert_eq!(r.course_deg, 84.4);
        assert_eq!(r.date, Some((1994, 3, 23)));
        // In a packet: found after the binary part, ended by CR LF.
        let mut packet = vec![0u8; 512];
        packet[206..206 + s.len()].copy_from_slice(s);
        packet[206 + s.len()..208 + s.len()].copy_from_slice(b"\r\n");
        assert_eq!(find_rmc(&packet), Some(Ok(r)));
        assert_eq!(find_rmc(&[0u8; 512]), None);
        // A changed byte: refused by its checksum; a void fix with empty fields reads NaN.
        let mut bad = s.to_vec();
        bad[20] = b'9';
        assert!(parse_rmc(&bad).unwrap_err().contains("checksum 0x6A"));
        let body = "GPRMC,000001,V,,,,,,,010126,,";
        let sum = body.bytes().fold(0u8, |a, b| a ^ b);
        let void = parse_rmc(format!("${body}*{sum:02X}").as_bytes()).unwrap();
        assert!(!void.valid && void.speed_mps.is_nan() && void.latitude_deg.is_nan());
        assert!((void.time_of_day_s - 1.0).abs() < 1e-12);
    }
}
