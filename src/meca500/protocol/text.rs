//! Allocation-free number formatting and field parsing shared by commands and messages.

use super::{EncodeError, MAX_ABS, ParseError};

/// Writes into a byte slice, counting the bytes that did not fit so that the caller can report
/// the size it needs.
pub(super) struct Writer<'a> {
    out: &'a mut [u8],
    len: usize,
}

impl<'a> Writer<'a> {
    pub(super) fn new(out: &'a mut [u8]) -> Self {
        Self { out, len: 0 }
    }

    pub(super) fn bytes(&mut self, bytes: &[u8]) {
        let end = self.len.saturating_add(bytes.len());
        if let Some(dst) = self.out.get_mut(self.len..end) {
            dst.copy_from_slice(bytes);
        }
        self.len = end;
    }

    pub(super) fn byte(&mut self, b: u8) {
        if let Some(dst) = self.out.get_mut(self.len) {
            *dst = b;
        }
        self.len = self.len.saturating_add(1);
    }

    /// Decimal digits of `n`, no sign, no leading zeros.
    pub(super) fn uint(&mut self, mut n: u64) {
        let mut buf = [0u8; 20];
        let mut used = 0;
        for slot in buf.iter_mut().rev() {
            // `n % 10 < 10`: the cast cannot truncate.
            *slot = b'0' + (n % 10) as u8;
            n /= 10;
            used += 1;
            if n == 0 {
                break;
            }
        }
        let start = buf.len().saturating_sub(used);
        self.bytes(buf.get(start..).unwrap_or(&[]));
    }

    /// `x` in fixed point with up to six decimals, trailing zeros (and a bare point) trimmed:
    /// `10`, `-20.5`, `0.000001`. Refuses non-finite values and |x| > [`MAX_ABS`]; `index` names
    /// the value in the error.
    pub(super) fn float(&mut self, x: f64, index: usize) -> Result<(), EncodeError> {
        let index = sat_u8(index);
        if !x.is_finite() {
            return Err(EncodeError::NonFinite { index });
        }
        let mag = if x < 0.0 { -x } else { x };
        if !(mag <= MAX_ABS) {
            return Err(EncodeError::OutOfRange { index });
        }
        // mag·1e6 ≤ 1e15 < 2^53: the scaled value and the rounded integer are exact enough in
        // f64 (spacing ≤ 0.125), and the cast cannot saturate.
        let micro = (mag * 1e6 + 0.5) as u64;
        if micro == 0 {
            self.byte(b'0');
            return Ok(());
        }
        if x < 0.0 {
            self.byte(b'-');
        }
        self.uint(micro / 1_000_000);
        let mut frac = micro % 1_000_000;
        if frac != 0 {
            let mut digits = [b'0'; 6];
            for slot in digits.iter_mut().rev() {
                *slot = b'0' + (frac % 10) as u8;
                frac /= 10;
            }
            let keep = digits.iter().rposition(|&d| d != b'0').map_or(0, |i| i + 1);
            self.byte(b'.');
            self.bytes(digits.get(..keep).unwrap_or(&[]));
        }
        Ok(())
    }

    /// Comma-separated decimals; indices start at `first`.
    pub(super) fn floats(&mut self, xs: &[f64], first: usize) -> Result<(), EncodeError> {
        for (i, x) in xs.iter().enumerate() {
            if i > 0 {
                self.byte(b',');
            }
            self.float(*x, first + i)?;
        }
        Ok(())
    }

    /// Appends the terminating NUL and returns the length, or the size needed.
    pub(super) fn finish(mut self) -> Result<usize, EncodeError> {
        self.byte(0);
        if self.len > self.out.len() {
            Err(EncodeError::BufferTooSmall { needed: self.len })
        } else {
            Ok(self.len)
        }
    }
}

/// Saturating conversion of an index to the `u8` carried in errors.
pub(super) fn sat_u8(i: usize) -> u8 {
    u8::try_from(i).unwrap_or(u8::MAX)
}

/// Number of comma-separated fields: 0 for an empty (or blank) list.
pub(super) fn field_count(list: &str) -> usize {
    if list.trim().is_empty() {
        0
    } else {
        list.split(',').count()
    }
}

/// The fields of a list, trimmed, with their indices.
pub(super) fn fields(list: &str) -> impl Iterator<Item = (usize, &str)> {
    let blank = list.trim().is_empty();
    list.split(',')
        .filter(move |_| !blank)
        .map(str::trim)
        .enumerate()
}

/// An unsigned decimal integer (digits only, no sign).
pub(super) fn parse_uint<T: core::str::FromStr>(s: &str, field: usize) -> Result<T, ParseError> {
    let field = sat_u8(field);
    if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
        return Err(ParseError::NotNumeric { field });
    }
    // Only digits: the only possible failure is overflow.
    s.parse().map_err(|_| ParseError::OutOfRange { field })
}

