//! Real Velodyne captures recorded by others (`../shared/real`, or the folder
//! `DSGRID_REAL_DATA` names), read as VeloView and velodyne_decoder read them. Where the
//! folder is absent the tests say so and pass: the captures are data, not the project's.

use std::path::PathBuf;

use dsgrid_formats::recording::{read_capture, Capture, ReadOptions};
use dsgrid_formats::velodyne::Model;

/// The folder of real captures, if present.
fn real() -> Option<PathBuf> {
    let dir = std::env::var_os("DSGRID_REAL_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/real"));
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "NOTICE: {} is absent: real-capture tests skipped",
            dir.display()
        );
        None
    }
}

fn read(dir: &std::path::Path, name: &str) -> (Vec<u8>, Capture) {
    let bytes = std::fs::read(dir.join(name)).unwrap();
    let capture = read_capture(&bytes, &ReadOptions::default()).unwrap();
    (bytes, capture)
}

/// The median returns of the whole revolutions (the first and last may be partial).
fn median_revolution(c: &Capture) -> usize {
    let mut n: Vec<usize> = c.scans[1..c.scans.len() - 1].iter().map(Vec::len).collect();
    n.sort_unstable();
    n[n.len() / 2]
}

#[test]
fn every_real_capture_reads_as_its_model_with_its_revolutions() {
    let Some(dir) = real() else { return };
    // (file, model, whole revolutions at least, returns per revolution, position packets)
    let expected = [
        (
            "veloview_vlp16_test_90deg_50frames.pcap",
            Model::Vlp16,
            50,
            14_000,
            367,
        ),
        (
            "mrpt_sample_velodyne_vlp16_gps.pcap",
            Model::Vlp16,
            3,
            18_700,
            57,
        ),
        (
            "rust_lidar_utils_hdl32e_driving.pcap",
            Model::Hdl32e,
            5,
            44_300,
            100,
        ),
    ];
    for (name, model, revolutions, returns, positions) in expected {
        let (_, c) = read(&dir, name);
        assert_eq!(c.model, model, "{name}: {}", c.model_reason);
        assert!(
            c.scans.len() >= revolutions + 2,
            "{name}: {} scans",
            c.scans.len()
        );
        let m = median_revolution(&c) as f64;
        assert!(
            (m / returns as f64 - 1.0).abs() < 0.05,
            "{name}: {m} returns per revolution"
        );
        assert_eq!(c.position_packets, positions, "{name}");
        assert_eq!((c.corrupt, c.out_of_order, c.foreign), (0, 0, 0), "{name}");
    }
    // VeloView's capture says 0x21 (the HDL-32E's id) on VLP-16 data: the timing decides,
    // and the reason says so.
    let (_, v) = read(&dir, "veloview_vlp16_test_90deg_50frames.pcap");
    assert!(
        v.model_reason.contains("0x21 says HDL-32E"),
        "{}",
        v.model_reason
    );
    // The moving car's sentences: a fix at 28.8–29.5 kn, course about 158°.
    let (_, h) = read(&dir, "rust_lidar_utils_hdl32e_driving.pcap");
    assert_eq!(h.positions.len(), 100);
    for p in &h.positions {
        let kn = p.rmc.speed_mps / dsgrid_formats::velodyne::nmea::KNOT_MPS;
        assert!(p.rmc.valid && (28.7..=29.6).contains(&kn), "{kn} kn");
        assert!(
            (p.rmc.course_deg - 158.0).abs() < 3.0,
            "{}",
            p.rmc.course_deg
        );
    }
    // MRPT's: a fix, standing (0.03 kn).
    let (_, m) = read(&dir, "mrpt_sample_velodyne_vlp16_gps.pcap");
    assert!(m.positions.iter().all(|p| p.rmc.speed_mps < 0.1));
    // The one-revolution capture: its returns, in at most two pieces of the cut.
    let (_, one) = read(&dir, "rust_lidar_utils_vlp16_example.pcap");
    let total: usize = one.scans.iter().map(Vec::len).sum();
    assert!((total as f64 / 29_000.0 - 1.0).abs() < 0.1, "{total}");
}

