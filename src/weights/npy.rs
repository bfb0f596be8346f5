//! One `.npy` array: the header (a tiny Python dict literal), the element type, the data, read
//! into row-major f64s; and the writer of `<f8` arrays. Every length is checked before it is
//! used: a damaged file is an [`NpyError`], never a panic or a huge allocation.

use super::error::NpyError;

const MAGIC: &[u8] = b"\x93NUMPY";

/// The element types read: their size in bytes and how one becomes an f64.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    F64,
    F32,
    F16,
    I64,
    I32,
    I16,
    I8,
    U8,
    Bool,
}

impl Kind {
    fn size(self) -> usize {
        match self {
            Kind::F64 | Kind::I64 => 8,
            Kind::F32 | Kind::I32 => 4,
            Kind::F16 | Kind::I16 => 2,
            Kind::I8 | Kind::U8 | Kind::Bool => 1,
        }
    }

    /// The value of one element (`b` has [`Kind::size`] bytes, little-endian).
    fn value(self, b: &[u8]) -> f64 {
        let mut a = [0u8; 8];
        a[..b.len().min(8)].copy_from_slice(&b[..b.len().min(8)]);
        match self {
            Kind::F64 => f64::from_le_bytes(a),
            Kind::F32 => f64::from(f32::from_le_bytes([a[0], a[1], a[2], a[3]])),
            Kind::F16 => f16_to_f64(u16::from_le_bytes([a[0], a[1]])),
            Kind::I64 => i64::from_le_bytes(a) as f64,
            Kind::I32 => f64::from(i32::from_le_bytes([a[0], a[1], a[2], a[3]])),
            Kind::I16 => f64::from(i16::from_le_bytes([a[0], a[1]])),
            Kind::I8 => f64::from(a[0] as i8),
            Kind::U8 => f64::from(a[0]),
            Kind::Bool => f64::from(u8::from(a[0] != 0)),
        }
    }
}

/// An IEEE half (binary16) as an f64.
pub(super) fn f16_to_f64(h: u16) -> f64 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = i32::from((h >> 10) & 0x1f);
    let frac = f64::from(h & 0x3ff);
    match exp {
        0 => sign * frac * 2f64.powi(-24),
        31 if frac == 0.0 => sign * f64::INFINITY,
        31 => f64::NAN,
        _ => sign * (1.0 + frac / 1024.0) * 2f64.powi(exp - 15),
    }
}

/// The dtype string's kind: `<f8`, `=f4`, `|u1`, `|b1`...; big-endian and others refused.
fn kind(descr: &str) -> Result<Kind, NpyError> {
    let (order, code) = match descr.as_bytes().first() {
        Some(b'<' | b'>' | b'=' | b'|') => descr.split_at(1),
        _ => ("", descr),
    };
    let k = match code {
        "f8" => Kind::F64,
        "f4" => Kind::F32,
        "f2" => Kind::F16,
        "i8" => Kind::I64,
        "i4" => Kind::I32,
        "i2" => Kind::I16,
        "i1" => Kind::I8,
        "u1" => Kind::U8,
        "b1" => Kind::Bool,
        _ => return Err(NpyError::Dtype(descr.to_string())),
    };
    if order == ">" && k.size() > 1 {
        return Err(NpyError::BigEndian(descr.to_string()));
    }
    if order == "=" && cfg!(target_endian = "big") && k.size() > 1 {
        return Err(NpyError::BigEndian(descr.to_string()));
    }
    Ok(k)
}

/// A value of the header dict.
#[derive(Debug, PartialEq)]
enum Value {
    Str(String),
    Bool(bool),
    Tuple(Vec<usize>),
}

/// A cursor over the header text.
struct Lexer<'a> {
    s: &'a [u8],
    i: usize,
}

