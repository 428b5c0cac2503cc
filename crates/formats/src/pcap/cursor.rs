//! The reading position in a capture and what it has learnt on the way (byte order,
//! timestamp units, the pcapng section's interfaces, records read), stepped over a window of
//! the file's bytes: the whole file ([`super::PcapReader`]) or the part a
//! [`super::PcapStream`] holds. Offsets are the file's; a record that runs past a window that
//! is not the file's end is left unread ([`Next::Starved`]) until the window holds it.

use std::ops::Range;

use super::frame::{udp, CaptureFormat, Datagram, PcapError, LINKTYPE_ETHERNET};
use super::resync::{self, Found as Resynced, RecordHeader, Rules, Verdict};
use super::window::Window;

/// Where a capture's records could not be framed and the reading searched on.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Damage {
    /// Places where a record (pcap) or block (pcapng) header was damaged.
    pub places: usize,
    /// Bytes skipped there, from each damaged header to the next record read (or the end).
    pub bytes: usize,
    /// The first place: (record number, byte offset of the damaged header, bytes skipped,
    /// what was wrong).
    pub first: Option<(usize, usize, usize, String)>,
}

/// A search under way: from the damaged header at `from` (record `record`), why.
#[derive(Debug, Clone)]
struct Search {
    from: usize,
    record: usize,
    why: String,
}

/// A datagram found, by its place in the file (no borrow of the window).
pub(super) struct Found {
    record: usize,
    offset: usize,
    payload: Range<usize>,
    time_us: u64,
    source: [u8; 4],
    port: u16,
}

impl Found {
    /// The datagram, its payload taken from `bytes`, which start at file offset `base` and
    /// hold it.
    pub fn datagram(self, bytes: &[u8], base: usize) -> Datagram<'_> {
        Datagram {
            record: self.record,
            offset: self.offset,
            payload_offset: self.payload.start,
            time_us: self.time_us,
            source: self.source,
            port: self.port,
            payload: &bytes[self.payload.start - base..self.payload.end - base],
        }
    }
}

/// What a step found.
pub(super) enum Next {
    /// A datagram.
    Found(Found),
    /// The end of the file (or of what can be read of it).
    End,
    /// The next record runs past the window, which is not the file's end.
    Starved,
}

/// A pcapng interface: its link type and timestamp units per second.
#[derive(Debug, Clone, Copy)]
struct Interface {
    link: u16,
    units_per_s: u64,
}

/// The reader's state between records.
#[derive(Debug, Clone)]
pub(super) struct Cursor {
    big_endian: bool,
    nanoseconds: bool,
    /// pcapng: the current section's interfaces (`None`: classic pcap).
    interfaces: Option<Vec<Interface>>,
    /// File offset of the next record.
    pub at: usize,
    record: usize,
    /// Nothing more can be read: the file ended, or a record could not be framed.
    finished: bool,
    /// Frames that were not IPv4/UDP (ARP, IPv6, fragments, …), skipped.
    pub foreign: usize,
    /// Whether the last record was cut short (a capture stopped mid-write).
    pub truncated: bool,
    /// Classic pcap: the snap length and sub-second units of the global header.
    rules: Rules,
    /// Classic pcap: the last record's seconds.
    last_secs: Option<u32>,
    /// The search for the next record after a damaged header, while it goes on.
    search: Option<Search>,
    /// Where records could not be framed.
    pub damage: Damage,
}

/// Bytes a window must hold (or the whole file, if shorter) for [`Cursor::open`].
pub(super) const HEADER_BYTES: usize = 28;

