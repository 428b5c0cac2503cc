//! A capture read from a file (any [`Read`]) a chunk at a time: the same datagrams, offsets
//! and counts as [`super::PcapReader`] on the whole file, in memory that does not grow with
//! the file — the bytes from the next record on, in chunks of [`CHUNK_BYTES`] (more only
//! while one record is longer).

use std::io::{self, Read};

use super::cursor::{Cursor, Damage, Next, HEADER_BYTES};
use super::frame::{CaptureFormat, Datagram, PcapError};
use super::window::Window;

/// Bytes read from the file at a time.
pub const CHUNK_BYTES: usize = 1 << 20;

/// Reads the datagrams of a capture from a file without holding the file.
pub struct PcapStream<R: Read> {
    source: R,
    /// The file's bytes from offset `base` on, as far as read.
    buf: Vec<u8>,
    base: usize,
    /// Whether `buf` runs to the file's end.
    complete: bool,
    cursor: Cursor,
    chunk: usize,
    /// The read error that ended the stream, if one did.
    error: Option<PcapError>,
}

impl<R: Read> PcapStream<R> {
    /// Reads and checks the global header (pcap) or first Section Header Block (pcapng).
    pub fn new(source: R) -> Result<PcapStream<R>, PcapError> {
        Self::with_chunk(source, CHUNK_BYTES)
    }

    /// As [`PcapStream::new`], reading `chunk` bytes at a time (at least one).
    pub fn with_chunk(mut source: R, chunk: usize) -> Result<PcapStream<R>, PcapError> {
        let chunk = chunk.max(1);
        let (mut buf, mut complete) = (Vec::new(), false);
        while buf.len() < HEADER_BYTES && !complete {
            complete = read_chunk(&mut source, &mut buf, 0, chunk)?;
        }
        let cursor = Cursor::open(&Window::whole(&buf))?;
        Ok(PcapStream {
            source,
            buf,
            base: 0,
            complete,
            cursor,
            chunk,
            error: None,
        })
    }

    /// Which container format the capture is in.
    pub fn format(&self) -> CaptureFormat {
        self.cursor.format()
    }

    /// Frames that were not IPv4/UDP (ARP, IPv6, fragments, …), skipped so far.
    pub fn foreign(&self) -> usize {
        self.cursor.foreign
    }

    /// Whether the last record was cut short (a capture stopped mid-write).
    pub fn truncated(&self) -> bool {
        self.cursor.truncated
    }

    /// Where record headers were damaged and the reading searched on to the next record.
    pub fn damage(&self) -> &Damage {
        &self.cursor.damage
    }

    /// The last read error, if one stopped the datagrams early (as at the end of the
    /// file; a later call tries the read again).
    pub fn error(&self) -> Option<&PcapError> {
        self.error.as_ref()
    }

    /// The next UDP datagram, or `None` at the end of the file or at a read error
    /// ([`PcapStream::error`]; a later call tries the read again).
    pub fn next_datagram(&mut self) -> Option<Datagram<'_>> {
        loop {
            let w = Window {
                bytes: &self.buf,
                base: self.base,
                complete: self.complete,
            };
            match self.cursor.next(&w) {
                Next::Found(found) => return Some(found.datagram(&self.buf, self.base)),
                Next::End => return None,
                Next::Starved => {
                    if let Err(e) = self.fill() {
                        self.error = Some(e);
                        return None;
                    }
                }
            }
        }
    }

    /// Drops the bytes before the next record and reads one more chunk after those held.
    fn fill(&mut self) -> Result<(), PcapError> {
        let keep = self.cursor.at.saturating_sub(self.base).min(self.buf.len());
        self.buf.drain(..keep);
        self.base += keep;
        self.complete = read_chunk(&mut self.source, &mut self.buf, self.base, self.chunk)?;
        Ok(())
    }
}

