//! NumPy arrays: the `.npy` format (versions 1-3) and the dtypes keypoint files use, decoded to
//! `f64` in C order. An object array (`np.save` of a dict) carries a pickle, handed to
//! [`super::pickle`].

/// An n-dimensional numeric array, C order.
#[derive(Clone, Debug, PartialEq)]
pub struct NdArray {
    /// The shape (empty for a scalar).
    pub shape: Vec<usize>,
    /// The values, row-major.
    pub data: Vec<f64>,
}

impl NdArray {
    /// The single value of a scalar or one-element array.
    pub fn scalar(&self) -> Option<f64> {
        (self.data.len() == 1).then(|| self.data[0])
    }

    /// The shape without leading axes of length 1 (`1×21×3` → `21×3`).
    pub fn squeezed_shape(&self) -> &[usize] {
        let lead = self.shape.iter().take_while(|&&d| d == 1).count();
        &self.shape[lead.min(self.shape.len().saturating_sub(1))..]
    }
}

/// A NumPy element type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dtype {
    /// `f` float, `i` signed, `u` unsigned, `b` bool, `O` object.
    pub kind: u8,
    /// Bytes per element.
    pub size: usize,
    /// Little-endian (or byte-sized).
    pub little: bool,
}

impl Dtype {
    /// Parses a descriptor such as `<f4`, `>f8`, `|b1`, `<i8`, `|O` or a bare `f8`.
    pub fn parse(descr: &str) -> Result<Dtype, String> {
        let b = descr.as_bytes();
        let (little, rest) = match b.first() {
            Some(b'<') | Some(b'|') | Some(b'=') => (true, &b[1..]),
            Some(b'>') | Some(b'!') => (false, &b[1..]),
            _ => (true, b),
        };
        let Some((&kind, digits)) = rest.split_first() else {
            return Err(format!("unsupported dtype {descr:?}"));
        };
        if kind == b'O' {
            return Ok(Dtype {
                kind,
                size: 8,
                little,
            });
        }
        let size: usize = std::str::from_utf8(digits)
            .ok()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| format!("unsupported dtype {descr:?}"))?;
        let ok = match kind {
            b'f' => matches!(size, 2 | 4 | 8),
            b'i' | b'u' => matches!(size, 1 | 2 | 4 | 8),
            b'b' => size == 1,
            _ => false,
        };
        if !ok {
            return Err(format!(
                "unsupported dtype {descr:?} (expected floats, integers or bools)"
            ));
        }
        Ok(Dtype { kind, size, little })
    }

    /// Decodes `raw` (a whole number of elements) to `f64`.
    pub fn decode(self, raw: &[u8]) -> Result<Vec<f64>, String> {
        if self.kind == b'O' {
            return Err("object arrays hold no numbers".into());
        }
        if !raw.len().is_multiple_of(self.size) {
            return Err("array data is not a whole number of elements".into());
        }
        Ok(raw
            .chunks_exact(self.size)
            .map(|c| {
                let mut b = [0u8; 8];
                b[..self.size].copy_from_slice(c);
                if !self.little {
                    b[..self.size].reverse();
                }
                let u = u64::from_le_bytes(b);
                match (self.kind, self.size) {
                    (b'f', 2) => half_to_f64(u as u16),
                    (b'f', 4) => f32::from_bits(u as u32) as f64,
                    (b'f', _) => f64::from_bits(u),
                    (b'i', n) => {
                        let shift = 64 - 8 * n as u32;
                        (((u << shift) as i64) >> shift) as f64
                    }
                    (_, _) => u as f64,
                }
            })
            .collect())
    }
}

/// IEEE half precision to `f64`.
fn half_to_f64(h: u16) -> f64 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = ((h >> 10) & 0x1f) as i32;
    let frac = (h & 0x3ff) as f64;
    sign * match exp {
        0 => frac * 2f64.powi(-24),
        31 if frac == 0.0 => f64::INFINITY,
        31 => f64::NAN,
        e => (1.0 + frac / 1024.0) * 2f64.powi(e - 15),
    }
}

