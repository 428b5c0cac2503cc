//! What a capture holds, whichever container: the datagram read with its place in the
//! file, the container format, why bytes are not a capture, and the Ethernet/IPv4/UDP
//! framing of a record (read, and the IPv4 checksum a writer needs).

/// Link type of Ethernet frames.
pub const LINKTYPE_ETHERNET: u32 = 1;
/// Bytes before the UDP payload in a frame: Ethernet 14 + IPv4 20 + UDP 8.
pub const HEADERS: usize = 42;

/// A UDP datagram read from a capture.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Datagram<'a> {
    /// Record number in the file, from 0.
    pub record: usize,
    /// Byte offset of the record header (pcapng: the block) in the file.
    pub offset: usize,
    /// Byte offset of the UDP payload in the file.
    pub payload_offset: usize,
    /// Capture time, µs after the Unix epoch.
    pub time_us: u64,
    /// Source IPv4 address.
    pub source: [u8; 4],
    /// Destination UDP port.
    pub port: u16,
    /// The payload.
    pub payload: &'a [u8],
}

/// Why bytes are not a pcap file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PcapError {
    /// The file is shorter than a global header or its magic number is unknown.
    NotPcap(String),
    /// A link type other than Ethernet.
    LinkType(u32),
    /// The file could not be read ([`PcapStream`](crate::pcap::PcapStream)): where, and the system's reason.
    Read(String),
}

impl std::fmt::Display for PcapError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PcapError::NotPcap(why) => write!(f, "not a pcap capture: {why}"),
            PcapError::LinkType(t) => {
                write!(f, "link type {t}, expected 1 (Ethernet)")
            }
            PcapError::Read(why) => f.write_str(why),
        }
    }
}

impl std::error::Error for PcapError {}

/// Which of the two container formats a capture is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CaptureFormat {
    /// Classic libpcap.
    Pcap,
    /// pcapng.
    PcapNg,
}

/// (source address, destination port, payload, the payload's offset in the frame) of an
/// Ethernet frame holding an unfragmented IPv4/UDP datagram.
pub(super) fn udp(frame: &[u8]) -> Option<([u8; 4], u16, &[u8], usize)> {
    let mut o = 12;
    let mut ethertype = u16::from_be_bytes([*frame.get(o)?, *frame.get(o + 1)?]);
    while ethertype == 0x8100 {
        o += 4; // 802.1Q tag
        ethertype = u16::from_be_bytes([*frame.get(o)?, *frame.get(o + 1)?]);
    }
    if ethertype != 0x0800 {
        return None;
    }
    let ip = frame.get(o + 2..)?;
    let ihl = usize::from(*ip.first()? & 0x0F) * 4;
    if *ip.first()? >> 4 != 4 || ihl < 20 || ip.len() < ihl + 8 || ip[9] != 17 {
        return None;
    }
    let fragment = u16::from_be_bytes([ip[6], ip[7]]) & 0x3FFF;
    if fragment != 0 {
        return None;
    }
    let source = [ip[12], ip[13], ip[14], ip[15]];
    let udp = &ip[ihl..];
    let port = u16::from_be_bytes([udp[2], udp[3]]);
    let len = usize::from(u16::from_be_bytes([udp[4], udp[5]]));
    let payload = udp.get(8..len.max(8))?;
    Some((source, port, payload, o + 2 + ihl + 8))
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
