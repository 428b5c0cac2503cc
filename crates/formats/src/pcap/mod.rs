//! Classic libpcap capture files (the format of `tcpdump -w`; "pcap" for VeloView and
//! velodyne_decoder) of Ethernet frames carrying IPv4/UDP datagrams.
//!
//! A file is a 24-byte global header (magic 0xA1B2C3D4 little-endian: µs timestamps;
//! version 2.4; snap length; link type 1, Ethernet) and records of a 16-byte header (capture
//! time in s and µs, captured and original length) followed by the frame: a 14-byte
//! Ethernet header (destination, source MAC, ethertype 0x0800), a 20-byte IPv4 header (with
//! its checksum), an 8-byte UDP header (checksum 0: none, which IPv4 allows) and the payload.
//!
//! [`PcapReader`] reads such files back — either byte order, µs or ns timestamps, Ethernet
//! with or without 802.1Q VLAN tags — and yields the UDP datagrams with their capture time;
//! frames that are not IPv4/UDP are counted, a truncated last record is counted, not fatal;
//! a damaged record header (a corrupt length, a zeroed run) is skipped by searching forward
//! for the next record, the bytes skipped counted ([`Damage`]; the rules are in `resync`).
//! [`PcapStream`] reads the same from a file a chunk at a time, holding a bounded part of it.
//!
//! It reads pcapng too (Wireshark's default; IETF draft-ietf-opsawg-pcapng): a sequence of
//! blocks, each `type, total length, body, total length` (32-bit words in the byte order
//! of its section, bodies padded to 4 bytes). A Section Header Block (type 0x0A0D0D0A,
//! byte-order magic 0x1A2B3C4D) opens each section; Interface Description Blocks (type 1)
//! give each interface's link type and timestamp resolution (option `if_tsresol`, code 9:
//! 10⁻ⁿ s, or 2⁻ⁿ s with the high bit set; µs by default); Enhanced Packet Blocks (type 6:
//! interface, 64-bit timestamp, captured and original length, the frame) and Simple Packet
//! Blocks (type 3: original length, the frame, interface 0, no time) hold the frames. Other
//! blocks (names, statistics, comments) are skipped; frames of an interface that is not
//! Ethernet are counted with the foreign ones.

mod cursor;
mod frame;
mod reader;
mod resync;
mod stream;
mod window;
mod writer;

pub use cursor::Damage;
pub use frame::{ipv4_checksum, CaptureFormat, Datagram, PcapError, HEADERS, LINKTYPE_ETHERNET};
pub use reader::PcapReader;
pub use resync::{MAX_BLOCK_BYTES, MAX_RECORD_BYTES, RESYNC_CLOCK_S};
pub use stream::PcapStream;
pub use writer::{Endpoint, PcapWriter};

#[cfg(test)]
mod tests {
    use super::*;

    /// Raw Velodyne payloads without pcap records: refused, saying what they look like
    /// (whole in memory and streamed, where the first window holds 28 bytes); other bytes
    /// are refused without the hint.
    #[test]
    fn raw_velodyne_payloads_are_named_as_such() {
        let mut packet = vec![0u8; 1206];
        for k in 0..12 {
            packet[k * 100..k * 100 + 2].copy_from_slice(&[0xFF, 0xEE]);
            packet[k * 100 + 2..k * 100 + 4].copy_from_slice(&(k as u16 * 40).to_le_bytes());
        }
        let raw = packet.repeat(3);
        let hint = "look like raw Velodyne data packets";
        let whole = PcapReader::new(&raw).err().unwrap().to_string();
        assert!(
            whole.contains("not a pcap capture") && whole.contains(hint),
            "{whole}"
        );
        let streamed = PcapStream::new(std::io::Cursor::new(raw.clone()))
            .err()
            .unwrap()
            .to_string();
        assert!(streamed.contains(hint), "{streamed}");
        let mut text = b"not a capture at all, just some words".to_vec();
        text.resize(300, b' ');
        let e = PcapReader::new(&text).err().unwrap().to_string();
        assert!(e.contains("not a pcap capture") && !e.contains(hint), "{e}");
        // The flag but no block 100 bytes on: not taken for payloads.
        let mut one = raw.clone();
        one[100] = 0;
        assert!(!PcapReader::new(&one)
            .err()
            .unwrap()
            .to_string()
            .contains(hint));
    }