impl Cursor {
    /// Checks the global header (pcap) or the first Section Header Block (pcapng) at the
    /// window's start, which is the file's and holds [`HEADER_BYTES`] or the whole file.
    pub fn open(w: &Window<'_>) -> Result<Cursor, PcapError> {
        let bytes = w.bytes;
        let mut c = Cursor {
            big_endian: false,
            nanoseconds: false,
            interfaces: None,
            at: 24,
            record: 0,
            finished: false,
            foreign: 0,
            truncated: false,
            rules: Rules {
                snap: 0,
                units: 1_000_000,
            },
            last_secs: None,
            search: None,
            damage: Damage::default(),
        };
        if bytes.len() < 24 {
            return Err(PcapError::NotPcap(format!(
                "{} bytes, shorter than the 24-byte header",
                bytes.len()
            )));
        }
        if bytes[..4] == [0x0A, 0x0D, 0x0D, 0x0A] {
            if bytes.len() < 28 {
                return Err(PcapError::NotPcap(format!(
                    "pcapng of {} bytes, shorter than a 28-byte section header",
                    bytes.len()
                )));
            }
            c.interfaces = Some(Vec::new());
            c.at = 0;
            c.section_byte_order(w, 0)?;
            return Ok(c);
        }
        let magic = [bytes[0], bytes[1], bytes[2], bytes[3]];
        (c.big_endian, c.nanoseconds) = match magic {
            [0xD4, 0xC3, 0xB2, 0xA1] => (false, false),
            [0xA1, 0xB2, 0xC3, 0xD4] => (true, false),
            [0x4D, 0x3C, 0xB2, 0xA1] => (false, true),
            [0xA1, 0xB2, 0x3C, 0x4D] => (true, true),
            _ => {
                return Err(PcapError::NotPcap(format!(
                    "magic number {magic:02X?}, expected a pcap (D4 C3 B2 A1 or 4D 3C B2 A1, either byte order) or pcapng (0A 0D 0D 0A) capture{}",
                    raw_payloads(w)
                )))
            }
        };
        let link = c.u32(w, 20);
        if link != LINKTYPE_ETHERNET {
            return Err(PcapError::LinkType(link));
        }
        c.rules = Rules {
            snap: c.u32(w, 16) as usize,
            units: if c.nanoseconds {
                1_000_000_000
            } else {
                1_000_000
            },
        };
        Ok(c)
    }

    /// Takes the byte order of the section whose header block starts at `at`.
    fn section_byte_order(&mut self, w: &Window<'_>, at: usize) -> Result<(), PcapError> {
        let magic = (at + 12 <= w.end()).then(|| [8, 9, 10, 11].map(|k| w.byte(at + k)));
        self.big_endian = match magic {
            Some([0x4D, 0x3C, 0x2B, 0x1A]) => false,
            Some([0x1A, 0x2B, 0x3C, 0x4D]) => true,
            other => {
                return Err(PcapError::NotPcap(format!(
                    "pcapng section header at byte {at}: byte-order magic {other:02X?}, expected 4D 3C 2B 1A or 1A 2B 3C 4D"
                )))
            }
        };
        Ok(())
    }

    /// Which container format the capture is in.
    pub fn format(&self) -> CaptureFormat {
        if self.interfaces.is_some() {
            CaptureFormat::PcapNg
        } else {
            CaptureFormat::Pcap
        }
    }

    fn u16(&self, w: &Window<'_>, at: usize) -> u16 {
        let b = [w.byte(at), w.byte(at + 1)];
        if self.big_endian {
            u16::from_be_bytes(b)
        } else {
            u16::from_le_bytes(b)
        }
    }

    fn u32(&self, w: &Window<'_>, at: usize) -> u32 {
        let b = [0, 1, 2, 3].map(|k| w.byte(at + k));
        if self.big_endian {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        }
    }

    /// Ends the reading at a record that is cut short.
    fn cut_short(&mut self) -> Next {
        self.truncated = true;
        self.finished = true;
        Next::End
    }

    /// The classic record header at `at` (the window holds its 16 bytes).
    fn record_header(&self, w: &Window<'_>, at: usize) -> RecordHeader {
        RecordHeader {
            secs: self.u32(w, at),
            frac: self.u32(w, at + 4),
            captured: self.u32(w, at + 8) as usize,
            original: self.u32(w, at + 12) as usize,
        }
    }

    /// Starts the search for the next record after the damaged header at `at`.
    fn damaged(&mut self, at: usize, why: String) {
        self.search = Some(Search {
            from: at,
            record: self.record,
            why,
        });
        self.record += 1;
    }

