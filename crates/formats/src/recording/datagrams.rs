//! A capture's datagrams, from a file a chunk at a time or from memory, with their device
//! times, and the evidence of the sensor's model its first packets give.

use super::capture::*;
use crate::pcap::{CaptureFormat, Damage, Datagram, PcapError, PcapReader, PcapStream};
use crate::timeline::Timeline;
use crate::velodyne::detect::Evidence;
use crate::velodyne::packet::{DUAL_RETURN, PACKET_BYTES};

/// The hour of the time `capture_us` that is nearest the packet's own timestamp `toh_us`
/// (µs past the hour): the packet's time in µs after the Unix epoch. Placed near the packet
/// before's time, it unwraps the sensor's clock across its hour.
pub(super) fn packet_time_us(capture_us: u64, toh_us: u32) -> u64 {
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
pub(super) enum Datagrams<'a> {
    Memory(PcapReader<'a>),
    File(Box<PcapStream<std::fs::File>>),
    Packets(std::slice::Iter<'a, Datagram<'a>>),
}

impl Datagrams<'_> {
    pub(super) fn next_datagram(&mut self) -> Option<Datagram<'_>> {
        match self {
            Datagrams::Memory(r) => r.next_datagram(),
            Datagrams::File(r) => r.next_datagram(),
            Datagrams::Packets(p) => p.next().cloned(),
        }
    }

    /// The container format (`None` for a bag's packets).
    pub(super) fn format(&self) -> Option<CaptureFormat> {
        match self {
            Datagrams::Memory(r) => Some(r.format()),
            Datagrams::File(r) => Some(r.format()),
            Datagrams::Packets(_) => None,
        }
    }

    /// Frames that were not IPv4/UDP, and whether the last record was cut short.
    pub(super) fn foreign_and_truncated(&self) -> (usize, bool) {
        match self {
            Datagrams::Memory(r) => (r.foreign(), r.truncated()),
            Datagrams::File(r) => (r.foreign(), r.truncated()),
            Datagrams::Packets(_) => (0, false),
        }
    }

    /// Where record headers were damaged so far.
    pub(super) fn damage(&self) -> Damage {
        match self {
            Datagrams::Memory(r) => r.damage().clone(),
            Datagrams::File(r) => r.damage().clone(),
            Datagrams::Packets(_) => Damage::default(),
        }
    }

    /// Places of damaged record headers so far.
    pub(super) fn damaged_places(&self) -> usize {
        match self {
            Datagrams::Memory(r) => r.damage().places,
            Datagrams::File(r) => r.damage().places,
            Datagrams::Packets(_) => 0,
        }
    }

    /// The read error that ended a file early.
    pub(super) fn failed(&self) -> Result<(), CaptureError> {
        match self {
            Datagrams::File(r) => r
                .error()
                .map_or(Ok(()), |e| Err(CaptureError::Pcap(e.clone()))),
            _ => Ok(()),
        }
    }
}

/// A capture file's datagrams, read from the file as they are taken.
pub(super) fn open_file(path: &std::path::Path) -> Result<Datagrams<'static>, CaptureError> {
    let file = std::fs::File::open(path)
        .map_err(|e| CaptureError::Pcap(PcapError::Read(e.to_string())))?;
    let stream = PcapStream::new(file).map_err(CaptureError::Pcap)?;
    Ok(Datagrams::File(Box::new(stream)))
}

/// A capture held in memory.
pub(super) fn memory(bytes: &[u8]) -> Result<Datagrams<'_>, CaptureError> {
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
pub(super) fn data_packet(d: &Datagram<'_>, source: Option<[u8; 4]>) -> bool {
    d.port == DATA_PORT && d.payload.len() == PACKET_BYTES && source.is_none_or(|s| s == d.source)
}

pub(super) fn evidence_of(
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
