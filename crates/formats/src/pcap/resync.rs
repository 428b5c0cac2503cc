//! Whether the bytes at a place in a capture are a record (pcap) or block (pcapng) header,
//! and the search forward for the next one after a header that is not: a damaged length
//! or a zeroed run then costs the records it hides, not the rest of the file.
//!
//! A classic record header is *impossible* when its 16 bytes are all zero, when it declares
//! more than [`MAX_RECORD_BYTES`] captured or original bytes, or more captured than original
//! bytes. It is *doubtful* when its captured length is neither the original one nor the
//! snap length (the only two a capture writes) or its sub-second field is a second or more:
//! a doubtful header is taken only where the header it leads to is neither (or the file
//! ends exactly there). A record found by the search must be more: neither impossible nor
//! doubtful, timed within [`RESYNC_CLOCK_S`] of the last record read, and an Ethernet
//! frame of IPv4/UDP (the header that follows it is not asked for: it may be damaged too).
//!
//! A pcapng block is impossible when its total length is under 12 bytes, not a multiple of
//! 4, over [`MAX_BLOCK_BYTES`], or differs from the copy that closes the block. The search
//! takes a block of a known type whose two lengths agree.

use super::frame::{udp, HEADERS};
use super::window::Window;

/// The most bytes a classic record may declare: libpcap's largest snap length.
pub const MAX_RECORD_BYTES: usize = 262_144;
/// The most bytes a pcapng block may declare.
pub const MAX_BLOCK_BYTES: usize = 16 << 20;
/// How far from the last record read (s) a record found by the search may be timed.
pub const RESYNC_CLOCK_S: u64 = 3_600;

/// The fields of a classic record header.
#[derive(Debug, Clone, Copy)]
pub(super) struct RecordHeader {
    /// Seconds.
    pub secs: u32,
    /// Sub-second units (µs or ns).
    pub frac: u32,
    /// Captured bytes.
    pub captured: usize,
    /// Original bytes.
    pub original: usize,
}

/// What a header is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) enum Verdict {
    /// A header to read.
    Sound,
    /// Not a header: why.
    Damaged(String),
    /// The window must hold more of the file to tell.
    Starved,
}

/// What a classic capture's global header says about its records.
#[derive(Debug, Clone, Copy)]
pub(super) struct Rules {
    /// The snap length.
    pub snap: usize,
    /// Sub-second units per second (10⁶ or 10⁹).
    pub units: u32,
}

impl Rules {
    /// Why a header cannot be one, if it cannot.
    pub fn impossible(&self, h: &RecordHeader, raw: &[u8]) -> Option<String> {
        if raw.iter().all(|&b| b == 0) {
            return Some("a record header of zeros".into());
        }
        if h.captured > MAX_RECORD_BYTES || h.original > MAX_RECORD_BYTES {
            return Some(format!(
                "a record header declaring {} captured and {} original bytes, more than the {MAX_RECORD_BYTES} a capture holds",
                h.captured, h.original
            ));
        }
        if h.captured > h.original {
            return Some(format!(
                "a record header declaring {} captured bytes of a {}-byte frame",
                h.captured, h.original
            ));
        }
        None
    }

    /// Whether a header that is possible needs the next one to confirm it.
    pub fn doubtful(&self, h: &RecordHeader) -> bool {
        (h.captured != h.original && h.captured != self.snap) || h.frac >= self.units
    }

    /// Neither impossible nor doubtful.
    pub fn clean(&self, h: &RecordHeader, raw: &[u8]) -> bool {
        self.impossible(h, raw).is_none() && !self.doubtful(h)
    }
}