/// A 0/1 flag.
pub(super) fn parse_flag(s: &str, field: usize) -> Result<bool, ParseError> {
    match parse_uint::<u64>(s, field)? {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(ParseError::OutOfRange {
            field: sat_u8(field),
        }),
    }
}

/// A finite decimal with magnitude at most [`MAX_ABS`].
pub(super) fn parse_float(s: &str, field: usize) -> Result<f64, ParseError> {
    let f = sat_u8(field);
    // `str::parse` also accepts "inf", "nan" and exponents; the first two are refused below.
    let x: f64 = s.parse().map_err(|_| ParseError::NotNumeric { field: f })?;
    if !x.is_finite() {
        return Err(ParseError::NonFinite { field: f });
    }
    if !(-MAX_ABS..=MAX_ABS).contains(&x) {
        return Err(ParseError::OutOfRange { field: f });
    }
    Ok(x)
}

/// Exactly `K` decimals from `it` (the caller has checked the count).
pub(super) fn parse_floats<'a, const K: usize>(
    it: &mut impl Iterator<Item = (usize, &'a str)>,
) -> Result<[f64; K], ParseError> {
    let mut out = [0.0; K];
    for slot in out.iter_mut() {
        let (i, s) = it.next().ok_or(ParseError::BadSyntax)?;
        *slot = parse_float(s, i)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fmt(x: f64) -> Result<heapless::String<32>, EncodeError> {
        let mut buf = [0u8; 32];
        let mut w = Writer::new(&mut buf);
        w.float(x, 0)?;
        let n = w.finish()? - 1;
        Ok(heapless::String::try_from(core::str::from_utf8(&buf[..n]).unwrap()).unwrap())
    }

    #[test]
    fn float_formatting() {
        for (x, s) in [
            (10.0, "10"),
            (-20.5, "-20.5"),
            (0.000001, "0.000001"),
            (0.0000004, "0"),
            (-0.0000004, "0"),
            (-0.0, "0"),
            (0.0000005, "0.000001"),
            (1e9, "1000000000"),
            (-1e9, "-1000000000"),
            (0.015, "0.015"),
            (123.4567891, "123.456789"),
            (0.9999996, "1"),
            (190.0, "190"),
        ] {
            assert_eq!(fmt(x).unwrap().as_str(), s, "{x}");
        }
        assert_eq!(fmt(f64::NAN), Err(EncodeError::NonFinite { index: 0 }));
        assert_eq!(fmt(f64::INFINITY), Err(EncodeError::NonFinite { index: 0 }));
        assert_eq!(fmt(1.000001e9), Err(EncodeError::OutOfRange { index: 0 }));
        assert_eq!(fmt(-2e9), Err(EncodeError::OutOfRange { index: 0 }));
    }

    #[test]
    fn uint_formatting_and_buffer_size() {
        let mut buf = [0u8; 8];
        let mut w = Writer::new(&mut buf);
        w.uint(u64::MAX);
        assert_eq!(w.finish(), Err(EncodeError::BufferTooSmall { needed: 21 }));
        let mut buf = [0u8; 21];
        let mut w = Writer::new(&mut buf);
        w.uint(u64::MAX);
        assert_eq!(w.finish(), Ok(21));
        assert_eq!(&buf[..20], b"18446744073709551615");
    }

    #[test]
    fn field_parsing() {
        assert_eq!(parse_float("1.5", 0), Ok(1.5));
        assert_eq!(parse_float("1e3", 0), Ok(1000.0));
        assert_eq!(
            parse_float("x", 3),
            Err(ParseError::NotNumeric { field: 3 })
        );
        assert_eq!(parse_float("", 3), Err(ParseError::NotNumeric { field: 3 }));
        assert_eq!(
            parse_float("nan", 1),
            Err(ParseError::NonFinite { field: 1 })
        );
        assert_eq!(
            parse_float("-inf", 1),
            Err(ParseError::NonFinite { field: 1 })
        );
        assert_eq!(
            parse_float("2e9", 2),
            Err(ParseError::OutOfRange { field: 2 })
        );
        assert_eq!(parse_uint::<u32>("42", 0), Ok(42));
        assert_eq!(
            parse_uint::<u32>("-1", 0),
            Err(ParseError::NotNumeric { field: 0 })
        );
        assert_eq!(
            parse_uint::<u32>("+1", 0),
            Err(ParseError::NotNumeric { field: 0 })
        );
        assert_eq!(
            parse_uint::<u32>("1.0", 0),
            Err(ParseError::NotNumeric { field: 0 })
        );
        assert_eq!(
            parse_uint::<u32>("4294967296", 5),
            Err(ParseError::OutOfRange { field: 5 })
        );
        assert_eq!(parse_flag("1", 0), Ok(true));
        assert_eq!(parse_flag("2", 4), Err(ParseError::OutOfRange { field: 4 }));
        assert_eq!(field_count(""), 0);
        assert_eq!(field_count(" "), 0);
        assert_eq!(field_count("1"), 1);
        assert_eq!(field_count("1,,2"), 3);
        assert_eq!(fields(" ").count(), 0);
    }
}
