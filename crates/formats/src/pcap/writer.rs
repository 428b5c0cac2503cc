//! Writing a classic pcap file of IPv4/UDP datagrams.

use std::io::{self, Write};

use super::frame::{ipv4_checksum, LINKTYPE_ETHERNET};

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
