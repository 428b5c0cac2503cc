//! A Velodyne capture read back as revolutions, as VeloView and velodyne_decoder read one:
//! the data packets of a pcap or pcapng file decoded with the capture's model
//! ([`crate::velodyne::detect`]: declared, or from the product id and the packets' timing)
//! and cut into scans where the azimuth wraps through the sensor's front (0°).
//!
//! What a real capture holds besides good data packets is counted, not fatal: position
//! packets (port 8308; their `$GPRMC` sentences decoded), frames that are not UDP and
//! datagrams to other ports, a cut-off last record, damaged record headers (the reading
//! searches on to the next record: [`crate::pcap::Damage`]), packets that are corrupt (a
//! block without its 0xFFEE flag, an azimuth above 36,000 or out of line with the blocks
//! around it ([`DataPacket::check_azimuths`]), an unknown return mode, another
//! product id than the capture's other packets, a wrong length) or whose timestamps are out
//! of line with the packets around them (out of order, duplicated, off the capture clock,
//! ahead of the packets after them: [`crate::timeline`], judged over the whole capture in
//! the first pass), and gaps where packets were dropped (the time to the next packet more
//! than 1.5 packet periods; more than [`SCAN_GAP_PERIODS`] also ends the scan). With
//! `strict` the first of any of these but the gaps is an error naming its record number
//! and byte offset in the file.

use crate::pcap::{CaptureFormat, Damage, Datagram, PcapError, PcapReader, PcapStream};
use crate::timeline::{Fate, Timeline};
use crate::velodyne::detect::{detect, Evidence};
use crate::velodyne::nmea::{find_rmc, Rmc};
use crate::velodyne::packet::{DUAL_RETURN, PACKET_BYTES};
use crate::velodyne::{DataPacket, Decoder, Model, PacketError, Return, ReturnChoice};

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
    /// Revolutions read (those in `scans`, or taken one at a time from [`Scans`]).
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

impl std::fmt::Display for CaptureError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CaptureError::Pcap(e) => e.fmt(f),
            CaptureError::Packet {
                record,
                offset,
                error,
            } => write!(f, "packet {record} (byte {offset}): {error}"),
            CaptureError::OutOfOrder {
                record,
                offset,
                earlier_us,
            } => write!(
                f,
                "packet {record} (byte {offset}): timestamp {earlier_us} µs earlier than the packet before"
            ),
            CaptureError::Timing {
                record,
                offset,
                fate,
            } => write!(f, "packet {record} (byte {offset}): {}", fate.reason()),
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
        }
    }
}

impl std::error::Error for CaptureError {}

/// The hour of the time `capture_us` that is nearest the packet's own timestamp `toh_us`
/// (µs past the hour): the packet's time in µs after the Unix epoch. Placed near the packet
/// before's time, it unwraps the sensor's clock across its hour.
fn packet_time_us(capture_us: u64, toh_us: u32) -> u64 {
    let hour = 3_600_000_000u64;
    let toh = u64::from(toh_us);
    let mut base = capture_us - capture_us % hour;
    if base + toh > capture_us + hour / 2 {
        base = base.saturating_sub(hour);
    } else if base + toh + hour / 2 < capture_us {
        base += hour;
    }
    base + toh
}

/// Where a capture's datagrams come from: a pcap or pcapng file in memory or read as it
/// goes, or the packets of a bag (as datagrams to [`DATA_PORT`], numbered over the topic,
/// offsets within the packet).
enum Datagrams<'a> {
    Memory(PcapReader<'a>),
    File(Box<PcapStream<std::fs::File>>),
    Packets(std::slice::Iter<'a, Datagram<'a>>),
}

