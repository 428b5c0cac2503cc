//! A VLP-16 capture read back as revolutions: the data packets of a pcap file decoded into
//! returns ([`crate::vlp16::DataPacket::returns`]) and cut into scans where the azimuth wraps
//! through the sensor's front (0°), as the sensor's own revolutions are counted. Position
//! packets (port 8308) are skipped; frames that are not UDP, datagrams to other ports and a
//! cut-off last record are counted and reported, not fatal; a data packet of another product
//! or with a corrupt block is an error naming its record number and byte offset in the file.

use crate::pcap::{PcapError, PcapReader, HEADERS};
use crate::vlp16::{DataPacket, PacketError, Return, ReturnChoice, DATA_PORT, PACKET_BYTES};

/// UDP port of the VLP-16's position (GPS) packets.
pub const POSITION_PORT: u16 = 8308;

/// The revolutions of one sensor's capture.
#[derive(Debug, Clone, Default)]
pub struct Vlp16Capture {
    /// The scans, each the returns of one revolution in firing order. The first and last
    /// may be partial revolutions.
    pub scans: Vec<Vec<Return>>,
    /// Per scan, the firing time of its first return in µs after the Unix epoch: the packet
    /// timestamp (µs past the hour) placed in the hour of the packet's capture time.
    pub scan_start_us: Vec<f64>,
    /// Data packets decoded.
    pub packets: usize,
    /// Position packets skipped.
    pub position_packets: usize,
    /// Frames that were not IPv4/UDP, or datagrams to other ports, skipped.
    pub foreign: usize,
    /// Whether the capture's last record was cut short.
    pub truncated: bool,
    /// The return-mode byte of the first data packet (0x37 strongest, 0x38 last, 0x39 dual).
    pub return_mode: Option<u8>,
}

/// Why a capture cannot be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CaptureError {
    /// Not a pcap of Ethernet frames.
    Pcap(PcapError),
    /// A data packet that is not a VLP-16's.
    Packet {
        /// Record number of the packet in the file, from 0.
        record: usize,
        /// Byte offset in the file of what is wrong (the packet's start for a length).
        offset: usize,
        /// What is wrong.
        error: PacketError,
    },
}

impl std::fmt::Display for CaptureError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CaptureError::Pcap(e) => e.fmt(f),
            CaptureError::Packet {
                record,
                offset,
                error,
            } => write!(f, "packet {record} (byte {offset}): {error}"),
        }
    }
}

impl std::error::Error for CaptureError {}

/// Reads a capture held in memory; only datagrams from `source` (if given) are read, and of
/// dual-return packets the returns `choice` selects.
pub fn read_vlp16(
    bytes: &[u8],
    source: Option<[u8; 4]>,
    choice: ReturnChoice,
) -> Result<Vlp16Capture, CaptureError> {
    let mut reader = PcapReader::new(bytes).map_err(CaptureError::Pcap)?;
    let mut out = Vlp16Capture::default();
    let mut scan: Vec<Return> = Vec::new();
    let mut previous: Option<f32> = None;
    let mut decoded = Vec::new();
    while let Some(d) = reader.next_datagram() {
        if source.is_some_and(|s| s != d.source) {
            out.foreign += 1;
            continue;
        }
        match d.port {
            POSITION_PORT => {
                out.position_packets += 1;
                continue;
            }
            DATA_PORT => {}
            _ => {
                out.foreign += 1;
                continue;
            }
        }
        // The payload starts after the record header and the frame's headers.
        let payload_at = d.offset + 16 + HEADERS;
        let packet = DataPacket::decode(d.payload).map_err(|error| {
            let offset = match &error {
                PacketError::Flag { offset, .. } => payload_at + offset,
                PacketError::Azimuth { block, .. } => payload_at + block * 100 + 2,
                PacketError::Product(_) => payload_at + PACKET_BYTES - 1,
                PacketError::ReturnMode(_) => payload_at + PACKET_BYTES - 2,
                PacketError::Length(_) => payload_at,
            };
            CaptureError::Packet {
                record: d.record,
                offset,
                error,
            }
        })?;
        out.packets += 1;
        // The hour of the capture time that is nearest the packet's own timestamp.
        let hour = 3_600_000_000u64;
        let toh = u64::from(packet.timestamp_us);
        let mut base = d.time_us - d.time_us % hour;
        if base + toh > d.time_us + hour / 2 {
            base = base.saturating_sub(hour);
        } else if base + toh + hour / 2 < d.time_us {
            base += hour;
        }
        let to_unix = |toh_us: f64| base as f64 + toh_us;
        decoded.clear();
        packet.returns_of(choice, &mut decoded);
        out.return_mode.get_or_insert(packet.return_mode);
        // A revolution ends where the clockwise azimuth (Velodyne's, 0 at the front) wraps
        // back through 0; every packet's first block tells it even without returns.
        let clockwise = |ccw: f32| (std::f32::consts::TAU - ccw) % std::f32::consts::TAU;
        let wraps = |previous: Option<f32>, cw: f32| {
            previous.is_some_and(|p| cw + std::f32::consts::PI < p)
        };
        for r in decoded.iter().copied() {
            let cw = clockwise(r.azimuth);
            if wraps(previous, cw) && !scan.is_empty() {
                let capacity = scan.len() + scan.len() / 8;
                out.scans
                    .push(std::mem::replace(&mut scan, Vec::with_capacity(capacity)));
            }
            previous = Some(cw);
            if scan.is_empty() {
                out.scan_start_us.push(to_unix(r.time_us));
            }
            scan.push(r);
        }
        if decoded.is_empty() {
            let cw = (f32::from(packet.blocks[0].azimuth) / 100.0).to_radians();
            if wraps(previous, cw) && !scan.is_empty() {
                out.scans.push(std::mem::take(&mut scan));
            }
            previous = Some(cw);
        }
    }
    if !scan.is_empty() {
        out.scans.push(scan);
    }
    out.foreign += reader.foreign;
    out.truncated = reader.truncated;
    Ok(out)
}
