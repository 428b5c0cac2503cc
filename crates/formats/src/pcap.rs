//! Classic libpcap capture files (the format of `tcpdump -w`; "pcap" for VeloView and
//! velodyne_decoder) of Ethernet frames carrying IPv4/UDP datagrams.
//!
//! A file is a 24-byte global header (magic 0xA1B2C3D4 little-endian: µs timestamps;
//! version 2.4; snap length; link type 1, Ethernet) and records of a 16-byte header (capture
//! time in s and µs, captured and original length) followed by the frame: a 14-byte
//! Ethernet header (destination, source MAC, ethertype 0x0800), a 20-byte IPv4 header (with
//! its checksum), an 8-byte UDP header (checksum 0: none, which IPv4 allows) and the payload.

use std::io::{self, Write};

/// Link type of Ethernet frames.
pub const LINKTYPE_ETHERNET: u32 = 1;
/// Bytes before the UDP payload in a frame: Ethernet 14 + IPv4 20 + UDP 8.
pub const HEADERS: usize = 42;

/// Where a datagram comes from and goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Endpoint {
    /// Source MAC address.
    pub mac: [u8; 6],
    /// Source IPv4 address.
    pub ip: [u8; 4],
    /// Source UDP port.
    pub port: u16,
}

/// Writes a capture file record by record.
pub struct PcapWriter<W: Write> {
    out: W,
    /// IPv4 identification field, counted up per datagram.
    id: u16,
}

impl<W: Write> PcapWriter<W> {
    /// Writes the global header.
    pub fn new(mut out: W) -> io::Result<PcapWriter<W>> {
        out.write_all(&0xA1B2_C3D4u32.to_le_bytes())?;
        out.write_all(&2u16.to_le_bytes())?;
        out.write_all(&4u16.to_le_bytes())?;
        out.write_all(&0i32.to_le_bytes())?; // GMT offset
        out.write_all(&0u32.to_le_bytes())?; // timestamp accuracy
        out.write_all(&65_535u32.to_le_bytes())?; // snap length
        out.write_all(&LINKTYPE_ETHERNET.to_le_bytes())?;
        Ok(PcapWriter { out, id: 0 })
    }

    /// Writes one UDP datagram from `from` to the broadcast address, port `to_port`, captured
    /// at `time_us` µs after the Unix epoch.
    pub fn write_udp(
        &mut self,
        time_us: u64,
        from: &Endpoint,
        to_port: u16,
        payload: &[u8],
    ) -> io::Result<()> {
        let udp_len = 8 + payload.len();
        let ip_len = 20 + udp_len;
        let frame_len = 14 + ip_len;
        let mut frame = Vec::with_capacity(frame_len);
        frame.extend_from_slice(&[0xFF; 6]); // broadcast
        frame.extend_from_slice(&from.mac);
        frame.extend_from_slice(&0x0800u16.to_be_bytes());
        let mut ip = [0u8; 20];
        ip[0] = 0x45; // IPv4, 5 words of header
        ip[2..4].copy_from_slice(&(ip_len as u16).to_be_bytes());
        ip[4..6].copy_from_slice(&self.id.to_be_bytes());
        ip[6] = 0x40; // don't fragment
        ip[8] = 64; // TTL
        ip[9] = 17; // UDP
        ip[12..16].copy_from_slice(&from.ip);
        ip[16..20].copy_from_slice(&[255, 255, 255, 255]);
        let sum = ipv4_checksum(&ip);
        ip[10..12].copy_from_slice(&sum.to_be_bytes());
        frame.extend_from_slice(&ip);
        frame.extend_from_slice(&from.port.to_be_bytes());
        frame.extend_from_slice(&to_port.to_be_bytes());
        frame.extend_from_slice(&(udp_len as u16).to_be_bytes());
        frame.extend_from_slice(&0u16.to_be_bytes());
        frame.extend_from_slice(payload);
        self.id = self.id.wrapping_add(1);
        let (s, us) = (time_us / 1_000_000, time_us % 1_000_000);
        self.out.write_all(&(s as u32).to_le_bytes())?;
        self.out.write_all(&(us as u32).to_le_bytes())?;
        self.out.write_all(&(frame.len() as u32).to_le_bytes())?;
        self.out.write_all(&(frame.len() as u32).to_le_bytes())?;
        self.out.write_all(&frame)
    }

    /// The underlying writer, flushed.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// The ones'-complement checksum of an IPv4 header (its checksum field zero).
pub fn ipv4_checksum(header: &[u8; 20]) -> u16 {
    let mut sum: u32 = header
        .chunks(2)
        .map(|w| u32::from(u16::from_be_bytes([w[0], w[1]])))
        .sum();
    while sum > 0xFFFF {
        sum = (sum & 0xFFFF) + (sum >> 16);
    }
    !(sum as u16)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_record_layout() {
        let mut w = PcapWriter::new(Vec::new()).unwrap();
        let from = Endpoint {
            mac: [0x60, 0x76, 0x88, 0, 0, 1],
            ip: [192, 168, 1, 201],
            port: 2368,
        };
        w.write_udp(1_767_225_600_123_456, &from, 2368, &[1, 2, 3])
            .unwrap();
        let b = w.finish().unwrap();
        assert_eq!(b[..4], [0xD4, 0xC3, 0xB2, 0xA1]);
        assert_eq!(b[20..24], [1, 0, 0, 0]);
        // Record header: seconds, µs, lengths 45 = 42 + 3.
        assert_eq!(
            u32::from_le_bytes(b[24..28].try_into().unwrap()),
            1_767_225_600
        );
        assert_eq!(u32::from_le_bytes(b[28..32].try_into().unwrap()), 123_456);
        assert_eq!(u32::from_le_bytes(b[32..36].try_into().unwrap()), 45);
        let frame = &b[40..];
        assert_eq!(frame.len(), 45);
        assert_eq!(frame[12..14], [0x08, 0x00]);
        // The IPv4 header sums to 0xFFFF with its checksum in place.
        let ip: [u8; 20] = frame[14..34].try_into().unwrap();
        let mut sum: u32 = ip
            .chunks(2)
            .map(|w| u32::from(u16::from_be_bytes([w[0], w[1]])))
            .sum();
        while sum > 0xFFFF {
            sum = (sum & 0xFFFF) + (sum >> 16);
        }
        assert_eq!(sum, 0xFFFF);
        assert_eq!(ip[12..16], [192, 168, 1, 201]);
        // UDP: ports 2368 → 2368, length 11, then the payload.
        assert_eq!(frame[34..40], [0x09, 0x40, 0x09, 0x40, 0, 11]);
        assert_eq!(frame[42..], [1, 2, 3]);
        // A known checksum (RFC 1071 example header).
        let h = [
            0x45, 0x00, 0x00, 0x73, 0x00, 0x00, 0x40, 0x00, 0x40, 0x11, 0, 0, 0xC0, 0xA8, 0x00,
            0x01, 0xC0, 0xA8, 0x00, 0xC7,
        ];
        assert_eq!(ipv4_checksum(&h), 0xB861);
    }
}