impl Datagrams<'_> {
    fn next_datagram(&mut self) -> Option<Datagram<'_>> {
        match self {
            Datagrams::Memory(r) => r.next_datagram(),
            Datagrams::File(r) => r.next_datagram(),
            Datagrams::Packets(p) => p.next().cloned(),
        }
    }

    /// The container format (`None` for a bag's packets).
    fn format(&self) -> Option<CaptureFormat> {
        match self {
            Datagrams::Memory(r) => Some(r.format()),
            Datagrams::File(r) => Some(r.format()),
            Datagrams::Packets(_) => None,
        }
    }

    /// Frames that were not IPv4/UDP, and whether the last record was cut short.
    fn foreign_and_truncated(&self) -> (usize, bool) {
        match self {
            Datagrams::Memory(r) => (r.foreign(), r.truncated()),
            Datagrams::File(r) => (r.foreign(), r.truncated()),
            Datagrams::Packets(_) => (0, false),
        }
    }

    /// Where record headers were damaged so far.
    fn damage(&self) -> Damage {
        match self {
            Datagrams::Memory(r) => r.damage().clone(),
            Datagrams::File(r) => r.damage().clone(),
            Datagrams::Packets(_) => Damage::default(),
        }
    }

    /// Places of damaged record headers so far.
    fn damaged_places(&self) -> usize {
        match self {
            Datagrams::Memory(r) => r.damage().places,
            Datagrams::File(r) => r.damage().places,
            Datagrams::Packets(_) => 0,
        }
    }

    /// The read error that ended a file early.
    fn failed(&self) -> Result<(), CaptureError> {
        match self {
            Datagrams::File(r) => r
                .error()
                .map_or(Ok(()), |e| Err(CaptureError::Pcap(e.clone()))),
            _ => Ok(()),
        }
    }
}

/// A capture file's datagrams, read from the file as they are taken.
fn open_file(path: &std::path::Path) -> Result<Datagrams<'static>, CaptureError> {
    let file = std::fs::File::open(path)
        .map_err(|e| CaptureError::Pcap(PcapError::Read(e.to_string())))?;
    let stream = PcapStream::new(file).map_err(CaptureError::Pcap)?;
    Ok(Datagrams::File(Box::new(stream)))
}

/// A capture held in memory.
fn memory(bytes: &[u8]) -> Result<Datagrams<'_>, CaptureError> {
    let reader = PcapReader::new(bytes).map_err(CaptureError::Pcap)?;
    Ok(Datagrams::Memory(reader))
}

/// First pass: the product id and return mode most packets carry, and the median time
/// between the first [`TIMED_PACKETS`] data packets' timestamps.
pub fn evidence(bytes: &[u8], source: Option<[u8; 4]>) -> Result<Evidence, CaptureError> {
    Ok(evidence_of(memory(bytes)?, source)?.0)
}

/// Whether a datagram is a data packet of the capture's (the ordinals of the timeline
/// count these, in both passes).
fn data_packet(d: &Datagram<'_>, source: Option<[u8; 4]>) -> bool {
    d.port == DATA_PORT && d.payload.len() == PACKET_BYTES && source.is_none_or(|s| s == d.source)
}

fn evidence_of(
    mut reader: Datagrams<'_>,
    source: Option<[u8; 4]>,
) -> Result<(Evidence, Timeline), CaptureError> {
    let mut products = [0usize; 256];
    let (mut dual, mut single) = (0usize, 0usize);
    let mut times: Vec<u64> = Vec::new();
    let mut offsets: Vec<i64> = Vec::new();
    // Every data packet's timestamp (unwrapped from the packet before's), raw time past the
    // hour and capture time, for the timeline.
    let (mut device_us, mut toh_us, mut capture_us) = (Vec::new(), Vec::new(), Vec::new());
    let mut clock: Option<u64> = None;
    while let Some(d) = reader.next_datagram() {
        if !data_packet(&d, source) {
            continue;
        }
        let p = d.payload;
        products[usize::from(p[1205])] += 1;
        if p[1204] == DUAL_RETURN {
            dual += 1;
        } else {
            single += 1;
        }
        let toh = u32::from_le_bytes([p[1200], p[1201], p[1202], p[1203]]);
        let device = packet_time_us(clock.unwrap_or(d.time_us), toh);
        if u64::from(toh) < crate::timeline::HOUR_US {
            clock = Some(device);
        }
        device_us.push(device);
        toh_us.push(toh);
        capture_us.push(d.time_us);
        if times.len() < TIMED_PACKETS {
            times.push(device);
            offsets.push(d.time_us as i64 - device as i64);
        }
    }
    let timeline = Timeline::judge(device_us, &toh_us, &capture_us);
    let product = (0..256)
        .max_by_key(|&b| (products[b], std::cmp::Reverse(b)))
        .filter(|&b| products[b] > 0)
        .map(|b| b as u8);
    let mut steps: Vec<u64> = times
        .windows(2)
        .filter(|w| w[1] > w[0] && w[1] - w[0] < 100_000)
        .map(|w| w[1] - w[0])
        .collect();
    steps.sort_unstable();
    // Timestamps are whole µs: the median of single steps is off by up to 1 µs; the mean
    // over the steps within 10 % of the median is not.
    let period_us = steps.get(steps.len() / 2).map(|&m| {
        let near: Vec<u64> = steps
            .iter()
            .copied()
            .filter(|&s| (s as f64 - m as f64).abs() <= 0.1 * m as f64)
            .collect();
        near.iter().sum::<u64>() as f64 / near.len() as f64
    });
    reader.failed()?;
    offsets.sort_unstable();
    let evidence = Evidence {
        product,
        period_us,
        dual: dual > single,
        clock_offset_us: offsets.get(offsets.len() / 2).copied(),
    };
    Ok((evidence, timeline))
}