/// Reads the classic record header at file offset `at` (the window holds its 16 bytes).
pub(super) type ReadHeader<'f> = &'f dyn Fn(&Window<'_>, usize) -> RecordHeader;

/// Whether the record header at `at` is one to read: possible, and, where doubtful,
/// confirmed by the header its length leads to.
pub(super) fn judge_record(
    w: &Window<'_>,
    at: usize,
    rules: &Rules,
    header: ReadHeader<'_>,
) -> Verdict {
    let h = header(w, at);
    if let Some(why) = rules.impossible(&h, w.slice(at, 16)) {
        return Verdict::Damaged(why);
    }
    if !rules.doubtful(&h) {
        return Verdict::Sound;
    }
    let next = at + 16 + h.captured;
    if next + 16 > w.end() {
        if !w.complete {
            return Verdict::Starved;
        }
        return if next == w.end() {
            Verdict::Sound
        } else {
            Verdict::Damaged(format!(
                "a record header declaring {} of {} bytes (sub-second field {}) that leads past the file's end",
                h.captured, h.original, h.frac
            ))
        };
    }
    if rules.clean(&header(w, next), w.slice(next, 16)) {
        Verdict::Sound
    } else {
        Verdict::Damaged(format!(
            "a record header declaring {} of {} bytes (sub-second field {}) whose length leads to no record header at byte {next}",
            h.captured, h.original, h.frac
        ))
    }
}

/// Where the search stands.
pub(super) enum Found {
    /// A record header to read at this file offset.
    At(usize),
    /// None in the file from the search's start on.
    None,
    /// The window ends before the search could tell: go on from this offset with more.
    Starved(usize),
}

/// The first classic record from `from` on that the search takes (see the module's
/// rules); `last_secs` is the last record read's time.
pub(super) fn search_record(
    w: &Window<'_>,
    from: usize,
    rules: &Rules,
    header: ReadHeader<'_>,
    last_secs: Option<u32>,
) -> Found {
    let mut r = from;
    loop {
        if r + 16 > w.end() {
            return if w.complete {
                Found::None
            } else {
                Found::Starved(r)
            };
        }
        let h = header(w, r);
        let timed = last_secs.is_none_or(|t| u64::from(h.secs.abs_diff(t)) <= RESYNC_CLOCK_S);
        if timed && h.captured >= HEADERS && rules.clean(&h, w.slice(r, 16)) {
            let next = r + 16 + h.captured;
            if next > w.end() && !w.complete {
                return Found::Starved(r);
            }
            if next <= w.end() && udp(w.slice(r + 16, h.captured)).is_some() {
                return Found::At(r);
            }
        }
        r += 1;
    }
}

/// pcapng block types the search takes: section header, interface description, packet,
/// simple packet, name resolution, interface statistics, enhanced packet, systemd journal,
/// decryption secrets, custom.
const BLOCK_TYPES: [u32; 11] = [
    0x0A0D_0D0A,
    1,
    2,
    3,
    4,
    5,
    6,
    9,
    10,
    0x0000_0BAD,
    0x4000_0BAD,
];

/// Reads a pcapng word at a file offset (the window holds it) in the section's byte order.
pub(super) type ReadWord<'f> = &'f dyn Fn(&Window<'_>, usize) -> u32;

/// Whether the pcapng block at `at` is one to read (its 12 first bytes are in the window).
pub(super) fn judge_block(w: &Window<'_>, at: usize, word: ReadWord<'_>) -> Verdict {
    let len = word(w, at + 4) as usize;
    if len < 12 || len % 4 != 0 || len > MAX_BLOCK_BYTES {
        return Verdict::Damaged(format!(
            "a block declaring {len} bytes (expected a multiple of 4 from 12 to {MAX_BLOCK_BYTES})"
        ));
    }
    if at + len > w.end() {
        return Verdict::Starved;
    }
    let close = word(w, at + len - 4) as usize;
    if close != len {
        return Verdict::Damaged(format!(
            "a block declaring {len} bytes whose closing length says {close}"
        ));
    }
    Verdict::Sound
}

/// The first pcapng block from `from` on of a known type whose lengths agree.
pub(super) fn search_block(w: &Window<'_>, from: usize, word: ReadWord<'_>) -> Found {
    let mut r = from;
    loop {
        if r + 12 > w.end() {
            return if w.complete {
                Found::None
            } else {
                Found::Starved(r)
            };
        }
        if BLOCK_TYPES.contains(&word(w, r)) {
            match judge_block(w, r, word) {
                Verdict::Sound => return Found::At(r),
                Verdict::Starved if !w.complete => return Found::Starved(r),
                _ => {}
            }
        }
        r += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A classic little-endian record header.
    fn header(secs: u32, frac: u32, captured: usize, original: usize) -> Vec<u8> {
        [secs, frac, captured as u32, original as u32]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect()
    }

    fn read(w: &Window<'_>, at: usize) -> RecordHeader {
        let u = |k: usize| u32::from_le_bytes(w.slice(at + k, 4).try_into().unwrap());
        RecordHeader {
            secs: u(0),
            frac: u(4),
            captured: u(8) as usize,
            original: u(12) as usize,
        }
    }

    /// An Ethernet frame of IPv4/UDP with `n` payload bytes.
    fn frame(n: usize) -> Vec<u8> {
        let mut f = vec![0u8; 42 + n];
        f[12..14].copy_from_slice(&[0x08, 0x00]);
        f[14] = 0x45;
        f[16..18].copy_from_slice(&((28 + n) as u16).to_be_bytes());
        f[23] = 17;
        f[38..40].copy_from_slice(&((8 + n) as u16).to_be_bytes());
        f
    }

    /// A record: its header and frame.
    fn record(secs: u32, frac: u32, n: usize) -> Vec<u8> {
        let f = frame(n);
        let mut r = header(secs, frac, f.len(), f.len());
        r.extend(f);
        r
    }

    const RULES: Rules = Rules {
        snap: 65_535,
        units: 1_000_000,
    };

    fn h(captured: usize, original: usize, frac: u32) -> RecordHeader {
        RecordHeader {
            secs: 1,
            frac,
            captured,
            original,
        }
    }

    #[test]
    fn impossible_doubtful_and_clean_headers() {
        let raw = [1u8; 16];
        let m = MAX_RECORD_BYTES;
        assert!(RULES.impossible(&h(0, 0, 0), &[0; 16]).is_some());
        assert!(RULES.impossible(&h(m, m, 0), &raw).is_none());
        assert!(RULES.impossible(&h(m + 5, m + 5, 0), &raw).is_some());
        assert!(RULES.impossible(&h(100, m + 1, 0), &raw).is_some());
        assert!(RULES.impossible(&h(101, 100, 0), &raw).is_some());
        assert!(RULES.impossible(&h(100, 100, 0), &raw).is_none());
        // Captured neither the original nor the snap length, or a sub-second field of a
        // second: possible, doubtful, not clean.
        assert!(RULES.doubtful(&h(60, 100, 0)) && !RULES.clean(&h(60, 100, 0), &raw));
        assert!(!RULES.doubtful(&h(65_535, 70_000, 0)));
        assert!(RULES.doubtful(&h(100, 100, 1_000_000)));
        assert!(!RULES.doubtful(&h(100, 100, 999_999)) && RULES.clean(&h(100, 100, 5), &raw));
    }

    #[test]
    fn a_doubtful_header_is_judged_by_where_it_leads() {
        // A record whose sub-second field reads 1.5 s (doubtful), then a sound record.
        let doubtful = record(10, 1_500_000, 20);
        let mut file = doubtful.clone();
        file.extend(record(10, 5, 20));
        let w = Window::whole(&file);
        assert_eq!(judge_record(&w, 0, &RULES, &read), Verdict::Sound);
        // Then garbage where the next header would be.
        let mut bad = doubtful.clone();
        bad.extend([0xAB; 40]);
        let w = Window::whole(&bad);
        assert!(matches!(
            judge_record(&w, 0, &RULES, &read),
            Verdict::Damaged(_)
        ));
        // The last record of the file, ending at its end: sound; ending 8 bytes short of
        // a header: damaged.
        let w = Window::whole(&doubtful);
        assert_eq!(judge_record(&w, 0, &RULES, &read), Verdict::Sound);
        let mut short = doubtful.clone();
        short.extend([1; 8]);
        let w = Window::whole(&short);
        assert!(matches!(
            judge_record(&w, 0, &RULES, &read),
            Verdict::Damaged(_)
        ));
        // The next header the file's last 16 bytes (a record of no bytes): read, sound.
        let mut last = doubtful.clone();
        last.extend(header(10, 6, 0, 0));
        let w = Window::whole(&last);
        assert_eq!(judge_record(&w, 0, &RULES, &read), Verdict::Sound);
        // A window that stops short: more is needed.
        let w = Window {
            bytes: &short,
            base: 0,
            complete: false,
        };
        assert_eq!(judge_record(&w, 0, &RULES, &read), Verdict::Starved);
    }

    #[test]
    fn the_search_takes_a_timed_clean_udp_record_within_the_file() {
        // Damage, then a record two hours away (not within the hour of the last read),
        // then one within it.
        let mut file = vec![0xCDu8; 37];
        let far = file.len();
        file.extend(record(10 + 7_200, 0, 30));
        let near = file.len();
        file.extend(record(11, 0, 30));
        let w = Window::whole(&file);
        assert!(matches!(
            search_record(&w, 0, &RULES, &read, Some(10)),
            Found::At(r) if r == near
        ));
        // No clock to judge by: the first clean one.
        assert!(matches!(search_record(&w, 0, &RULES, &read, None), Found::At(r) if r == far));
        // A clean header whose record runs past the end of the file: none.
        let mut cut = vec![0xCDu8; 37];
        cut.extend(&record(11, 0, 30)[..60]);
        let w = Window::whole(&cut);
        assert!(matches!(
            search_record(&w, 0, &RULES, &read, Some(10)),
            Found::None
        ));
        // A window that ends where the record ends, more of the file after it: found.
        let w = Window {
            bytes: &file[..],
            base: 0,
            complete: false,
        };
        assert!(matches!(
            search_record(&w, near, &RULES, &read, Some(10)),
            Found::At(r) if r == near
        ));
        // One that ends inside the record: more is needed.
        let w = Window {
            bytes: &file[..near + 30],
            base: 0,
            complete: false,
        };
        assert!(matches!(
            search_record(&w, near, &RULES, &read, Some(10)),
            Found::Starved(r) if r == near
        ));
    }

    #[test]
    fn block_lengths_are_checked() {
        let le = |w: &Window<'_>, at: usize| u32::from_le_bytes(w.slice(at, 4).try_into().unwrap());
        let block = |len: u32, close: u32| {
            let mut b = 6u32.to_le_bytes().to_vec();
            b.extend(len.to_le_bytes());
            b.resize(len.max(12) as usize - 4, 0);
            b.extend(close.to_le_bytes());
            b
        };
        let ok = block(12, 12);
        assert_eq!(judge_block(&Window::whole(&ok), 0, &le), Verdict::Sound);
        for (len, close) in [(8, 8), (14, 14), (20, 16)] {
            let b = block(len, close);
            assert!(
                matches!(judge_block(&Window::whole(&b), 0, &le), Verdict::Damaged(_)),
                "{len}"
            );
        }
        // The largest block allowed is read.
        let most = block(MAX_BLOCK_BYTES as u32, MAX_BLOCK_BYTES as u32);
        assert_eq!(judge_block(&Window::whole(&most), 0, &le), Verdict::Sound);
        let mut huge = 6u32.to_le_bytes().to_vec();
        huge.extend(((MAX_BLOCK_BYTES + 4) as u32).to_le_bytes());
        huge.resize(64, 0);
        assert!(matches!(
            judge_block(&Window::whole(&huge), 0, &le),
            Verdict::Damaged(_)
        ));
        // The search: a 12-byte block that ends the file is found; a block whose length
        // runs past the end of a whole file is passed over, and a block inside it found.
        let mut file = vec![0xEEu8; 9];
        file.extend(&ok);
        assert!(matches!(
            search_block(&Window::whole(&file), 0, &le),
            Found::At(9)
        ));
        let mut file = vec![0xEEu8; 3];
        file.extend(6u32.to_le_bytes());
        file.extend(1000u32.to_le_bytes());
        let inside = file.len();
        file.extend(&ok);
        file.extend([0xEE; 20]);
        assert!(matches!(
            search_block(&Window::whole(&file), 0, &le),
            Found::At(r) if r == inside
        ));
        // With more of the file to come, the long block may be whole: wait for it.
        let w = Window {
            bytes: &file,
            base: 0,
            complete: false,
        };
        assert!(matches!(search_block(&w, 0, &le), Found::Starved(3)));
    }
}