impl Lexer<'_> {
    fn skip(&mut self) {
        while self.s.get(self.i).is_some_and(|c| c.is_ascii_whitespace()) {
            self.i += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.skip();
        self.s.get(self.i).copied()
    }

    fn eat(&mut self, c: u8) -> bool {
        if self.peek() == Some(c) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn expect(&mut self, c: u8) -> Result<(), String> {
        if self.eat(c) { Ok(()) } else { Err(format!("expected `{}` at byte {}", c as char, self.i)) }
    }

    fn string(&mut self) -> Result<String, String> {
        let q = match self.peek() {
            Some(q @ (b'\'' | b'"')) => q,
            _ => return Err(format!("expected a quoted string at byte {}", self.i)),
        };
        self.i += 1;
        let start = self.i;
        while let Some(&c) = self.s.get(self.i) {
            if c == q {
                let text = String::from_utf8_lossy(&self.s[start..self.i]).into_owned();
                self.i += 1;
                return Ok(text);
            }
            self.i += 1;
        }
        Err("a string is not closed".into())
    }

    fn value(&mut self) -> Result<Value, String> {
        match self.peek() {
            Some(b'\'' | b'"') => self.string().map(Value::Str),
            Some(b'(') => {
                self.i += 1;
                let mut dims = Vec::new();
                loop {
                    if self.eat(b')') {
                        return Ok(Value::Tuple(dims));
                    }
                    let start = self.i;
                    while self.s.get(self.i).is_some_and(u8::is_ascii_digit) {
                        self.i += 1;
                    }
                    // Python 2 wrote long dimensions as `3L`.
                    let digits = std::str::from_utf8(&self.s[start..self.i]).unwrap_or("");
                    let n: usize = digits.parse().map_err(|_| format!("expected a dimension at byte {start}"))?;
                    if self.s.get(self.i) == Some(&b'L') {
                        self.i += 1;
                    }
                    dims.push(n);
                    if !self.eat(b',') {
                        self.expect(b')')?;
                        return Ok(Value::Tuple(dims));
                    }
                }
            }
            Some(b'[') => Err("the dtype is a structured (record) type".into()),
            _ => {
                for (word, v) in [("True", true), ("False", false)] {
                    if self.s.get(self.i..self.i + word.len()) == Some(word.as_bytes()) {
                        self.i += word.len();
                        return Ok(Value::Bool(v));
                    }
                }
                Err(format!("unexpected text at byte {}", self.i))
            }
        }
    }
}

/// The header dict's three keys.
struct Header {
    descr: String,
    fortran: bool,
    shape: Vec<usize>,
}

fn parse_header(text: &[u8]) -> Result<Header, String> {
    let mut lx = Lexer { s: text, i: 0 };
    lx.expect(b'{')?;
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    loop {
        if lx.eat(b'}') {
            break;
        }
        let key = lx.string()?;
        lx.expect(b':')?;
        let v = lx.value()?;
        match (key.as_str(), v) {
            ("descr", Value::Str(s)) => descr = Some(s),
            ("fortran_order", Value::Bool(b)) => fortran = Some(b),
            ("shape", Value::Tuple(t)) => shape = Some(t),
            ("descr" | "fortran_order" | "shape", _) => return Err(format!("`{key}` has a value of the wrong type")),
            _ => {}
        }
        if !lx.eat(b',') {
            lx.expect(b'}')?;
            break;
        }
    }
    match (descr, fortran, shape) {
        (Some(descr), Some(fortran), Some(shape)) => Ok(Header { descr, fortran, shape }),
        _ => Err("it lacks one of `descr`, `fortran_order` and `shape`".into()),
    }
}

/// Reads one `.npy` array: its shape and its elements in row-major order.
pub fn read(bytes: &[u8]) -> Result<(Vec<usize>, Vec<f64>), NpyError> {
    if bytes.len() < MAGIC.len() + 2 {
        return Err(if bytes.starts_with(&MAGIC[..bytes.len().min(MAGIC.len())]) {
            NpyError::Truncated("the magic bytes")
        } else {
            NpyError::Magic
        });
    }
    if &bytes[..MAGIC.len()] != MAGIC {
        return Err(NpyError::Magic);
    }
    let (major, minor) = (bytes[6], bytes[7]);
    let (len, start): (usize, usize) = match major {
        1 => {
            let b = bytes.get(8..10).ok_or(NpyError::Truncated("the header length"))?;
            (usize::from(u16::from_le_bytes([b[0], b[1]])), 10)
        }
        2 | 3 => {
            let b = bytes.get(8..12).ok_or(NpyError::Truncated("the header length"))?;
            (u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize, 12)
        }
        _ => return Err(NpyError::Version(major, minor)),
    };
    let end = start.checked_add(len).ok_or(NpyError::Truncated("the header"))?;
    let text = bytes.get(start..end).ok_or(NpyError::Truncated("the header"))?;
    let h = parse_header(text).map_err(|why| {
        let mut header = String::from_utf8_lossy(text).trim().to_string();
        if header.len() > 200 {
            let mut cut = 200;
            while !header.is_char_boundary(cut) {
                cut -= 1;
            }
            header.truncate(cut);
            header.push('…');
        }
        NpyError::Header { header, why }
    })?;
    let k = kind(&h.descr)?;
    let n =
        h.shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d)).ok_or_else(|| NpyError::Shape(h.shape.clone()))?;
    let expected = n.checked_mul(k.size()).ok_or_else(|| NpyError::Shape(h.shape.clone()))?;
    let data = &bytes[end..];
    if data.len() != expected {
        return Err(NpyError::Size { shape: h.shape, dtype: h.descr, expected, found: data.len() });
    }
    let flat: Vec<f64> = data.chunks_exact(k.size()).map(|b| k.value(b)).collect();
    let values = if h.fortran && h.shape.len() > 1 { to_row_major(&flat, &h.shape) } else { flat };
    Ok((h.shape, values))
}