/// Reads a capture held in memory ([`ReadOptions`] says which packets and returns).
pub fn read_capture(bytes: &[u8], options: &ReadOptions) -> Result<Capture, CaptureError> {
    read_all(scans_of(|| memory(bytes), options)?)
}

/// Reads the data packets of a bag's `VelodyneScan` topic ([`crate::bag::read_sensor_topic`])
/// as a capture; the summary and errors name the topic, the message and the packet.
pub fn read_packets(
    packets: &crate::bag::VelodynePackets,
    options: &ReadOptions,
) -> Result<Capture, CaptureError> {
    let datagrams: Vec<Datagram<'_>> = packets
        .packets
        .iter()
        .enumerate()
        .map(|(record, (time_us, data))| Datagram {
            record,
            offset: 0,
            payload_offset: 0,
            time_us: *time_us,
            source: [0; 4],
            port: DATA_PORT,
            payload: data,
        })
        .collect();
    let bag = Some((packets.topic.clone(), packets.firsts.clone()));
    let place = Capture {
        bag: bag.clone(),
        ..Capture::default()
    };
    let read = scans_of(|| Ok(Datagrams::Packets(datagrams.iter())), options).and_then(read_all);
    let mut capture = read.map_err(|e| match e {
        CaptureError::Packet {
            record,
            offset,
            error,
        } => CaptureError::Bag(format!(
            "topic {}, {}: {error}",
            packets.topic,
            place.place(record, offset)
        )),
        CaptureError::OutOfOrder {
            record,
            offset,
            earlier_us,
        } => CaptureError::Bag(format!(
            "topic {}, {}: timestamp {earlier_us} µs earlier than the packet before",
            packets.topic,
            place.place(record, offset)
        )),
        CaptureError::Timing {
            record,
            offset,
            fate,
        } => CaptureError::Bag(format!(
            "topic {}, {}: {}",
            packets.topic,
            place.place(record, offset),
            fate.reason()
        )),
        e => e,
    })?;
    capture.format = None;
    capture.bag = bag;
    Ok(capture)
}

/// Reads a capture file a revolution at a time, without holding the file or its
/// revolutions ([`Scans`]).
pub fn open_capture(
    path: &std::path::Path,
    options: &ReadOptions,
) -> Result<Scans<'static>, CaptureError> {
    scans_of(|| open_file(path), options)
}

/// A capture's revolutions taken one at a time ([`Scans::next_scan`]), as
/// [`read_capture`] would list them; what was read around them ([`Scans::capture`]) is
/// complete once the last is taken.
pub struct Scans<'a> {
    reader: Datagrams<'a>,
    options: ReadOptions,
    /// The product id most data packets carry.
    product: Option<u8>,
    decoder: Decoder,
    /// Each laser's azimuth offset, radians: a return's azimuth less it is the rotation's.
    offsets: Vec<f32>,
    /// The time between data packets, µs.
    period_us: f64,
    /// The counts so far; completed scans wait in `out.scans` until taken.
    out: Capture,
    /// The scan being filled.
    scan: Vec<Return>,
    /// The rotation's clockwise azimuth at the last return.
    previous: Option<f32>,
    /// The last data packet's time (the sensor's clock, shifted), µs.
    last_time: Option<u64>,
    /// Every data packet's timestamp and which are dropped (the first pass's judgement).
    timeline: Timeline,
    /// Data packets seen so far (the timeline's index of the next).
    ordinal: usize,
    /// The next entry of `timeline.dropped` to meet.
    next_dropped: usize,
    /// Damaged record headers met so far.
    damaged: usize,
    /// Whether the datagrams have run out.
    ended: bool,
}