/// Appends up to `chunk` bytes of `source` to `buf` (which holds the file from offset
/// `base`): whether the file ended.
fn read_chunk(
    source: &mut impl Read,
    buf: &mut Vec<u8>,
    base: usize,
    chunk: usize,
) -> Result<bool, PcapError> {
    let held = buf.len();
    buf.resize(held + chunk, 0);
    let mut got = 0;
    let ended = loop {
        if got == chunk {
            break false;
        }
        match source.read(&mut buf[held + got..]) {
            Ok(0) => break true,
            Ok(n) => got += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => {
                // What was read stays: a later call reads on from there.
                buf.truncate(held + got);
                return Err(PcapError::Read(format!(
                    "reading byte {}: {e}",
                    base + held + got
                )));
            }
        }
    };
    buf.truncate(held + got);
    Ok(ended)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pcap::{Endpoint, PcapReader, PcapWriter};

    /// A source that is interrupted before every read it serves, and fails once when
    /// `fail_at` bytes were served (then serves the rest).
    struct Flaky {
        data: Vec<u8>,
        at: usize,
        interrupted: bool,
        fail_at: usize,
        failed: bool,
    }

    impl Read for Flaky {
        fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
            self.interrupted = !self.interrupted;
            if self.interrupted {
                return Err(io::ErrorKind::Interrupted.into());
            }
            if self.at >= self.fail_at && !self.failed {
                self.failed = true;
                return Err(io::Error::other("the disk is gone"));
            }
            let end = if self.failed {
                self.data.len()
            } else {
                self.fail_at.min(self.data.len())
            };
            let n = out.len().min(end - self.at);
            out[..n].copy_from_slice(&self.data[self.at..self.at + n]);
            self.at += n;
            Ok(n)
        }
    }

    fn capture() -> Vec<u8> {
        let from = Endpoint {
            mac: [0; 6],
            ip: [10, 0, 0, 2],
            port: 2368,
        };
        let mut w = PcapWriter::new(Vec::new()).unwrap();
        for k in 0..20u64 {
            w.write_udp(1_767_225_600_000_000 + k, &from, 2368, &[k as u8; 100])
                .unwrap();
        }
        w.finish().unwrap()
    }

    /// Interrupted reads are retried: the same datagrams as the file read whole.
    #[test]
    fn interrupted_reads_are_retried() {
        let bytes = capture();
        let mut whole = PcapReader::new(&bytes).unwrap();
        let mut expected = Vec::new();
        while let Some(d) = whole.next_datagram() {
            expected.push((d.offset, d.payload.to_vec()));
        }
        let flaky = Flaky {
            data: bytes.clone(),
            at: 0,
            interrupted: false,
            fail_at: usize::MAX,
            failed: false,
        };
        let mut s = PcapStream::with_chunk(flaky, 50).unwrap();
        let mut got = Vec::new();
        while let Some(d) = s.next_datagram() {
            got.push((d.offset, d.payload.to_vec()));
        }
        assert!(s.error().is_none(), "{:?}", s.error());
        assert_eq!((got.len(), got), (20, expected));
    }

    /// A read error after the header stops the datagrams there and says at which byte (the
    /// header itself is read no further than it needs); a later call reads on.
    #[test]
    fn a_read_error_stops_the_stream_naming_the_byte_and_a_later_call_reads_on() {
        let flaky = Flaky {
            data: capture(),
            at: 0,
            interrupted: false,
            fail_at: HEADER_BYTES,
            failed: false,
        };
        let mut s = PcapStream::with_chunk(flaky, HEADER_BYTES).unwrap();
        assert!(s.next_datagram().is_none());
        let e = s.error().expect("the read error").to_string();
        assert!(e.contains("reading byte 28: the disk is gone"), "{e}");
        // Past the first record: the first datagram comes, then the error at its byte.
        let first = 24 + 16 + 142;
        let flaky = Flaky {
            data: capture(),
            at: 0,
            interrupted: false,
            fail_at: first + 30,
            failed: false,
        };
        let mut s = PcapStream::with_chunk(flaky, 64).unwrap();
        assert!(s.next_datagram().is_some());
        assert!(s.next_datagram().is_none());
        let e = s.error().expect("the read error").to_string();
        assert!(e.contains(&format!("reading byte {}:", first + 30)), "{e}");
        // The source goes on after its error: so does the stream, from the byte it
        // stopped at, to the same datagrams as the file read whole.
        let mut rest = 1;
        while let Some(d) = s.next_datagram() {
            assert_eq!(d.payload, &[rest as u8; 100][..]);
            rest += 1;
        }
        assert_eq!(rest, 20);
    }
}