    /// Goes on with the search under way: `Some` to return (the window ended, or so did
    /// the file), `None` when a record was found and the reading goes on from it.
    fn resync(&mut self, w: &Window<'_>) -> Option<Next> {
        let search = self.search.as_ref()?;
        let from = search.from;
        let start = self.at.max(from + 1);
        let found = if self.interfaces.is_some() {
            let word = |w: &Window<'_>, at: usize| self.u32(w, at);
            resync::search_block(w, start, &word)
        } else {
            let header = |w: &Window<'_>, at: usize| self.record_header(w, at);
            resync::search_record(w, start, &self.rules, &header, self.last_secs)
        };
        let until = match found {
            Resynced::Starved(r) => {
                self.at = r;
                return Some(Next::Starved);
            }
            Resynced::At(r) => r,
            Resynced::None => w.end(),
        };
        let search = self.search.take()?;
        let skipped = until - from;
        self.damage.places += 1;
        self.damage.bytes += skipped;
        self.damage
            .first
            .get_or_insert((search.record, from, skipped, search.why));
        self.at = until;
        if until == w.end() {
            self.finished = true;
            return Some(Next::End);
        }
        None
    }

    /// The next UDP datagram in the window, the end of the file, or that the next record
    /// needs more of the file than the window holds.
    pub fn next(&mut self, w: &Window<'_>) -> Next {
        if self.finished {
            return Next::End;
        }
        if self.interfaces.is_some() {
            return self.next_ng(w);
        }
        loop {
            if let Some(next) = self.resync(w) {
                return next;
            }
            let at = self.at;
            if at + 16 > w.end() {
                if !w.complete {
                    return Next::Starved;
                }
                self.truncated |= at < w.end();
                self.finished = true;
                return Next::End;
            }
            let header = |w: &Window<'_>, at: usize| self.record_header(w, at);
            match resync::judge_record(w, at, &self.rules, &header) {
                Verdict::Sound => {}
                Verdict::Starved => return Next::Starved,
                Verdict::Damaged(why) => {
                    self.damaged(at, why);
                    continue;
                }
            }
            let h = self.record_header(w, at);
            let len = h.captured;
            if at + 16 + len > w.end() {
                if !w.complete {
                    return Next::Starved;
                }
                // A sound header that runs past the end: the last record cut short, unless
                // a record follows within it (then its length was damaged).
                let header = |w: &Window<'_>, at: usize| self.record_header(w, at);
                match resync::search_record(w, at + 1, &self.rules, &header, self.last_secs) {
                    Resynced::At(_) => {
                        self.damaged(
                            at,
                            format!("a record header declaring {len} bytes, past the file's end, with records after it"),
                        );
                        continue;
                    }
                    _ => return self.cut_short(),
                }
            }
            let frame = at + 16..at + 16 + len;
            self.at = frame.end;
            let record = self.record;
            self.record += 1;
            self.last_secs = Some(h.secs);
            let sub = if self.nanoseconds {
                u64::from(h.frac) / 1000
            } else {
                u64::from(h.frac)
            };
            let time_us = u64::from(h.secs) * 1_000_000 + sub;
            match found(w, frame, record, at, time_us) {
                Some(f) => return Next::Found(f),
                None => self.foreign += 1,
            }
        }
    }

    /// The next datagram of a pcapng capture: blocks in order, sections and interfaces
    /// taken as they come, packet blocks of Ethernet interfaces opened.
    fn next_ng(&mut self, w: &Window<'_>) -> Next {
        loop {
            if let Some(next) = self.resync(w) {
                return next;
            }
            let at = self.at;
            if at + 12 > w.end() {
                if !w.complete {
                    return Next::Starved;
                }
                self.truncated |= at < w.end();
                self.finished = true;
                return Next::End;
            }
            let kind = self.u32(w, at);
            if kind == 0x0A0D_0D0A && self.section_byte_order(w, at).is_err() {
                self.damaged(at, "a section header without a byte-order magic".into());
                continue;
            }
            let word = |w: &Window<'_>, at: usize| self.u32(w, at);
            match resync::judge_block(w, at, &word) {
                Verdict::Sound => {}
                Verdict::Damaged(why) => {
                    self.damaged(at, why);
                    continue;
                }
                Verdict::Starved if !w.complete => return Next::Starved,
                Verdict::Starved => {
                    // Past the end: the last block cut short, unless a block follows.
                    match resync::search_block(w, at + 1, &word) {
                        Resynced::At(_) => {
                            self.damaged(
                                at,
                                format!(
                                    "a block declaring {} bytes, past the file's end, with blocks after it",
                                    self.u32(w, at + 4)
                                ),
                            );
                            continue;
                        }
                        _ => return self.cut_short(),
                    }
                }
            }
            let len = self.u32(w, at + 4) as usize;
            self.at = at + len;
            let body = at + 8..at + len - 4;
            match kind {
                0x0A0D_0D0A => self.interfaces = Some(Vec::new()),
                1 => {
                    let interface = self.interface(w, body);
                    self.interfaces.get_or_insert_with(Vec::new).push(interface);
                }
                3 | 6 => {
                    let record = self.record;
                    self.record += 1;
                    if let Some(f) = self.packet_block(w, kind, at, body, record) {
                        return Next::Found(f);
                    }
                    self.foreign += 1;
                }
                _ => {}
            }
        }
    }