/// The two passes over the datagrams `open` gives: the evidence, then the scans.
fn scans_of<'a>(
    open: impl Fn() -> Result<Datagrams<'a>, CaptureError>,
    options: &ReadOptions,
) -> Result<Scans<'a>, CaptureError> {
    let (evidence, timeline) = evidence_of(open()?, options.source)?;
    let mut out = Capture::default();
    let detection = if evidence.product.is_none() && options.model.is_none() {
        // No data packet at all: nothing to decode, nothing to detect.
        crate::velodyne::detect::Detection {
            model: Model::default(),
            reason: "no data packets".into(),
            warning: None,
        }
    } else {
        detect(options.model, options.force_model, &evidence).map_err(CaptureError::Model)?
    };
    out.model = detection.model;
    out.model_reason = detection.reason;
    out.model_warning = detection.warning;
    let offsets: Vec<f32> = out
        .model
        .lasers()
        .iter()
        .map(|l| l.azimuth_offset_deg.to_radians())
        .collect();
    let period_us = evidence
        .period_us
        .unwrap_or_else(|| out.model.packet_us(evidence.dual));
    let reader = open()?;
    out.format = reader.format();
    out.clock_shift_us = evidence
        .clock_offset_us
        .filter(|o| o.abs() > CLOCK_SYNC_US)
        .unwrap_or(0);
    Ok(Scans {
        reader,
        options: *options,
        product: evidence.product,
        decoder: Decoder::new(out.model),
        offsets,
        period_us,
        out,
        scan: Vec::new(),
        previous: None,
        last_time: None,
        timeline,
        ordinal: 0,
        next_dropped: 0,
        damaged: 0,
        ended: false,
    })
}

/// Every revolution of `scans`, in one [`Capture`].
fn read_all(mut scans: Scans<'_>) -> Result<Capture, CaptureError> {
    let (mut all, mut starts) = (Vec::new(), Vec::new());
    while let Some((start, scan)) = scans.next_scan()? {
        starts.push(start);
        all.push(scan);
    }
    let mut capture = scans.capture();
    capture.scans = all;
    capture.scan_start_us = starts;
    Ok(capture)
}