/// Builds an array from raw bytes; `fortran` data is transposed into C order.
pub fn array_from_raw(
    dtype: Dtype,
    shape: Vec<usize>,
    fortran: bool,
    raw: &[u8],
) -> Result<NdArray, String> {
    let count = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or("array shape overflows")?;
    let bytes = count
        .checked_mul(dtype.size)
        .ok_or("array shape overflows")?;
    if raw.len() < bytes {
        return Err(format!(
            "array data truncated ({} bytes for shape {shape:?}, expected {bytes})",
            raw.len()
        ));
    }
    let mut data = dtype.decode(&raw[..bytes])?;
    if fortran && shape.len() > 1 {
        let mut c = vec![0.0; count];
        let mut idx = vec![0usize; shape.len()];
        for v in &data {
            // `idx` walks the array in Fortran order (first axis fastest).
            let mut off = 0;
            for (k, &i) in idx.iter().enumerate() {
                off = off * shape[k] + i;
            }
            c[off] = *v;
            for (k, i) in idx.iter_mut().enumerate() {
                *i += 1;
                if *i < shape[k] {
                    break;
                }
                *i = 0;
            }
        }
        data = c;
    }
    Ok(NdArray { shape, data })
}

/// A parsed `.npy` file.
#[derive(Debug)]
pub enum Npy {
    /// A numeric array.
    Array(NdArray),
    /// An object array: the pickle that follows the header.
    Object(Vec<u8>),
}

/// Parses a `.npy` file.
pub fn parse(bytes: &[u8]) -> Result<Npy, String> {
    parse_typed(bytes).map(|(_, npy)| npy)
}

/// Parses a `.npy` file, with the element type it was stored as.
pub fn parse_typed(bytes: &[u8]) -> Result<(Dtype, Npy), String> {
    let rest = bytes
        .strip_prefix(b"\x93NUMPY")
        .ok_or("not a .npy file (no \\x93NUMPY magic)")?;
    let (major, rest) = rest.split_first().ok_or("truncated .npy header")?;
    let rest = rest.get(1..).ok_or("truncated .npy header")?;
    let (len, rest) = match major {
        1 => {
            let l = rest.get(..2).ok_or("truncated .npy header")?;
            (u16::from_le_bytes([l[0], l[1]]) as usize, &rest[2..])
        }
        2 | 3 => {
            let l = rest.get(..4).ok_or("truncated .npy header")?;
            (
                u32::from_le_bytes([l[0], l[1], l[2], l[3]]) as usize,
                &rest[4..],
            )
        }
        v => return Err(format!("unsupported .npy version {v}")),
    };
    let header = rest.get(..len).ok_or("truncated .npy header")?;
    let header = std::str::from_utf8(header).map_err(|_| "the .npy header is not text")?;
    let data = &rest[len..];
    let descr = quoted_value(header, "descr").ok_or("the .npy header has no 'descr'")?;
    let dtype = Dtype::parse(descr)?;
    let fortran = header_value(header, "fortran_order").is_some_and(|v| v.starts_with("True"));
    let shape =
        parse_shape(header_value(header, "shape").ok_or("the .npy header has no 'shape'")?)?;
    if dtype.kind == b'O' {
        return Ok((dtype, Npy::Object(data.to_vec())));
    }
    array_from_raw(dtype, shape, fortran, data).map(|a| (dtype, Npy::Array(a)))
}

/// The text after `'key':` in a header dict.
fn header_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let at = header.find(&format!("'{key}'"))? + key.len() + 2;
    let rest = header[at..].trim_start().strip_prefix(':')?;
    Some(rest.trim_start())
}

/// A quoted string value in a header dict.
fn quoted_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let v = header_value(header, key)?;
    let q = v.chars().next().filter(|c| *c == '\'' || *c == '"')?;
    let end = v[1..].find(q)?;
    Some(&v[1..1 + end])
}

/// `(a, b, c)` → `[a, b, c]`.
fn parse_shape(v: &str) -> Result<Vec<usize>, String> {
    let inner = v
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or("malformed .npy shape")?;
    inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.trim_end_matches('L')
                .parse::<usize>()
                .map_err(|_| format!("malformed .npy shape ({s:?})"))
        })
        .collect()
}

/// Serialises an `f32` array as a version-1 `.npy` file.
pub fn write_f32(shape: &[usize], data: &[f32]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_text = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape_text}, }}");
    // Pad with spaces so that the data starts on a 64-byte boundary, ending in '\n'.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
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

    #[test]
    fn round_trips_and_fortran_order() {
        let bytes = write_f32(&[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let Npy::Array(a) = parse(&bytes).unwrap() else {
            panic!()
        };
        assert_eq!(a.shape, vec![2, 3]);
        assert_eq!(a.data, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let dt = Dtype::parse("<f8").unwrap();
        let raw: Vec<u8> = [1.0f64, 4.0, 2.0, 5.0, 3.0, 6.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let f = array_from_raw(dt, vec![2, 3], true, &raw).unwrap();
        assert_eq!(f.data, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(half_to_f64(0x3c00), 1.0);
        assert_eq!(
            Dtype::parse(">i2").unwrap().decode(&[0xff, 0xfe]).unwrap(),
            vec![-2.0]
        );
    }
}