    /// An Interface Description Block's link type and timestamp resolution.
    fn interface(&self, w: &Window<'_>, body: Range<usize>) -> Interface {
        let mut interface = Interface {
            link: if body.len() >= 8 {
                self.u16(w, body.start)
            } else {
                0
            },
            units_per_s: 1_000_000,
        };
        // Options after link type (2), reserved (2), snap length (4): code, length, value.
        let mut o = body.start + 8;
        while o + 4 <= body.end {
            let (code, n) = (self.u16(w, o), usize::from(self.u16(w, o + 2)));
            if code == 0 || o + 4 + n > body.end {
                break;
            }
            if code == 9 && n >= 1 {
                let v = w.byte(o + 4);
                let exp = u32::from(v & 0x7F);
                let base: u64 = if v & 0x80 == 0 { 10 } else { 2 };
                if let Some(units) = base.checked_pow(exp) {
                    interface.units_per_s = units.max(1);
                }
            }
            o += 4 + n.div_ceil(4) * 4;
        }
        interface
    }

    /// The datagram of an Enhanced (6) or Simple (3) Packet Block, if it holds an Ethernet
    /// frame of IPv4/UDP.
    fn packet_block(
        &self,
        w: &Window<'_>,
        kind: u32,
        at: usize,
        body: Range<usize>,
        record: usize,
    ) -> Option<Found> {
        let (interface, time_units, frame_at, captured) = if kind == 6 {
            if body.len() < 20 {
                return None;
            }
            let b = body.start;
            let units = (u64::from(self.u32(w, b + 4)) << 32) | u64::from(self.u32(w, b + 8));
            (
                self.u32(w, b) as usize,
                Some(units),
                b + 20,
                self.u32(w, b + 12) as usize,
            )
        } else {
            if body.len() < 4 {
                return None;
            }
            (0, None, body.start + 4, body.len() - 4)
        };
        let captured = captured.min(body.end.saturating_sub(frame_at));
        let iface = *self.interfaces.as_ref()?.get(interface)?;
        if u32::from(iface.link) != LINKTYPE_ETHERNET {
            return None;
        }
        let time_us = time_units.map_or(0, |u| {
            (u128::from(u) * 1_000_000 / u128::from(iface.units_per_s)) as u64
        });
        found(w, frame_at..frame_at + captured, record, at, time_us)
    }
}

/// The datagram of the frame at `frame` (file offsets, within the window), if it is
/// IPv4/UDP.
fn found(
    w: &Window<'_>,
    frame: Range<usize>,
    record: usize,
    offset: usize,
    time_us: u64,
) -> Option<Found> {
    let bytes = &w.bytes[frame.start - w.base..frame.end - w.base];
    let (source, port, payload, within) = udp(bytes)?;
    let start = frame.start + within;
    Some(Found {
        record,
        offset,
        payload: start..start + payload.len(),
        time_us,
        source,
        port,
    })
}

/// What a file that is not a capture looks like, where it looks like raw Velodyne data
/// packets (payloads without pcap records, as some tools dump them): a data block's flag
/// `FF EE` and an azimuth below 360.00° at its start, and the next block's flag 100 bytes on
/// where the window holds it. Empty otherwise.
fn raw_payloads(w: &Window<'_>) -> &'static str {
    let b = w.bytes;
    let block = |at: usize| {
        b.get(at..at + 4)
            .is_some_and(|h| h[..2] == [0xFF, 0xEE] && u16::from_le_bytes([h[2], h[3]]) <= 36_000)
    };
    if block(0) && (b.len() < 104 || block(100)) {
        "; the bytes look like raw Velodyne data packets (a firing block's flag FF EE and an \
         azimuth at byte 0) without the pcap records around them: write each 1206-byte \
         payload as one UDP packet of a pcap (e.g. Python's dpkt.pcap.Writer or scapy's \
         wrpcap), then read that"
    } else {
        ""
    }
}