    #[test]
    fn header_and_record_layout() {
        let mut w = PcapWriter::new(Vec::new()).unwrap();
        let from = Endpoint {
            mac: [0x60, 0x76, 0x88, 0, 0, 1],
            ip: [192, 168, 1, 201],
            port: 2368,
        };
        w.write_udp(1_767_225_600_123_456, &from, 2368, &[1, 2, 3])
            .unwrap();
        let b = w.finish().unwrap();
        assert_eq!(b[..4], [0xD4, 0xC3, 0xB2, 0xA1]);
        assert_eq!(b[20..24], [1, 0, 0, 0]);
        // Record header: seconds, µs, lengths 45 = 42 + 3.
        assert_eq!(
            u32::from_le_bytes(b[24..28].try_into().unwrap()),
            1_767_225_600
        );
        assert_eq!(u32::from_le_bytes(b[28..32].try_into().unwrap()), 123_456);
        assert_eq!(u32::from_le_bytes(b[32..36].try_into().unwrap()), 45);
        let frame = &b[40..];
        assert_eq!(frame.len(), 45);
        assert_eq!(frame[12..14], [0x08, 0x00]);
        // The IPv4 header sums to 0xFFFF with its checksum in place: checksumming it again
        // gives 0 (checked against the RFC 1071 example below).
        let ip: [u8; 20] = frame[14..34].try_into().unwrap();
        assert_eq!(ipv4_checksum(&ip), 0);
        assert_eq!(ip[12..16], [192, 168, 1, 201]);
        // UDP: ports 2368 → 2368, length 11, then the payload.
        assert_eq!(frame[34..40], [0x09, 0x40, 0x09, 0x40, 0, 11]);
        assert_eq!(frame[42..], [1, 2, 3]);
        // A known checksum (RFC 1071 example header).
        let h = [
            0x45, 0x00, 0x00, 0x73, 0x00, 0x00, 0x40, 0x00, 0x40, 0x11, 0, 0, 0xC0, 0xA8, 0x00,
            0x01, 0xC0, 0xA8, 0x00, 0xC7,
        ];
        assert_eq!(ipv4_checksum(&h), 0xB861);
        // Read back: one datagram; a cut-off second record is counted, not fatal.
        let mut two = b.clone();
        two.extend_from_slice(&b[24..24 + 20]);
        let mut r = PcapReader::new(&two).unwrap();
        let d = r.next_datagram().unwrap();
        assert_eq!(
            (d.record, d.offset, d.time_us),
            (0, 24, 1_767_225_600_123_456)
        );
        assert_eq!(
            (d.source, d.port, d.payload),
            ([192, 168, 1, 201], 2368, &[1u8, 2, 3][..])
        );
        assert!(r.next_datagram().is_none() && r.truncated());
        assert!(PcapReader::new(&b[..10])
            .unwrap_err()
            .to_string()
            .contains("24-byte"));
        assert!(PcapReader::new(&[0u8; 30])
            .unwrap_err()
            .to_string()
            .contains("magic"));
    }

