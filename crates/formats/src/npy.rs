//! NumPy's `.npy` array files (format version 1.0), as `numpy.load` reads them: the magic
//! `\x93NUMPY`, the version bytes 1 0, a little-endian `u16` header length, the header — a
//! Python dict literal `{'descr': …, 'fortran_order': False, 'shape': (…), }` padded with
//! spaces and ended by a newline so the data starts at a multiple of 64 bytes — then the
//! array's bytes in C (row-major) order.

/// An element type and its NumPy descriptor.
pub trait Element: Copy {
    /// The `descr` of the element (`'<f4'`, `'|i1'`, …).
    const DESCR: &'static str;
    /// Appends the element's little-endian bytes.
    fn put(self, out: &mut Vec<u8>);
}

impl Element for i8 {
    const DESCR: &'static str = "|i1";
    fn put(self, out: &mut Vec<u8>) {
        out.push(self as u8);
    }
}

impl Element for f32 {
    const DESCR: &'static str = "<f4";
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

/// The `.npy` bytes of `data` (row-major) of the given `shape`; `None` if the shape's
/// product is not the data's length.
pub fn encode<T: Element>(shape: &[usize], data: &[T]) -> Option<Vec<u8>> {
    if shape.iter().product::<usize>() != data.len() {
        return None;
    }
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut header = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {shape}, }}",
        T::DESCR
    );
    // Magic (6) + version (2) + length (2) + header + '\n' to a multiple of 64.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + std::mem::size_of_val(data));
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        v.put(&mut out);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_layout_numpy_reads() {
        let b = encode(&[2, 3], &[1i8, -1, 0, 100, 5, -1]).unwrap();
        assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
        let n = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + n) % 64, 0);
        let header = std::str::from_utf8(&b[10..10 + n]).unwrap();
        assert!(header.starts_with("{'descr': '|i1', 'fortran_order': False, 'shape': (2, 3), }"));
        assert!(header.ends_with(" \n"));
        assert_eq!(&b[10 + n..], &[1, 255, 0, 100, 5, 255]);
        let f = encode(&[2], &[0.5f32, -2.0]).unwrap();
        let n = u16::from_le_bytes([f[8], f[9]]) as usize;
        assert!(std::str::from_utf8(&f[10..10 + n])
            .unwrap()
            .contains("'<f4'"));
        assert!(std::str::from_utf8(&f[10..10 + n])
            .unwrap()
            .contains("'shape': (2,)"));
        assert_eq!(&f[10 + n..10 + n + 4], &0.5f32.to_le_bytes());
        assert_eq!(encode(&[2, 2], &[1i8, 2, 3]), None);
    }
}
