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
//! around it ([`DataPacket::check_azimuths`](crate::velodyne::DataPacket::check_azimuths)), an unknown return mode, another
//! product id than the capture's other packets, a wrong length) or whose timestamps are out
//! of line with the packets around them (out of order, duplicated, off the capture clock,
//! ahead of the packets after them: [`crate::timeline`], judged over the whole capture in
//! the first pass), and gaps where packets were dropped (the time to the next packet more
//! than 1.5 packet periods; more than [`SCAN_GAP_PERIODS`] also ends the scan). With
//! `strict` the first of any of these but the gaps is an error naming its record number
//! and byte offset in the file.

mod capture;
mod cut;
mod datagrams;
mod scans;

pub use capture::*;
pub use datagrams::evidence;
pub use scans::Scans;

use crate::pcap::Datagram;
use datagrams::*;
use scans::*;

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
    let mut capture = read.map_err(|e| match e.packet_fault() {
        Some((record, offset, why)) => CaptureError::Bag(format!(
            "topic {}, {}: {why}",
            packets.topic,
            place.place(record, offset)
        )),
        None => e,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pcap::{Endpoint, PcapWriter};
    use crate::velodyne::packet::{BLOCKS, STRONGEST_RETURN};
    use crate::velodyne::{DataPacket, Model};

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