    /// How a classic capture ends — cleanly, with a few stray bytes, with an empty last
    /// record — and nanosecond timestamps, read whole and a chunk at a time alike.
    #[test]
    fn record_ends_and_nanosecond_timestamps() {
        let from = Endpoint {
            mac: [0; 6],
            ip: [10, 0, 0, 2],
            port: 2368,
        };
        let mut w = PcapWriter::new(Vec::new()).unwrap();
        w.write_udp(1_767_225_600_123_456, &from, 2368, &[1, 2, 3])
            .unwrap();
        let clean = w.finish().unwrap();
        // (datagram times, foreign frames, truncated), whole and at a 7-byte chunk.
        let read = |bytes: &[u8]| {
            let mut r = PcapReader::new(bytes).unwrap();
            let mut times = Vec::new();
            while let Some(d) = r.next_datagram() {
                times.push(d.time_us);
            }
            let whole = (times, r.foreign(), r.truncated());
            let mut s = PcapStream::with_chunk(bytes, 7).unwrap();
            let mut times = Vec::new();
            while let Some(d) = s.next_datagram() {
                times.push(d.time_us);
            }
            assert_eq!((times, s.foreign(), s.truncated()), whole);
            whole
        };
        assert_eq!(read(&clean), (vec![1_767_225_600_123_456], 0, false));
        let mut stray = clean.clone();
        stray.extend_from_slice(&[0; 5]);
        assert_eq!(read(&stray), (vec![1_767_225_600_123_456], 0, true));
        // An empty last record: a frame, not IPv4/UDP, and the file whole.
        let mut empty = clean.clone();
        for v in [1_767_225_601u32, 0, 0, 0] {
            empty.extend_from_slice(&v.to_le_bytes());
        }
        assert_eq!(read(&empty), (vec![1_767_225_600_123_456], 1, false));
        // Nanosecond resolution (magic 4D 3C B2 A1): 123,456,789 ns is 123,456 µs.
        let mut ns = clean.clone();
        ns[..4].copy_from_slice(&[0x4D, 0x3C, 0xB2, 0xA1]);
        ns[28..32].copy_from_slice(&123_456_789u32.to_le_bytes());
        assert_eq!(read(&ns), (vec![1_767_225_600_123_456], 0, false));
    }

    /// A pcapng block: type, total length, body padded to 4 bytes, total length.
    fn block(kind: u32, body: &[u8]) -> Vec<u8> {
        let padded = body.len().div_ceil(4) * 4;
        let len = (12 + padded) as u32;
        let mut b = kind.to_le_bytes().to_vec();
        b.extend_from_slice(&len.to_le_bytes());
        b.extend_from_slice(body);
        b.resize(8 + padded, 0);
        b.extend_from_slice(&len.to_le_bytes());
        b
    }

