//! Some of a capture file's bytes, by their offsets in the file: the whole file, or the
//! part a stream holds.

/// Some of a file's bytes: `bytes` starts at byte `base` of the file, and `complete` says
/// whether it runs to the file's end.
pub struct Window<'b> {
    pub bytes: &'b [u8],
    pub base: usize,
    pub complete: bool,
}

impl<'b> Window<'b> {
    /// A whole file held in memory.
    pub fn whole(bytes: &'b [u8]) -> Window<'b> {
        Window {
            bytes,
            base: 0,
            complete: true,
        }
    }

    /// The file offset one past the window's last byte.
    pub fn end(&self) -> usize {
        self.base + self.bytes.len()
    }

    /// The byte at file offset `at` (within the window).
    pub fn byte(&self, at: usize) -> u8 {
        self.bytes[at - self.base]
    }

    /// The `n` bytes from file offset `at` (within the window).
    pub fn slice(&self, at: usize, n: usize) -> &[u8] {
        &self.bytes[at - self.base..at - self.base + n]
    }
}