impl Scans<'_> {
    /// The model the packets are decoded as.
    pub fn model(&self) -> Model {
        self.out.model
    }

    /// Where a forced model is obeyed against the packets: what they say.
    pub fn model_warning(&self) -> Option<&str> {
        self.out.model_warning.as_deref()
    }

    /// The next revolution: the firing time of its first return (µs after the Unix epoch,
    /// as [`Capture::scan_start_us`]) and its returns in firing order; `None` after the last.
    pub fn next_scan(&mut self) -> Result<Option<(f64, Vec<Return>)>, CaptureError> {
        while self.out.scans.is_empty() && !self.ended {
            self.step()?;
        }
        if self.out.scans.is_empty() {
            return Ok(None);
        }
        let scan = self.out.scans.remove(0);
        self.out.revolutions += 1;
        self.out.returns += scan.len();
        Ok(Some((self.out.scan_start_us.remove(0), scan)))
    }

    /// What was read around the revolutions taken so far (its `scans` empty): every count
    /// once [`Scans::next_scan`] has given `None`.
    pub fn capture(self) -> Capture {
        let mut out = self.out;
        out.scans.clear();
        out.scan_start_us.clear();
        out
    }

    /// Refuses (strict) or counts a damaged record header met since the last look.
    fn look_for_damage(&mut self) -> Result<(), CaptureError> {
        let places = self.reader.damaged_places();
        if places == self.damaged {
            return Ok(());
        }
        self.damaged = places;
        let damage = self.reader.damage();
        if self.options.strict {
            if let Some((record, offset, skipped, why)) = damage.first {
                return Err(CaptureError::Damaged {
                    record,
                    offset,
                    skipped,
                    why,
                });
            }
        }
        self.out.damage = damage;
        Ok(())
    }

    /// Reads one datagram into the scans; at the end, closes the last scan.
    fn step(&mut self) -> Result<(), CaptureError> {
        // Damage met on the way to the datagram before (a datagram holds the reader).
        self.look_for_damage()?;
        let Some(d) = self.reader.next_datagram() else {
            self.reader.failed()?;
            self.look_for_damage()?;
            if !self.scan.is_empty() {
                self.out.scans.push(std::mem::take(&mut self.scan));
            }
            let (foreign, truncated) = self.reader.foreign_and_truncated();
            self.out.foreign += foreign;
            self.out.truncated = truncated;
            self.ended = true;
            return Ok(());
        };
        if self.options.source.is_some_and(|s| s != d.source) {
            self.out.foreign += 1;
            return Ok(());
        }
        match d.port {
            POSITION_PORT => {
                self.out.position_packets += 1;
                match find_rmc(d.payload) {
                    Some(Ok(rmc)) => self.out.positions.push(Position {
                        capture_us: d.time_us,
                        rmc,
                    }),
                    Some(Err(_)) => self.out.bad_sentences += 1,
                    None => {}
                }
                return Ok(());
            }
            DATA_PORT => {}
            _ => {
                self.out.foreign += 1;
                return Ok(());
            }
        }
        let payload_at = d.payload_offset;
        // The timeline's index counts the data packets of the first pass.
        let ordinal = (d.payload.len() == PACKET_BYTES).then(|| {
            self.ordinal += 1;
            self.ordinal - 1
        });
        let fate = ordinal.and_then(|o| {
            let dropped = &self.timeline.dropped;
            while dropped.get(self.next_dropped).is_some_and(|&(i, _)| i < o) {
                self.next_dropped += 1;
            }
            dropped
                .get(self.next_dropped)
                .filter(|&&(i, _)| i == o)
                .map(|&(_, f)| f)
        });
        let checked = DataPacket::decode(d.payload).and_then(|p| {
            p.check_mode(self.out.model)?;
            p.check_azimuths(self.out.model)?;
            match self.product {
                Some(b) if b != p.product => Err(PacketError::Product {
                    found: p.product,
                    expected: b,
                }),
                _ => Ok(p),
            }
        });
        let packet = match checked {
            Ok(p) => p,
            Err(error) => {
                let offset = match &error {
                    PacketError::Flag { offset, .. } => payload_at + offset,
                    PacketError::Azimuth { block, .. }
                    | PacketError::AzimuthOutOfLine { block, .. } => payload_at + block * 100 + 2,
                    PacketError::Product { .. } => payload_at + PACKET_BYTES - 1,
                    PacketError::ReturnMode(_) => payload_at + PACKET_BYTES - 2,
                    PacketError::Length(_) => payload_at,
                };
                if self.options.strict {
                    return Err(CaptureError::Packet {
                        record: d.record,
                        offset,
                        error,
                    });
                }
                self.out.corrupt += 1;
                keep(&mut self.out.skipped, d.record, offset, error.to_string());
                return Ok(());
            }
        };
        if let Some(fate) = fate {
            let offset = payload_at + 1200;
            if self.options.strict {
                return Err(CaptureError::Timing {
                    record: d.record,
                    offset,
                    fate,
                });
            }
            match fate {
                Fate::Earlier(_) => self.out.out_of_order += 1,
                Fate::Duplicated => self.out.duplicated += 1,
                Fate::PastTheHour | Fate::OffTheClock(_) | Fate::Ahead(_) => {
                    self.out.implausible_time += 1
                }
            }
            keep(&mut self.out.skipped, d.record, offset, fate.reason());
            return Ok(());
        }
        // The sensor's clock as the first pass unwrapped it across the hour (its time past
        // the hour placed nearest the packet before's), then shifted.
        let device = ordinal.map_or(0, |o| self.timeline.device_us[o]);
        let time = device.saturating_add_signed(self.out.clock_shift_us);
        if let Some(t0) = self.last_time {
            if time < t0 {
                let offset = payload_at + 1200;
                if self.options.strict {
                    return Err(CaptureError::OutOfOrder {
                        record: d.record,
                        offset,
                        earlier_us: t0 - time,
                    });
                }
                self.out.out_of_order += 1;
                keep(
                    &mut self.out.skipped,
                    d.record,
                    offset,
                    format!("timestamp {} µs earlier than the packet before", t0 - time),
                );
                return Ok(());
            }
            let dt = (time - t0) as f64;
            if dt > 1.5 * self.period_us {
                self.out.gaps += 1;
                self.out.missing += ((dt / self.period_us).round() as usize).saturating_sub(1);
            }
            // A long gap ends the scan: returns on either side are not one sweep.
            if dt > SCAN_GAP_PERIODS * self.period_us && !self.scan.is_empty() {
                self.out.scans.push(std::mem::take(&mut self.scan));
            }
        }
        self.last_time = Some(time);
        self.out.packets += 1;
        let base = time - u64::from(packet.timestamp_us);
        // Decoded straight into the scan; the cutter moves what follows a wrap on.
        let start = self.scan.len();
        self.decoder
            .returns(&packet, self.options.choice, &mut self.scan);
        self.out.return_mode.get_or_insert(packet.return_mode);
        let cut = Cut {
            previous: &mut self.previous,
            offsets: &self.offsets,
        };
        cut_revolutions(&mut self.out, &mut self.scan, start, cut, &packet, base);
        Ok(())
    }
}