    #[test]
    fn pcapng_gives_the_datagrams_of_the_same_frames() {
        let from = Endpoint {
            mac: [0x60, 0x76, 0x88, 0, 0, 1],
            ip: [192, 168, 1, 201],
            port: 2368,
        };
        let mut w = PcapWriter::new(Vec::new()).unwrap();
        w.write_udp(1_767_225_600_123_456, &from, 2368, &[7; 30])
            .unwrap();
        w.write_udp(1_767_225_600_223_456, &from, 8308, &[9; 12])
            .unwrap();
        let classic = w.finish().unwrap();
        let frame = |k: usize| {
            let mut at = 24;
            for _ in 0..k {
                at +=
                    16 + u32::from_le_bytes(classic[at + 8..at + 12].try_into().unwrap()) as usize;
            }
            let len = u32::from_le_bytes(classic[at + 8..at + 12].try_into().unwrap()) as usize;
            classic[at + 16..at + 16 + len].to_vec()
        };
        // Section header (byte-order magic, version 1.0, unknown section length), an
        // Ethernet interface with if_tsresol 9 (ns), a comment block, two enhanced packets.
        let mut shb = 0x1A2B_3C4Du32.to_le_bytes().to_vec();
        shb.extend_from_slice(&[1, 0, 0, 0]);
        shb.extend_from_slice(&u64::MAX.to_le_bytes());
        let mut ng = block(0x0A0D_0D0A, &shb);
        let mut idb = vec![1, 0, 0, 0, 0xFF, 0xFF, 0, 0];
        idb.extend_from_slice(&[9, 0, 1, 0, 9, 0, 0, 0, 0, 0, 0, 0]);
        ng.extend(block(1, &idb));
        ng.extend(block(0x0000_0BAD, b"a custom block"));
        for (k, t_us) in [
            (0usize, 1_767_225_600_123_456u64),
            (1, 1_767_225_600_223_456),
        ] {
            let f = frame(k);
            let ns = t_us * 1000;
            let mut epb = 0u32.to_le_bytes().to_vec();
            epb.extend_from_slice(&((ns >> 32) as u32).to_le_bytes());
            epb.extend_from_slice(&(ns as u32).to_le_bytes());
            epb.extend_from_slice(&(f.len() as u32).to_le_bytes());
            epb.extend_from_slice(&(f.len() as u32).to_le_bytes());
            epb.extend_from_slice(&f);
            ng.extend(block(6, &epb));
        }
        // A datagram's fields, its payload checked to sit where it says in the file.
        let row = |bytes: &[u8], d: &Datagram<'_>| {
            assert_eq!(
                &bytes[d.payload_offset..d.payload_offset + d.payload.len()],
                d.payload
            );
            (d.time_us, d.source, d.port, d.payload.to_vec())
        };
        let read = |bytes: &[u8]| {
            let mut r = PcapReader::new(bytes).unwrap();
            let mut out = Vec::new();
            while let Some(d) = r.next_datagram() {
                out.push(row(bytes, &d));
            }
            (out, r.format(), r.truncated())
        };
        // Read a chunk at a time, from a byte to more than the file: the same datagrams,
        // offsets, format and end.
        let streamed = |bytes: &[u8], chunk: usize| {
            let mut r = PcapStream::with_chunk(bytes, chunk).unwrap();
            let mut out = Vec::new();
            while let Some(d) = r.next_datagram() {
                out.push(row(bytes, &d));
            }
            assert!(r.error().is_none());
            (out, r.format(), r.truncated())
        };
        for bytes in [
            &classic[..],
            &ng,
            &ng[..ng.len() - 10],
            &classic[..classic.len() - 3],
        ] {
            for chunk in [1, 5, 64, 4096] {
                assert_eq!(streamed(bytes, chunk), read(bytes), "chunk {chunk}");
            }
        }
        assert!(PcapStream::new(&classic[..10])
            .err()
            .unwrap()
            .to_string()
            .contains("24-byte"));
        let (a, fa, _) = read(&classic);
        let (b, fb, truncated) = read(&ng);
        assert_eq!((fa, fb), (CaptureFormat::Pcap, CaptureFormat::PcapNg));
        assert_eq!(a, b);
        assert!(!truncated && a.len() == 2);
        // A block cut short: counted, not fatal; a wrong byte-order magic: an error.
        let (cut, _, truncated) = read(&ng[..ng.len() - 10]);
        assert_eq!((cut.len(), truncated), (1, true));
        let mut bad = ng.clone();
        bad[8] = 0;
        assert!(PcapReader::new(&bad)
            .unwrap_err()
            .to_string()
            .contains("byte-order magic"));
    }

    /// A damaged block or record header costs the records it hides: the reading searches on
    /// to the next one, whole and a chunk at a time alike, and counts the bytes skipped.
    #[test]
    fn a_damaged_header_is_skipped_to_the_next_record() {
        let from = Endpoint {
            mac: [0; 6],
            ip: [10, 0, 0, 2],
            port: 2368,
        };
        let mut w = PcapWriter::new(Vec::new()).unwrap();
        for k in 0..6u64 {
            w.write_udp(
                1_767_225_600_000_000 + 1327 * k,
                &from,
                2368,
                &[k as u8; 60],
            )
            .unwrap();
        }
        let classic = w.finish().unwrap();
        let record = 16 + 42 + 60;
        // pcapng of the same frames: section, interface, six enhanced packet blocks.
        let mut shb = 0x1A2B_3C4Du32.to_le_bytes().to_vec();
        shb.extend_from_slice(&[1, 0, 0, 0]);
        shb.extend_from_slice(&u64::MAX.to_le_bytes());
        let mut ng = block(0x0A0D_0D0A, &shb);
        ng.extend(block(1, &[1, 0, 0, 0, 0xFF, 0xFF, 0, 0]));
        let mut epbs = Vec::new();
        for k in 0..6 {
            let at = 24 + k * record;
            let f = &classic[at + 16..at + record];
            let mut epb = vec![0u8; 12];
            epb.extend_from_slice(&(f.len() as u32).to_le_bytes());
            epb.extend_from_slice(&(f.len() as u32).to_le_bytes());
            epb.extend_from_slice(f);
            epbs.push(ng.len());
            ng.extend(block(6, &epb));
        }
        let payloads = |bytes: &[u8], chunk: usize| {
            let mut r = PcapReader::new(bytes).unwrap();
            let mut whole = Vec::new();
            while let Some(d) = r.next_datagram() {
                whole.push(d.payload[0]);
            }
            let mut s = PcapStream::with_chunk(bytes, chunk).unwrap();
            let mut streamed = Vec::new();
            while let Some(d) = s.next_datagram() {
                streamed.push(d.payload[0]);
            }
            assert_eq!(s.damage(), r.damage());
            assert_eq!(streamed, whole, "chunk {chunk}");
            (whole, r.damage().clone(), r.truncated())
        };
        // Classic: record 2's captured length set to 7; record 4's header zeroed.
        let mut bad = classic.clone();
        let r2 = 24 + 2 * record;
        bad[r2 + 8..r2 + 12].copy_from_slice(&7u32.to_le_bytes());
        let r4 = 24 + 4 * record;
        bad[r4..r4 + 16].fill(0);
        for chunk in [1, 40, 4096] {
            let (got, damage, truncated) = payloads(&bad, chunk);
            assert_eq!(got, vec![0, 1, 3, 5]);
            assert_eq!(
                (damage.places, damage.bytes, truncated),
                (2, 2 * record, false)
            );
            let (rec, at, skipped, why) = damage.first.clone().unwrap();
            assert_eq!((rec, at, skipped), (2, r2, record));
            assert!(why.contains("declaring 7 of 102 bytes"), "{why}");
        }
        // A record declaring more than a capture holds, as the last: skipped to the end.
        let mut last = classic.clone();
        let r5 = 24 + 5 * record;
        last[r5 + 8..r5 + 16].copy_from_slice(&[0xFF; 8]);
        let (got, damage, truncated) = payloads(&last, 64);
        assert_eq!(
            (got.len(), damage.places, damage.bytes, truncated),
            (5, 1, record, false)
        );
        // A record cut off by the end of the file is a truncated last record, not damage.
        let (got, damage, truncated) = payloads(&classic[..classic.len() - 9], 64);
        assert_eq!((got.len(), damage.places, truncated), (5, 0, true));
        // pcapng: block 1's closing length wrong, block 3's length not a multiple of 4.
        let mut bad = ng.clone();
        let b1 = epbs[1];
        let len = u32::from_le_bytes(bad[b1 + 4..b1 + 8].try_into().unwrap()) as usize;
        bad[b1 + len - 4] ^= 0x10;
        let b3 = epbs[3];
        bad[b3 + 4] ^= 0x01;
        for chunk in [1, 33, 4096] {
            let (got, damage, truncated) = payloads(&bad, chunk);
            assert_eq!(got, vec![0, 2, 4, 5]);
            assert_eq!(
                (damage.places, damage.bytes, truncated),
                (2, 2 * len, false)
            );
            assert!(damage.first.unwrap().3.contains("closing length"));
        }
    }
}
