//! A simulated sensor's returns as its Velodyne model sends them: UDP data packets in a
//! classic pcap file (`dsgrid simulate --format pcap`), readable by VeloView, Wireshark and
//! velodyne_decoder.
//!
//! The firing cycles run on from frame to frame ([`crate::lidar`]), so packets are filled
//! cycle by cycle across frame boundaries: a VLP-16's packet p holds global cycles
//! 24p … 24p + 23, two per block; an HDL-32E's or VLP-32C's 12p … 12p + 11, one per block;
//! strongest return, the model's product id and distance unit. A block's azimuth is the
//! rotation's at its first cycle (plus the encoder's error the scan reports), clockwise from
//! the front
//! in 0.01° (dsgrid's azimuth is counter-clockwise: velodyne = 360° − dsgrid); a ray without
//! return has distance 0. The packet's timestamp is its first firing in µs past the hour,
//! counted from the scenario's time 0 at [`EPOCH_S`]; the record's capture time is the end of
//! its last firing. Each sensor gets its own addresses, as sensors on one rig do: IPv4
//! 192.168.1.(201 + index), MAC 60:76:88:00:00:(index + 1) (Velodyne's prefix).

use std::io::{self, Write};

use dsgrid_formats::pcap::{Endpoint, PcapWriter};
use dsgrid_formats::recording::DATA_PORT;
use dsgrid_formats::velodyne::packet::{DataPacket, BLOCKS, STRONGEST_RETURN};
use dsgrid_formats::velodyne::Model;

use crate::lidar::Firing;
use crate::Scan;

/// Wall-clock time of scenario time 0 in the capture, s after the Unix epoch
/// (2026-01-01 00:00:00 UTC).
pub const EPOCH_S: f64 = 1_767_225_600.0;

/// Firing cycles per packet of `firing`'s model (12 blocks × its sequences per block: 24 on
/// the VLP-16, 12 on the 32-laser models).
pub fn cycles_per_packet(firing: &Firing) -> u64 {
    (BLOCKS * firing.model.sequences_per_block()) as u64
}

/// The addresses of sensor `index`.
pub fn endpoint(index: usize) -> Endpoint {
    Endpoint {
        mac: [0x60, 0x76, 0x88, 0, 0, (index as u8).wrapping_add(1)],
        ip: [192, 168, 1, 201u8.wrapping_add(index as u8)],
        port: DATA_PORT,
    }
}

/// Packets of one sensor, written as its scans come.
pub struct PcapStream<W: Write> {
    writer: PcapWriter<W>,
    from: Endpoint,
    firing: Firing,
    /// Scenario time of global cycle 0, µs (kept apart from the epoch so that f64 keeps
    /// sub-µs precision).
    start_us: f64,
    packet: DataPacket,
    /// Index of the packet being filled.
    current: u64,
    /// Firing cycles per packet.
    per_packet: u64,
    /// Packets written.
    pub packets: u64,
}

impl<W: Write> PcapStream<W> {
    /// A stream for sensor `index` whose cycle 0 fires at scenario time `start_time`.
    pub fn new(out: W, index: usize, firing: Firing, start_time: f64) -> io::Result<Self> {
        let mut s = PcapStream {
            writer: PcapWriter::new(out)?,
            from: endpoint(index),
            firing,
            start_us: start_time * 1e6,
            packet: DataPacket::default(),
            current: 0,
            per_packet: cycles_per_packet(&firing),
            packets: 0,
        };
        s.start(0);
        Ok(s)
    }

    /// Begins packet `p`: block azimuths, timestamp, mode bytes; every channel empty.
    fn start(&mut self, p: u64) {
        self.current = p;
        self.packet = DataPacket {
            return_mode: STRONGEST_RETURN,
            product: self.firing.model.product_id(),
            timestamp_us: (self.time_us(p * self.per_packet) % 3_600_000_000) as u32,
            ..DataPacket::default()
        };
        let sequences = self.firing.model.sequences_per_block() as u64;
        for b in 0..BLOCKS {
            let c = p * self.per_packet + sequences * b as u64;
            let turns = self.firing.rotation_hz * c as f64 * self.firing.cycle_s();
            let deg = 360.0 * (turns - turns.floor());
            self.packet.blocks[b].azimuth = ((deg * 100.0).round() as u32 % 36_000) as u16;
        }
    }

    /// µs after the Unix epoch of global cycle `c`'s first firing, rounded to the µs.
    fn time_us(&self, c: u64) -> u64 {
        let offset = (self.start_us + c as f64 * self.firing.cycle_s() * 1e6).round() as i64;
        (EPOCH_S as i64 * 1_000_000 + offset) as u64
    }

    /// Writes the packet being filled and begins packet `next`.
    fn flush(&mut self, next: u64) -> io::Result<()> {
        let end = self.time_us((self.current + 1) * self.per_packet);
        let payload = self.packet.encode();
        self.writer
            .write_udp(end, &self.from, DATA_PORT, &payload)?;
        self.packets += 1;
        self.start(next);
        Ok(())
    }

    /// Adds the returns of `scan` (of this sensor), all of its frame's cycles.
    pub fn add_scan(&mut self, scan: &Scan, columns: u64) -> io::Result<()> {
        let first = scan.first_cycle;
        let model: Model = self.firing.model;
        let (sequences, lasers) = (model.sequences_per_block(), self.firing.lasers());
        let unit = model.distance_unit_m();
        let mut i = 0;
        for col in 0..columns {
            let c = first + col;
            let p = c / self.per_packet;
            while p > self.current {
                let next = self.current + 1;
                self.flush(next)?;
            }
            let q = (c % self.per_packet) as usize;
            let block = &mut self.packet.blocks[q / sequences];
            if let (0, Some(turn)) = (q % sequences, scan.azimuth_error.get(col as usize)) {
                // The reported azimuth: velodyne's is clockwise.
                let deg = f64::from(block.azimuth) / 100.0 - f64::from(*turn).to_degrees();
                block.azimuth = ((deg.rem_euclid(360.0) * 100.0).round() as u32 % 36_000) as u16;
            }
            while i < scan.len() && u64::from(scan.column[i]) == col {
                let ch = (q % sequences) * lasers + scan.laser[i] as usize;
                let d = (f64::from(scan.range[i]) / unit).round();
                block.distance[ch] = d.clamp(1.0, f64::from(u16::MAX)) as u16;
                block.reflectivity[ch] = scan.intensity[i].round().clamp(0.0, 255.0) as u8;
                i += 1;
            }
        }
        Ok(())
    }

    /// Writes the last, partly filled packet and returns the writer.
    pub fn finish(mut self) -> io::Result<W> {
        let next = self.current + 1;
        self.flush(next)?;
        self.writer.finish()
    }
}