/// The state of the revolution cutter: the rotation's clockwise azimuth at the last return,
/// and the lasers' azimuth offsets.
struct Cut<'a> {
    previous: &'a mut Option<f32>,
    offsets: &'a [f32],
}

/// Cuts the scan after a packet's returns were appended to it (from `start`): a new scan
/// begins where the rotation's clockwise azimuth (Velodyne's, 0 at the front: a return's,
/// its laser's azimuth offset taken off, so that the VLP-32C's ±4.2° lasers do not cut a
/// revolution twice) wraps back through 0; a packet without returns tells it by its first
/// block. `base` is the packet's top of the hour, µs after the epoch: a scan's start time
/// is noted with its first return.
fn cut_revolutions(
    out: &mut Capture,
    scan: &mut Vec<Return>,
    start: usize,
    cut: Cut<'_>,
    packet: &DataPacket,
    base: u64,
) {
    let Cut { previous, offsets } = cut;
    use std::f32::consts::TAU;
    let clockwise = |r: &Return| {
        // The offsets are a few degrees: one turn added or taken off brings it to [0, 2π).
        let mut ccw = r.azimuth - offsets.get(usize::from(r.laser)).copied().unwrap_or(0.0);
        if ccw < 0.0 {
            ccw += TAU;
        } else if ccw >= TAU {
            ccw -= TAU;
        }
        if ccw > 0.0 {
            TAU - ccw
        } else {
            0.0
        }
    };
    let wraps =
        |previous: Option<f32>, cw: f32| previous.is_some_and(|p| cw + std::f32::consts::PI < p);
    if start == 0 {
        if let Some(first) = scan.first() {
            out.scan_start_us.push(base as f64 + first.time_us);
        }
    }
    if scan.len() == start {
        let cw = (f32::from(packet.blocks[0].azimuth) / 100.0).to_radians();
        if wraps(*previous, cw) && !scan.is_empty() {
            out.scans.push(std::mem::take(scan));
        }
        *previous = Some(cw);
        return;
    }
    let mut i = start;
    while i < scan.len() {
        let cw = clockwise(&scan[i]);
        if wraps(*previous, cw) && i > 0 {
            // The returns from the wrap on begin the next scan.
            let mut next = Vec::with_capacity(i + i / 8);
            next.extend_from_slice(&scan[i..]);
            scan.truncate(i);
            out.scan_start_us.push(base as f64 + next[0].time_us);
            out.scans.push(std::mem::replace(scan, next));
            i = 0;
        }
        *previous = Some(cw);
        i += 1;
    }
}