/// A datagram: (record, offset, payload offset, time, source, port, payload).
type Row = (usize, usize, usize, u64, [u8; 4], u16, Vec<u8>);

/// What a datagram reader gives: every datagram, the foreign frames and whether the last
/// record was cut.
type Datagrams = (Vec<Row>, usize, bool);

/// A datagram's row.
fn row(d: &dsgrid_formats::pcap::Datagram<'_>) -> Row {
    let p = d.payload.to_vec();
    (
        d.record,
        d.offset,
        d.payload_offset,
        d.time_us,
        d.source,
        d.port,
        p,
    )
}

/// The datagrams of a capture read whole.
fn whole_datagrams(bytes: &[u8]) -> Datagrams {
    let mut r = dsgrid_formats::pcap::PcapReader::new(bytes).unwrap();
    let mut out = Vec::new();
    while let Some(d) = r.next_datagram() {
        out.push(row(&d));
    }
    (out, r.foreign(), r.truncated())
}

/// The datagrams of a capture read `chunk` bytes at a time.
fn streamed(bytes: &[u8], chunk: usize) -> Datagrams {
    let mut r = dsgrid_formats::pcap::PcapStream::with_chunk(bytes, chunk).unwrap();
    let mut out = Vec::new();
    while let Some(d) = r.next_datagram() {
        out.push(row(&d));
    }
    assert!(r.error().is_none());
    (out, r.foreign(), r.truncated())
}

#[test]
fn every_real_capture_read_from_its_file_a_revolution_at_a_time_is_the_capture_read_whole() {
    let Some(dir) = real() else { return };
    let mut pcaps = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "pcap") {
            continue;
        }
        let (bytes, whole) = read(&dir, path.file_name().unwrap().to_str().unwrap());
        let mut scans =
            dsgrid_formats::recording::open_capture(&path, &ReadOptions::default()).unwrap();
        let (mut all, mut starts) = (Vec::new(), Vec::new());
        while let Some((t, scan)) = scans.next_scan().unwrap() {
            starts.push(t);
            all.push(scan);
        }
        let mut streamed_capture = scans.capture();
        streamed_capture.scans = all;
        streamed_capture.scan_start_us = starts;
        assert!(streamed_capture == whole, "{}", path.display());
        assert_eq!(streamed(&bytes, 4_096), whole_datagrams(&bytes));
        pcaps += 1;
    }
    assert!(pcaps >= 4, "{pcaps} pcaps in {}", dir.display());
}

#[test]
fn damaged_copies_of_a_real_capture_are_read_with_the_damage_counted() {
    let Some(dir) = real() else { return };
    let bytes = std::fs::read(dir.join("mrpt_sample_velodyne_vlp16_gps.pcap")).unwrap();
    let whole = read_capture(&bytes, &ReadOptions::default()).unwrap();
    let returns = |c: &Capture| c.scans.iter().map(Vec::len).sum::<usize>();
    let strict = ReadOptions {
        strict: true,
        ..Default::default()
    };
    // The data packets' payloads: (record, payload offset).
    let mut payloads = Vec::new();
    let mut r = dsgrid_formats::pcap::PcapReader::new(&bytes).unwrap();
    while let Some(d) = r.next_datagram() {
        if d.port == 2368 {
            payloads.push((d.record, d.payload_offset));
        }
    }
    // A seeded xorshift picks the packet and the damage.
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for copy_index in 0..40 {
        let mut copy = bytes.clone();
        let k = 1 + (next() as usize) % (payloads.len() - 1);
        let (record, at) = payloads[k];
        let block = (next() % 12) as usize;
        // Five kinds of damage, as bit errors and bad firmware make them.
        let wrong = match copy_index % 5 {
            0 => at + block * 100,     // a block flag
            1 => at + 1205,            // the product id
            2 => at + 1204,            // the return mode
            3 => at + block * 100 + 3, // an azimuth's high byte: above 36000
            _ => at + 1203,            // the timestamp's high byte: out of order
        };
        copy[wrong] = match copy_index % 5 {
            3 => 0xFF,
            4 => copy[wrong].wrapping_sub(0x10),
            _ => copy[wrong] ^ 0x5A,
        };
        let c = read_capture(&copy, &ReadOptions::default())
            .unwrap_or_else(|e| panic!("copy {copy_index} refused: {e}"));
        assert_eq!(
            (
                c.corrupt + c.out_of_order + c.duplicated + c.implausible_time,
                c.packets
            ),
            (1, whole.packets - 1),
            "copy {copy_index}: {:?}",
            c.summary()
        );
        assert!(returns(&c) < returns(&whole));
        let e = read_capture(&copy, &strict).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("packet {record} (byte ")),
            "copy {copy_index}: {e}"
        );
        // Random bytes anywhere past the file header: read, never a panic or a refusal.
        let mut noisy = bytes.clone();
        for _ in 0..3 {
            let at = 24 + (next() as usize) % (noisy.len() - 24);
            noisy[at] ^= 1 + (next() % 255) as u8;
        }
        read_capture(&noisy, &ReadOptions::default())
            .unwrap_or_else(|e| panic!("a noisy copy refused: {e}"));
        // Read a chunk at a time, whatever the damage did to the record lengths: the same
        // datagrams, counts and end as read whole.
        let chunk = 1 + (next() as usize) % 5_000;
        assert_eq!(
            streamed(&noisy, chunk),
            whole_datagrams(&noisy),
            "copy {copy_index}, chunk {chunk}"
        );
    }
}

