//! A capture read as revolutions, one at a time: packets kept or skipped by their fate on
//! the capture's timeline, decoded, and cut at the azimuth's wrap.

use super::capture::*;
use super::cut::*;
use super::datagrams::*;
use crate::pcap::Datagram;
use crate::timeline::{Fate, Timeline};
use crate::velodyne::detect::detect;
use crate::velodyne::nmea::find_rmc;
use crate::velodyne::packet::PACKET_BYTES;
use crate::velodyne::{DataPacket, Decoder, Model, PacketError, Return};

/// A capture's revolutions taken one at a time ([`Scans::next_scan`]), as
/// [`read_capture`](crate::recording::read_capture) would list them; what was read around them ([`Scans::capture`]) is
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
pub(super) fn scans_of<'a>(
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
pub(super) fn read_all(mut scans: Scans<'_>) -> Result<Capture, CaptureError> {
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
    pub(super) fn look_for_damage(&mut self) -> Result<(), CaptureError> {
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
    pub(super) fn step(&mut self) -> Result<(), CaptureError> {
        // Damage met on the way to the datagram before (a datagram holds the reader).
        self.look_for_damage()?;
        let Some(d) = self.reader.next_datagram() else {
            return self.end();
        };
        if self.options.source.is_some_and(|s| s != d.source) {
            self.out.foreign += 1;
            return Ok(());
        }
        match d.port {
            POSITION_PORT => {
                position(&mut self.out, &d);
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
        let Some(packet) = checked(&mut self.out, self.product, self.options.strict, &d)? else {
            return Ok(());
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

    /// The end of the capture: its last damage counted, the last scan kept, what the
    /// reader skipped added up.
    fn end(&mut self) -> Result<(), CaptureError> {
        self.reader.failed()?;
        self.look_for_damage()?;
        if !self.scan.is_empty() {
            self.out.scans.push(std::mem::take(&mut self.scan));
        }
        let (foreign, truncated) = self.reader.foreign_and_truncated();
        self.out.foreign += foreign;
        self.out.truncated = truncated;
        self.ended = true;
        Ok(())
    }
}

/// A position packet: its `$GPRMC` sentence kept, or counted as bad.
fn position(out: &mut Capture, d: &Datagram<'_>) {
    out.position_packets += 1;
    match find_rmc(d.payload) {
        Some(Ok(rmc)) => out.positions.push(Position {
            capture_us: d.time_us,
            rmc,
        }),
        Some(Err(_)) => out.bad_sentences += 1,
        None => {}
    }
}

/// A data packet decoded and checked (mode, azimuths, the capture's product id); None
/// where it is corrupt (counted, its place kept), an error where reading is strict.
fn checked(
    out: &mut Capture,
    product: Option<u8>,
    strict: bool,
    d: &Datagram<'_>,
) -> Result<Option<DataPacket>, CaptureError> {
    let checked = DataPacket::decode(d.payload).and_then(|p| {
        p.check_mode(out.model)?;
        p.check_azimuths(out.model)?;
        match product {
            Some(b) if b != p.product => Err(PacketError::Product {
                found: p.product,
                expected: b,
            }),
            _ => Ok(p),
        }
    });
    match checked {
        Ok(p) => Ok(Some(p)),
        Err(error) => {
            let offset = match &error {
                PacketError::Flag { offset, .. } => d.payload_offset + offset,
                PacketError::Azimuth { block, .. }
                | PacketError::AzimuthOutOfLine { block, .. } => d.payload_offset + block * 100 + 2,
                PacketError::Product { .. } => d.payload_offset + PACKET_BYTES - 1,
                PacketError::ReturnMode(_) => d.payload_offset + PACKET_BYTES - 2,
                PacketError::Length(_) => d.payload_offset,
            };
            if strict {
                return Err(CaptureError::Packet {
                    record: d.record,
                    offset,
                    error,
                });
            }
            out.corrupt += 1;
            keep(&mut out.skipped, d.record, offset, error.to_string());
            Ok(None)
        }
    }
}