/// Column-major (Fortran-order) elements of `shape` in row-major order.
fn to_row_major(col: &[f64], shape: &[usize]) -> Vec<f64> {
    let mut out = Vec::with_capacity(col.len());
    // Column-major strides: the first index varies fastest.
    let mut strides = vec![1usize; shape.len()];
    for d in 1..shape.len() {
        strides[d] = strides[d - 1] * shape[d - 1];
    }
    let mut idx = vec![0usize; shape.len()];
    for _ in 0..col.len() {
        let off: usize = idx.iter().zip(&strides).map(|(i, s)| i * s).sum();
        out.push(col.get(off).copied().unwrap_or(f64::NAN));
        // The next row-major index: the last index varies fastest.
        for d in (0..shape.len()).rev() {
            idx[d] += 1;
            if idx[d] < shape[d] {
                break;
            }
            idx[d] = 0;
        }
    }
    out
}

/// A `.npy` (format 1.0, `<f8`, C order) of `data` with `shape`, as numpy writes it: the header
/// padded with spaces to a multiple of 64 bytes.
pub fn write(shape: &[usize], data: &[f64]) -> Vec<u8> {
    let dims = match shape {
        [] => "()".to_string(),
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")),
    };
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {dims}, }}");
    let total = MAGIC.len() + 4 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 8 * data.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(version: u8, header: &str, data: &[u8]) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&[version, 0]);
        if version == 1 {
            out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        } else {
            out.extend_from_slice(&(header.len() as u32).to_le_bytes());
        }
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(data);
        out
    }

    #[test]
    fn written_arrays_read_back() {
        let data: Vec<f64> = (0..6).map(|i| i as f64 * 0.5 - 1.0).collect();
        for shape in [vec![2, 3], vec![6], vec![1, 2, 3]] {
            let bytes = write(&shape, &data);
            assert_eq!((bytes.len() - 48) % 64, 0, "header padded to 64");
            assert_eq!(read(&bytes).unwrap(), (shape, data.clone()));
        }
        assert_eq!(read(&write(&[], &[2.5])).unwrap(), (vec![], vec![2.5]));
    }

    #[test]
    fn every_listed_dtype_and_version_reads() {
        let h = |d: &str| format!("{{'descr': '{d}', 'fortran_order': False, 'shape': (2,), }}\n");
        let f4: Vec<u8> = [1.5f32, -2.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let i8: Vec<u8> = [7i64, -3].iter().flat_map(|v| v.to_le_bytes()).collect();
        let i4: Vec<u8> = [7i32, -3].iter().flat_map(|v| v.to_le_bytes()).collect();
        let f2: Vec<u8> = [0x3c00u16, 0xc000].iter().flat_map(|v| v.to_le_bytes()).collect();
        for v in [1, 2, 3] {
            assert_eq!(read(&raw(v, &h("<f4"), &f4)).unwrap().1, vec![1.5, -2.0]);
            assert_eq!(read(&raw(v, &h("<i8"), &i8)).unwrap().1, vec![7.0, -3.0]);
            assert_eq!(read(&raw(v, &h("<i4"), &i4)).unwrap().1, vec![7.0, -3.0]);
            assert_eq!(read(&raw(v, &h("<f2"), &f2)).unwrap().1, vec![1.0, -2.0]);
            assert_eq!(read(&raw(v, &h("|u1"), &[3, 250])).unwrap().1, vec![3.0, 250.0]);
            assert_eq!(read(&raw(v, &h("|b1"), &[0, 1])).unwrap().1, vec![0.0, 1.0]);
        }
        // Double quotes, no trailing comma, Python 2's long dimensions.
        let odd = "{\"descr\": \"<f8\", \"shape\": (1L,), \"fortran_order\": False}";
        assert_eq!(read(&raw(1, odd, &4.0f64.to_le_bytes())).unwrap(), (vec![1], vec![4.0]));
    }

    #[test]
    fn fortran_order_is_transposed_to_row_major() {
        // [[1, 2, 3], [4, 5, 6]] stored column by column.
        let col: Vec<u8> = [1.0f64, 4.0, 2.0, 5.0, 3.0, 6.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let h = "{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }";
        assert_eq!(read(&raw(1, h, &col)).unwrap(), (vec![2, 3], vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]));
        // Three dimensions: element [i][j][k] is at i + 2 j + 4 k.
        let shape = [2usize, 2, 2];
        let col: Vec<f64> = (0..8).map(f64::from).collect();
        let rm = to_row_major(&col, &shape);
        let at = |i: usize, j: usize, k: usize| rm[i * 4 + j * 2 + k];
        assert_eq!((at(1, 0, 0), at(0, 1, 0), at(0, 0, 1), at(1, 1, 1)), (1.0, 2.0, 4.0, 7.0));
    }

    #[test]
    fn refusals_are_typed() {
        let h = |d: &str| format!("{{'descr': '{d}', 'fortran_order': False, 'shape': (1,), }}");
        assert_eq!(read(&raw(1, &h(">f8"), &[0; 8])), Err(NpyError::BigEndian(">f8".into())));
        assert_eq!(read(&raw(1, &h("<c16"), &[0; 16])), Err(NpyError::Dtype("<c16".into())));
        assert!(matches!(read(&raw(1, &h("<f8"), &[0; 7])), Err(NpyError::Size { expected: 8, found: 7, .. })));
        assert!(matches!(read(&raw(4, &h("<f8"), &[0; 8])), Err(NpyError::Version(4, 0))));
        assert_eq!(read(b"PK\x03\x04 not npy"), Err(NpyError::Magic));
        let structured = "{'descr': [('a', '<f8')], 'fortran_order': False, 'shape': (1,), }";
        assert!(matches!(read(&raw(1, structured, &[0; 8])), Err(NpyError::Header { .. })));
        let huge = "{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999, 99999999999, 9999999), }";
        assert!(matches!(read(&raw(1, huge, &[])), Err(NpyError::Shape(_))));
        let big = "{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000000,), }";
        assert!(matches!(read(&raw(1, big, &[])), Err(NpyError::Size { .. })));
    }

    #[test]
    fn every_truncation_and_garbling_is_an_error_not_a_panic() {
        let good = write(&[3, 2], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        for cut in 0..good.len() {
            assert!(read(&good[..cut]).is_err(), "cut at {cut}");
        }
        // Every byte set to a few values, one at a time: never a panic.
        let mut seed = 0x9e37_79b9_u32;
        for i in 0..good.len() {
            for v in [0u8, 0xff, b'(', b')', b',', b'}', b'\'', b'9'] {
                let mut bad = good.clone();
                bad[i] = v;
                let _ = read(&bad);
            }
            seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12345);
            let mut bad = good.clone();
            bad[i] ^= (seed >> 16) as u8;
            let _ = read(&bad);
        }
    }
}