#[test]
fn free_running_sensor_clocks_are_put_on_the_capture_clock() {
    let Some(dir) = real() else { return };
    // (capture, the sensor's clock less the capture's in s, or 0 where within a second)
    for (name, sensor_less_capture) in [
        ("veloview_vlp16_test_90deg_50frames.pcap", -1430.577),
        ("rust_lidar_utils_vlp16_example.pcap", 1790.018),
        ("mrpt_sample_velodyne_vlp16_gps.pcap", 0.0),
        ("rust_lidar_utils_hdl32e_driving.pcap", 0.0),
    ] {
        let (bytes, c) = read(&dir, name);
        let shift = c.clock_shift_us as f64 * 1e-6;
        assert!(
            (shift + sensor_less_capture).abs() < 0.01,
            "{name}: {shift}"
        );
        if shift != 0.0 {
            let line = format!(
                "the sensor's clock is {:+.3} s from the capture's: scans timed on the capture's clock (shifted {} µs)",
                -shift,
                c.clock_shift_us
            );
            assert!(c.summary().contains(&line), "{:?}", c.summary());
        }
        // The first scan starts within a revolution of the capture's first record, and
        // within a second more where the sensor's clock is kept.
        let r = dsgrid_formats::pcap::PcapReader::new(&bytes)
            .unwrap()
            .next_datagram()
            .unwrap();
        let off = (c.scan_start_us[0] - r.time_us as f64).abs();
        let bound = if sensor_less_capture == 0.0 {
            1.15e6
        } else {
            1.5e5
        };
        assert!(off < bound, "{name}: {off} µs");
    }
}