/// Keeps the first [`KEPT_REASONS`] skipped packets.
fn keep(skipped: &mut Vec<Skipped>, record: usize, offset: usize, reason: String) {
    if skipped.len() < KEPT_REASONS {
        skipped.push(Skipped {
            record,
            offset,
            reason,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pcap::{Endpoint, PcapWriter};
    use crate::velodyne::packet::{BLOCKS, STRONGEST_RETURN};

    /// A VLP-16 capture of `n` full packets whose sensor clock reads `toh0` µs past its hour
    /// at the first while the capture's reads `capture0` µs after the epoch; the sensor
    /// stamps its packets 1327 µs apart, the capture `capture_step` µs.
    fn capture(n: u32, toh0: u32, capture0: u64, capture_step: u64) -> Vec<u8> {
        let from = Endpoint {
            mac: [0; 6],
            ip: [192, 168, 1, 201],
            port: DATA_PORT,
        };
        let mut w = PcapWriter::new(Vec::new()).unwrap();
        for k in 0..n {
            let mut p = DataPacket {
                return_mode: STRONGEST_RETURN,
                product: Model::Vlp16.product_id(),
                timestamp_us: (toh0 + 1327 * k) % 3_600_000_000,
                ..DataPacket::default()
            };
            for (b, block) in p.blocks.iter_mut().enumerate() {
                block.azimuth = ((k as usize * BLOCKS + b) * 40 % 36_000) as u16;
                block.distance[0] = 1_000;
            }
            let at = capture0 + capture_step * u64::from(k);
            w.write_udp(at, &from, DATA_PORT, &p.encode()).unwrap();
        }
        w.finish().unwrap()
    }

    #[test]
    fn a_free_running_sensor_clock_is_put_on_the_capture_clock_across_its_hour() {
        // The sensor's hour ends 0.5 s into the capture; its clock is 29 min 59 s behind
        // the capture's (as rust-lidar-utils' VLP-16 capture is, 1790 s).
        let capture0 = 1_700_000_000_000_000u64;
        let bytes = capture(1_000, 3_599_500_000, capture0, 1327);
        let c = read_capture(&bytes, &ReadOptions::default()).unwrap();
        assert_eq!(
            (c.packets, c.out_of_order, c.gaps, c.corrupt),
            (1_000, 0, 0, 0)
        );
        // Timed on the capture's clock: the first scan starts where the capture does.
        let offset = c.clock_shift_us;
        assert!(offset.abs() > CLOCK_SYNC_US, "{offset}");
        assert!(
            (c.scan_start_us[0] - capture0 as f64).abs() < 2_000.0,
            "{c:?}"
        );
        // The scans follow each other across the sensor's hour, a revolution (≈ 0.1 s) apart.
        for w in c.scan_start_us.windows(2) {
            assert!((w[1] - w[0] - 99_600.0).abs() < 2_000.0, "{w:?}");
        }
        assert!(c
            .summary()
            .iter()
            .any(|l| l.contains("scans timed on the capture's clock")));
        // A sensor clock within a second of the capture's is kept as it is.
        let synced = capture(
            100,
            1_000_000,
            capture0 - capture0 % 3_600_000_000 + 1_400_000,
            1327,
        );
        let c = read_capture(&synced, &ReadOptions::default()).unwrap();
        assert_eq!(c.clock_shift_us, 0);
        let hour = (capture0 - capture0 % 3_600_000_000) as f64;
        assert!(
            (c.scan_start_us[0] - (hour + 1_000_000.0)).abs() < 100.0,
            "{c:?}"
        );
        // Half an hour apart to within 0.5 ms, the capture's clock 1 µs a packet faster: the
        // nearest hour of each packet flips mid-capture; the sensor's clock, unwrapped from
        // packet to packet, does not.
        let toh0 = 1_000_000_000u32;
        let start = capture0 - capture0 % 3_600_000_000 + u64::from(toh0) + 1_800_000_000 - 500;
        let c = read_capture(&capture(1_000, toh0, start, 1328), &ReadOptions::default()).unwrap();
        assert_eq!(
            (c.packets, c.out_of_order, c.gaps),
            (1_000, 0, 0),
            "{:?}",
            c.summary()
        );
        for w in c.scan_start_us.windows(2) {
            assert!((w[1] - w[0] - 99_600.0).abs() < 2_000.0, "{w:?}");
        }
    }

    #[test]
    fn a_late_packet_across_the_sensors_hour_is_out_of_order() {
        // The sensor's hour ends between packets 20 and 21; packet 21 comes in before 20.
        let bytes = capture(50, 3_599_973_000, 1_700_000_000_000_000, 1327);
        let mut r = crate::pcap::PcapReader::new(&bytes).unwrap();
        let d: Vec<(u64, Vec<u8>)> = std::iter::from_fn(|| r.next_datagram())
            .map(|d| (d.time_us, d.payload.to_vec()))
            .collect();
        let from = Endpoint {
            mac: [0; 6],
            ip: [192, 168, 1, 201],
            port: DATA_PORT,
        };
        let mut w = PcapWriter::new(Vec::new()).unwrap();
        let mut order: Vec<usize> = (0..50).collect();
        order.swap(20, 21);
        for k in order {
            w.write_udp(d[k].0, &from, DATA_PORT, &d[k].1).unwrap();
        }
        let c = read_capture(&w.finish().unwrap(), &ReadOptions::default()).unwrap();
        // 21 after 19 leaves a gap of one; 20, from before the sensor's hour ended, is late.
        assert_eq!(
            (c.packets, c.out_of_order, c.gaps, c.missing),
            (49, 1, 1, 1)
        );
        assert_eq!(c.skipped[0].record, 21);
    }

    #[test]
    fn a_vlp32c_capture_cuts_once_per_turn_whatever_its_lasers_azimuth_offsets() {
        // 600 single-return VLP-32C packets, 0.2° per block (1800 blocks, 150 packets a
        // turn; a block's last firing 0.125° on), every channel returning: four turns, cut
        // at the front only.
        let from = Endpoint {
            mac: [0; 6],
            ip: [192, 168, 1, 201],
            port: DATA_PORT,
        };
        let mut w = PcapWriter::new(Vec::new()).unwrap();
        for k in 0..600u32 {
            let mut p = DataPacket {
                return_mode: STRONGEST_RETURN,
                product: Model::Vlp32c.product_id(),
                timestamp_us: 664 * k,
                ..DataPacket::default()
            };
            for (b, block) in p.blocks.iter_mut().enumerate() {
                block.azimuth = ((k as usize * BLOCKS + b) * 20 % 36_000) as u16;
                block.distance = [1_000; 32];
            }
            let at = 1_700_000_000_000_000 + 664 * u64::from(k);
            w.write_udp(at, &from, DATA_PORT, &p.encode()).unwrap();
        }
        let c = read_capture(&w.finish().unwrap(), &ReadOptions::default()).unwrap();
        assert_eq!(c.model, Model::Vlp32c);
        let sizes: Vec<usize> = c.scans.iter().map(Vec::len).collect();
        assert_eq!(sizes, [1800 * 32; 4]);
    }

    #[test]
    fn lost_packets_are_counted_and_a_long_gap_ends_a_scan() {
        // 300 packets (4 revolutions): packets 100–102 lost (a gap of 4 periods: counted,
        // the scan goes on), packets 160–189 lost (31 periods: the scan ends there too),
        // packets 215–239 lost (a revolution is 75 packets: this gap holds one's end, the
        // others none); a datagram to another port between them.
        let whole = capture(300, 1_000_000, 1_700_000_000_000_000, 1327);
        let mut r = crate::pcap::PcapReader::new(&whole).unwrap();
        let mut w = PcapWriter::new(Vec::new()).unwrap();
        let from = Endpoint {
            mac: [0; 6],
            ip: [192, 168, 1, 201],
            port: DATA_PORT,
        };
        let mut k = 0;
        while let Some(d) = r.next_datagram() {
            let lost = [100..103, 160..190, 215..240];
            if !lost.iter().any(|l| l.contains(&k)) {
                w.write_udp(d.time_us, &from, DATA_PORT, d.payload).unwrap();
            }
            if k == 150 {
                w.write_udp(d.time_us + 10, &from, 9999, b"not lidar")
                    .unwrap();
            }
            k += 1;
        }
        let mut bytes = w.finish().unwrap();
        // And an ARP frame: not IPv4, counted by the pcap reader.
        for v in [1_700_000_001u32, 0, 60, 60] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        let mut arp = [0u8; 60];
        arp[12..14].copy_from_slice(&[0x08, 0x06]);
        bytes.extend_from_slice(&arp);
        let full = read_capture(&whole, &ReadOptions::default()).unwrap();
        let c = read_capture(&bytes, &ReadOptions::default()).unwrap();
        assert_eq!((c.packets, c.gaps, c.missing, c.foreign), (242, 3, 58, 2));
        // The first gap keeps its revolution whole; the second cuts one more scan; the
        // third holds a revolution's end (packet 225): one cut, no empty scan.
        assert_eq!(c.scans.len(), full.scans.len() + 1, "{:?}", c.scan_start_us);
        assert!(c.scans.iter().all(|s| !s.is_empty()));
        assert_eq!(c.scans.len(), c.scan_start_us.len());
        let gaps = "3 gaps (58 packets missing)";
        assert!(c.summary().iter().any(|l| l.contains(gaps)));
        // The model detection on its own, as the reader's first pass.
        let e = evidence(&bytes, None).unwrap();
        assert_eq!(e.product, Some(Model::Vlp16.product_id()));
        assert!((e.period_us.unwrap() - 1327.0).abs() < 0.5, "{e:?}");
        assert_eq!(evidence(&bytes, Some([10, 0, 0, 1])).unwrap().product, None);
    }
}
