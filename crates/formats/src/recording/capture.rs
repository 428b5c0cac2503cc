//! What reading a capture is asked for and what it gives: the options, the revolutions
//! with what was skipped, the errors that name record and byte.

use crate::pcap::{CaptureFormat, Damage, PcapError};
use crate::timeline::Fate;
use crate::velodyne::nmea::Rmc;
use crate::velodyne::{Model, PacketError, Return, ReturnChoice};

/// UDP port of the data packets.
pub const DATA_PORT: u16 = 2368;
/// UDP port of the position (GPS) packets.
pub const POSITION_PORT: u16 = 8308;
/// Data packets whose timestamps time the capture for the model detection.
pub const TIMED_PACKETS: usize = 2_000;
/// A gap of more than this many packet periods ends a scan (a few lost packets do not; a
/// bag that keeps only part of each revolution, or a capture paused, does).
pub const SCAN_GAP_PERIODS: f64 = 10.0;
/// A sensor clock further than this from the capture's is taken as free-running, and the
/// scans are timed on the capture's clock, µs (within it, as synchronised — by GPS or PTP —
/// and kept: the sensor's own time is the more precise).
pub const CLOCK_SYNC_US: i64 = 1_000_000;
/// Skipped packets whose reason a capture keeps (all are counted).
pub const KEPT_REASONS: usize = 10;

/// How to read a capture.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReadOptions {
    /// Only the datagrams from this IPv4 source (default: all).
    pub source: Option<[u8; 4]>,
    /// Of dual-return packets, which returns.
    pub choice: ReturnChoice,
    /// The model, where the file says it (default: detected). It is refused where both the
    /// product id and the packets' timing name another model, unless `force_model`.
    pub model: Option<Model>,
    /// Obey `model` even where the packets contradict it (with [`Capture::model_warning`]).
    pub force_model: bool,
    /// Refuse the first damaged record, corrupt packet or packet out of line with the
    /// others' timestamps instead of skipping it.
    pub strict: bool,
}

/// A position packet's sentence with the packet's capture time.
#[derive(Debug, Clone, PartialEq)]
pub struct Position {
    /// Capture time of the packet, µs after the Unix epoch.
    pub capture_us: u64,
    /// The sentence.
    pub rmc: Rmc,
}

/// A packet left out, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Skipped {
    /// Record number in the file, from 0.
    pub record: usize,
    /// Byte offset in the file of what is wrong.
    pub offset: usize,
    /// What is wrong.
    pub reason: String,
}

/// The revolutions of one sensor's capture, and what was read around them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Capture {
    /// The scans, each the returns of one revolution in firing order. The first and last
    /// may be partial revolutions, and so may those a long gap cuts.
    pub scans: Vec<Vec<Return>>,
    /// Per scan, the firing time of its first return in µs after the Unix epoch: the packet
    /// timestamp (µs past the hour) placed in the hour of the packet's capture time.
    pub scan_start_us: Vec<f64>,
    /// Revolutions read (those in `scans`, or taken one at a time from [`Scans`](crate::recording::Scans)).
    pub revolutions: usize,
    /// Their returns.
    pub returns: usize,
    /// The model the packets were decoded as.
    pub model: Model,
    /// Why that model.
    pub model_reason: String,
    /// Where a forced model was obeyed against the packets: what they say.
    pub model_warning: Option<String>,
    /// pcap or pcapng (`None` for the packets of a bag).
    pub format: Option<CaptureFormat>,
    /// For the packets of a bag: the topic, and the number of its messages' first packets
    /// (packet numbers count over the topic; [`Capture::place`] names a message's).
    pub bag: Option<(String, Vec<usize>)>,
    /// Data packets decoded.
    pub packets: usize,
    /// Position packets read.
    pub position_packets: usize,
    /// Their `$GPRMC` sentences, in file order.
    pub positions: Vec<Position>,
    /// Position packets whose sentence could not be read (bad checksum, fields).
    pub bad_sentences: usize,
    /// Frames that were not IPv4/UDP, or datagrams to other ports or sources, skipped.
    pub foreign: usize,
    /// Whether the capture's last record was cut short.
    pub truncated: bool,
    /// µs added to the sensor's clock to time the scans on the capture's: its offset where
    /// it is more than [`CLOCK_SYNC_US`] off (a sensor without GPS counts from power-on), else 0.
    pub clock_shift_us: i64,
    /// The return-mode byte of the first decoded packet (0x37 strongest, 0x38 last, 0x39
    /// dual).
    pub return_mode: Option<u8>,
    /// Corrupt data packets skipped.
    pub corrupt: usize,
    /// Data packets earlier than the one before, skipped.
    pub out_of_order: usize,
    /// Data packets repeating the timestamp of the one beside them, skipped.
    pub duplicated: usize,
    /// Data packets whose timestamps are off the capture clock's line through the packets
    /// around them, past the hour, or ahead of the packets after them, skipped.
    pub implausible_time: usize,
    /// Where record headers were damaged, and the bytes skipped to the next record.
    pub damage: Damage,
    /// Places where packets are missing: the time to the next packet over 1.5 periods.
    pub gaps: usize,
    /// Packets missing in those gaps (each gap's time over the period, less one).
    pub missing: usize,
    /// The first [`KEPT_REASONS`] packets skipped, with their reasons.
    pub skipped: Vec<Skipped>,
}