#[test]
fn the_ros_drivers_packet_bags_read_as_captures() {
    use dsgrid_formats::bag::{read_sensor_topic, SensorTopic};
    use dsgrid_formats::recording::read_packets;
    use dsgrid_formats::velodyne::ReturnChoice;
    let Some(dir) = real() else { return };
    // (bag, topic, model, messages, packets, returns with both of a dual return: the
    // counts velodyne_decoder gives, checked in CI).
    for (name, topic, model, messages, packets, returns) in [
        (
            "nebula_vlp16_dual.mcap",
            "/velodyne_packets",
            Model::Vlp16,
            4,
            603,
            59_414,
        ),
        (
            "nebula_vlp32c.mcap",
            "/sensing/lidar/front/velodyne_packets",
            Model::Vlp32c,
            5,
            379,
            131_305,
        ),
    ] {
        let bytes = std::fs::read(dir.join(name)).unwrap();
        let SensorTopic::Packets(p) = read_sensor_topic(&bytes, topic).unwrap() else {
            panic!("{name}: expected packets");
        };
        assert_eq!(
            (p.firsts.len(), p.packets.len()),
            (messages, packets),
            "{name}"
        );
        let options = ReadOptions {
            choice: ReturnChoice::Both,
            ..ReadOptions::default()
        };
        let c = read_packets(&p, &options).unwrap();
        assert_eq!(c.model, model, "{name}");
        assert_eq!(c.packets, packets, "{name}: {:?}", c.summary());
        assert_eq!(
            c.scans.iter().map(Vec::len).sum::<usize>(),
            returns,
            "{name}"
        );
        assert!(c.summary()[0].contains(&format!("VelodyneScan on {topic}")));
        // The scans start at the packets' own time, within the bag's span (its folder's name
        // is its first stamp, in ns).
        let first_s = p.packets[0].0 as f64 * 1e-6;
        assert!(
            (c.scan_start_us[0] * 1e-6 - first_s).abs() < 0.2,
            "{name}: {} vs {first_s}",
            c.scan_start_us[0] * 1e-6
        );
        assert!((1.67e9..1.72e9).contains(&first_s), "{name}: {first_s}");
        // A bag's packet is named by its message.
        assert_eq!(
            c.place(p.firsts[2] + 5, 1205),
            "message 2, packet 5 (byte 1205 of its data)"
        );
    }
    // A damaged packet of a bag: skipped and named by its message; strict refuses it.
    let bytes = std::fs::read(dir.join("nebula_vlp16_dual.mcap")).unwrap();
    let SensorTopic::Packets(mut p) = read_sensor_topic(&bytes, "/velodyne_packets").unwrap()
    else {
        panic!()
    };
    let k = p.firsts[1] + 3;
    p.packets[k].1[100] = 0;
    let c = read_packets(&p, &ReadOptions::default()).unwrap();
    assert_eq!(c.corrupt, 1);
    let line = c
        .summary()
        .into_iter()
        .find(|l| l.contains("message 1, packet 3"))
        .unwrap();
    assert!(line.contains("(byte 100 of its data)"), "{line}");
    let strict = ReadOptions {
        strict: true,
        ..ReadOptions::default()
    };
    let e = read_packets(&p, &strict).unwrap_err().to_string();
    assert!(
        e.starts_with("topic /velodyne_packets, message 1, packet 3 (byte 100 of its data): "),
        "{e}"
    );
    // The VLP-16 bag is dual-return; the VLP-32C one keeps the front half of each turn
    // (270° → 90°), a gap of 75 packets between messages: each message two scans, cut at
    // the front and at the gap.
    let bytes = std::fs::read(dir.join("nebula_vlp32c.mcap")).unwrap();
    let SensorTopic::Packets(p) =
        read_sensor_topic(&bytes, "/sensing/lidar/front/velodyne_packets").unwrap()
    else {
        panic!()
    };
    let c = read_packets(&p, &ReadOptions::default()).unwrap();
    assert_eq!((c.gaps, c.missing), (4, 300));
    assert!((10..=11).contains(&c.scans.len()), "{}", c.scans.len());
    for scan in &c.scans {
        let span = scan.last().unwrap().time_us - scan[0].time_us;
        assert!(span < 30_000.0, "a scan across a gap: {span} µs");
    }
}

/// The records of a classic pcap: (start of the header, end of the frame).
fn records(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut at = 24;
    while at + 16 <= bytes.len() {
        let len = u32::from_le_bytes(bytes[at + 8..at + 12].try_into().unwrap()) as usize;
        out.push((at, at + 16 + len));
        at += 16 + len;
    }
    out
}

