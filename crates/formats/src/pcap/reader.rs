//! A capture held in memory, read a datagram at a time.

use super::cursor::{Cursor, Damage, Next};
use super::frame::{CaptureFormat, Datagram, PcapError};
use super::window::Window;

/// Reads the datagrams of a capture held in memory ([`PcapStream`](crate::pcap::PcapStream) reads one from a file
/// without holding it).
#[derive(Debug)]
pub struct PcapReader<'a> {
    bytes: &'a [u8],
    cursor: Cursor,
}

impl<'a> PcapReader<'a> {
    /// Checks the global header (pcap) or the first Section Header Block (pcapng).
    pub fn new(bytes: &'a [u8]) -> Result<PcapReader<'a>, PcapError> {
        let cursor = Cursor::open(&Window::whole(bytes))?;
        Ok(PcapReader { bytes, cursor })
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

    /// The next UDP datagram, or `None` at the end of the file.
    pub fn next_datagram(&mut self) -> Option<Datagram<'a>> {
        match self.cursor.next(&Window::whole(self.bytes)) {
            Next::Found(found) => Some(found.datagram(self.bytes, 0)),
            Next::End | Next::Starved => None,
        }
    }
}