impl Capture {
    /// Where packet `record` and byte `offset` are: "packet 17 (byte 1287)" in a pcap
    /// (the record and the byte in the file), "message 2, packet 5 (byte 1205 of its
    /// data)" in a bag.
    pub fn place(&self, record: usize, offset: usize) -> String {
        match &self.bag {
            None => format!("packet {record} (byte {offset})"),
            Some((_, firsts)) => {
                let m = firsts.partition_point(|&f| f <= record).saturating_sub(1);
                let k = record - firsts.get(m).copied().unwrap_or(0);
                format!("message {m}, packet {k} (byte {offset} of its data)")
            }
        }
    }

    /// One line per fact a user should know: the model and why, packets read and skipped.
    pub fn summary(&self) -> Vec<String> {
        let mut lines = vec![
            format!(
                "{} {}, read as {} ({})",
                self.packets,
                match (&self.bag, self.format) {
                    (Some((topic, _)), _) => format!("data packets (VelodyneScan on {topic})"),
                    (None, Some(CaptureFormat::PcapNg)) => "data packets (pcapng)".into(),
                    _ => "data packets".into(),
                },
                self.model,
                self.model_reason
            ),
            format!(
                "{} revolutions, {} returns; {} position packets ({} $GPRMC sentences, {} unreadable)",
                self.revolutions,
                self.returns,
                self.position_packets,
                self.positions.len(),
                self.bad_sentences
            ),
        ];
        if self.clock_shift_us != 0 {
            lines.push(format!(
                "the sensor's clock is {:+.3} s from the capture's: scans timed on the capture's clock (shifted {} µs)",
                -self.clock_shift_us as f64 * 1e-6,
                self.clock_shift_us
            ));
        }
        let dropped = self.corrupt + self.out_of_order + self.duplicated + self.implausible_time;
        if dropped + self.gaps + self.foreign + self.damage.places > 0 || self.truncated {
            lines.push(format!(
                "skipped: {} data packets ({} corrupt, {} out of order, {} duplicated, {} with implausible timestamps), {} other frames; {} bytes at {} damaged record headers{}; {} gaps ({} packets missing)",
                dropped,
                self.corrupt,
                self.out_of_order,
                self.duplicated,
                self.implausible_time,
                self.foreign,
                self.damage.bytes,
                self.damage.places,
                if self.truncated { "; a cut-off last record" } else { "" },
                self.gaps,
                self.missing
            ));
        }
        if let Some((record, offset, skipped, why)) = &self.damage.first {
            lines.push(format!(
                "  first damaged header: {}: {why}; {skipped} bytes skipped to the next record",
                self.place(*record, *offset)
            ));
        }
        for s in &self.skipped {
            lines.push(format!(
                "  {}: {}",
                self.place(s.record, s.offset),
                s.reason
            ));
        }
        lines
    }
}

/// Why a capture cannot be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CaptureError {
    /// Not a pcap or pcapng of Ethernet frames.
    Pcap(PcapError),
    /// A data packet refused (strict reading).
    Packet {
        /// Record number of the packet in the file, from 0.
        record: usize,
        /// Byte offset in the file of what is wrong (the packet's start for a length).
        offset: usize,
        /// What is wrong.
        error: PacketError,
    },
    /// A packet out of order (strict reading).
    OutOfOrder {
        /// Record number of the packet in the file, from 0.
        record: usize,
        /// Byte offset of its timestamp in the file.
        offset: usize,
        /// How much earlier than the packet before, µs.
        earlier_us: u64,
    },
    /// A packet whose timestamp is out of line with the packets around it (strict reading).
    Timing {
        /// Record number of the packet in the file, from 0.
        record: usize,
        /// Byte offset of its timestamp in the file.
        offset: usize,
        /// What is wrong with it.
        fate: Fate,
    },
    /// A damaged record header (strict reading).
    Damaged {
        /// Record number of the damaged record, from 0.
        record: usize,
        /// Byte offset of its header in the file.
        offset: usize,
        /// Bytes to the next record that could be read.
        skipped: usize,
        /// What is wrong.
        why: String,
    },
    /// The model cannot be told.
    Model(String),
    /// A packet of a bag refused (strict reading): where, and why.
    Bag(String),
}

impl CaptureError {
    /// A packet's fault (corrupt, out of order, timing): its record, its byte offset and
    /// what is wrong; None for the other errors.
    pub fn packet_fault(&self) -> Option<(usize, usize, String)> {
        match self {
            CaptureError::Packet {
                record,
                offset,
                error,
            } => Some((*record, *offset, error.to_string())),
            CaptureError::OutOfOrder {
                record,
                offset,
                earlier_us,
            } => Some((
                *record,
                *offset,
                format!("timestamp {earlier_us} µs earlier than the packet before"),
            )),
            CaptureError::Timing {
                record,
                offset,
                fate,
            } => Some((*record, *offset, fate.reason())),
            _ => None,
        }
    }
}

impl std::fmt::Display for CaptureError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CaptureError::Pcap(e) => e.fmt(f),
            CaptureError::Damaged {
                record,
                offset,
                skipped,
                why,
            } => write!(
                f,
                "record {record} (byte {offset}): {why}; the next record is {skipped} bytes on (strict: refused)"
            ),
            CaptureError::Model(why) | CaptureError::Bag(why) => f.write_str(why),
            CaptureError::Packet { .. }
            | CaptureError::OutOfOrder { .. }
            | CaptureError::Timing { .. } => {
                let (record, offset, why) = self.packet_fault().unwrap_or_default();
                write!(f, "packet {record} (byte {offset}): {why}")
            }
        }
    }
}

impl std::error::Error for CaptureError {}