/// Damage that used to cost a capture most of its packets: a run of records copied to the
/// start, one timestamp or azimuth bit flipped, a record length set to 1, a zeroed run of
/// 1,000 bytes, a record declaring 4 GiB. Each copy keeps ≥ 95 % of the packets, counts what it
/// dropped, reads the same whole and a chunk at a time, and is refused under `strict`,
/// naming the record and byte.
#[test]
fn damage_costs_the_packets_it_hits_not_the_rest_of_the_capture() {
    let Some(dir) = real() else { return };
    let strict = ReadOptions {
        strict: true,
        ..Default::default()
    };
    for name in [
        "rust_lidar_utils_hdl32e_driving.pcap",
        "mrpt_sample_velodyne_vlp16_gps.pcap",
        "veloview_vlp16_test_90deg_50frames.pcap",
    ] {
        let (bytes, whole) = read(&dir, name);
        assert_eq!(whole.damage.places + whole.implausible_time, 0, "{name}");
        let recs = records(&bytes);
        let data: Vec<usize> = (0..recs.len())
            .filter(|&k| recs[k].1 - recs[k].0 == 16 + 42 + 1206)
            .collect();
        let mut cases: Vec<(&str, Vec<u8>)> = Vec::new();
        // 20 records of the end copied to the start (their timestamps in the future).
        let mut copy = bytes[..24].to_vec();
        let n = recs.len();
        for &(a, b) in &recs[n - 20..] {
            copy.extend_from_slice(&bytes[a..b]);
        }
        copy.extend_from_slice(&bytes[24..]);
        cases.push(("20 records of the end copied to the start", copy));
        // The first 20 records repeated.
        let mut copy = bytes[..recs[20].0].to_vec();
        copy.extend_from_slice(&bytes[24..]);
        cases.push(("the first 20 records repeated", copy));
        // One bit of a packet's timestamp flipped (2^24 µs: 16.8 s in the future).
        let mut copy = bytes.clone();
        let p = recs[data[data.len() / 5]].0 + 16 + 42;
        copy[p + 1203] ^= 0x01;
        cases.push(("a timestamp bit flipped", copy));
        // One bit of an azimuth flipped (2^12: 41°) in block 6, within 0–36,000.
        let mut copy = bytes.clone();
        let p = recs[data[data.len() / 4]].0 + 16 + 42;
        let az = u16::from_le_bytes([copy[p + 602], copy[p + 603]]);
        copy[p + 602..p + 604].copy_from_slice(&((az ^ (1 << 12)) % 36_000).to_le_bytes());
        cases.push(("an azimuth bit flipped", copy));
        // A record's length set to 1.
        let mut copy = bytes.clone();
        let r = recs[data[data.len() / 3]].0;
        copy[r + 8..r + 12].copy_from_slice(&1u32.to_le_bytes());
        cases.push(("a record length set to 1", copy));
        // 1,000 bytes zeroed from the middle of a record.
        let mut copy = bytes.clone();
        let z = recs[data[data.len() / 2]].0 + 500;
        copy[z..z + 1000].fill(0);
        cases.push(("1,000 bytes zeroed", copy));
        // A record declaring 4 GiB.
        let mut copy = bytes.clone();
        let r = recs[data[2 * data.len() / 3]].0;
        copy[r + 8..r + 16].copy_from_slice(&[0xFF; 8]);
        cases.push(("a record declaring 4 GiB", copy));
        for (what, copy) in &cases {
            let c = read_capture(copy, &ReadOptions::default())
                .unwrap_or_else(|e| panic!("{name}, {what}: refused: {e}"));
            let dropped = c.corrupt + c.out_of_order + c.duplicated + c.implausible_time;
            assert!(
                c.packets * 100 >= whole.packets * 95 && c.packets <= whole.packets,
                "{name}, {what}: {} of {} packets: {:?}",
                c.packets,
                whole.packets,
                c.summary()
            );
            assert!(
                dropped + c.damage.places > 0,
                "{name}, {what}: nothing counted: {:?}",
                c.summary()
            );
            assert!(c.missing < 50, "{name}, {what}: {:?}", c.summary());
            if what.contains("azimuth") {
                assert_eq!((c.corrupt, dropped), (1, 1), "{name}: {:?}", c.summary());
            }
            if what.contains("repeated") || what.contains("copied") {
                assert!(
                    c.packets == whole.packets && c.duplicated == dropped && dropped >= 17,
                    "{name}, {what}: {:?}",
                    c.summary()
                );
            }
            assert!(c.summary().iter().any(|l| l.starts_with("skipped: ")));
            assert_eq!(
                streamed(copy, 4_096),
                whole_datagrams(copy),
                "{name}, {what}"
            );
            let e = read_capture(copy, &strict)
                .expect_err(&format!("{name}, {what}: accepted under strict"))
                .to_string();
            assert!(
                (e.starts_with("packet ") || e.starts_with("record ")) && e.contains("(byte "),
                "{name}, {what}: {e}"
            );
        }
    }
}
