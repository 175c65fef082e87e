//! Streaming CSV of numeric time series, units in the header.
//!
//! The first line is the header `time_s,tip_m,...` (name, underscore, unit)
//! and every further line one row of numbers: plain CSV without comment
//! lines, so spreadsheets and `pandas.read_csv` read it as it is.
//!
//! Numbers use the shortest round-trip representation, so parsing a field
//! gives back the identical f64; the digits come from `zmij` (about twice as
//! fast as `ryu` on this program's numbers, several times `core::fmt`) laid
//! out as Rust's `{}` and `{:e}` lay them out. The text is `format!`'s except
//! when the value lies exactly halfway between two shortest candidates (a
//! value with few significant bits, such as 1940511027730999.25): zmij then
//! rounds half to even, as `ryu` and Python's `repr` do, where `core::fmt`
//! rounds half up. Both parse back to the same f64. Magnitudes below 10⁻⁴ or from 10¹⁵ up are
//! written in exponent form (`1.5e-7`), because Rust's `{}` never uses an
//! exponent and would spell 10⁻³⁰⁰ with 300 zeros. NaN (a missing sample) is an
//! empty field, which pandas also reads as NaN; infinities are `inf`/`-inf`.
//!
//! Rows go through a `BufWriter` and one reused line buffer: memory use does
//! not depend on the number of rows.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Bytes buffered before a write to the file: 64 KiB, a system call per
/// about 400 rows of nine numbers (8 KiB, the default, made one per 50).
pub const WRITE_BUFFER_BYTES: usize = 1 << 16;

/// One CSV column: the header reads `name_unit` (just `name` if the unit is empty).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column<'a> {
    pub name: &'a str,
    pub unit: &'a str,
}

impl<'a> Column<'a> {
    pub const fn new(name: &'a str, unit: &'a str) -> Self {
        Column { name, unit }
    }

    /// The header field, `name_unit`.
    pub fn header(&self) -> String {
        if self.unit.is_empty() {
            self.name.to_string()
        } else {
            format!("{}_{}", self.name, self.unit)
        }
    }
}

/// Writes rows of f64 as CSV, one row per call, without holding them.
#[derive(Debug)]
pub struct CsvWriter<W: Write = BufWriter<File>> {
    out: W,
    /// Names the output in error messages (a file path or "stdout").
    label: PathBuf,
    columns: usize,
    rows: u64,
    line: Vec<u8>,
}

impl CsvWriter<BufWriter<File>> {
    /// Creates (truncates) `path` and writes the header line.
    pub fn create(path: impl AsRef<Path>, columns: &[Column<'_>]) -> io::Result<Self> {
        let path = path.as_ref();
        let file = File::create(path).map_err(|e| {
            io::Error::new(e.kind(), format!("could not create CSV file `{}`: {e}", path.display()))
        })?;
        CsvWriter::from_writer(BufWriter::with_capacity(WRITE_BUFFER_BYTES, file), columns, path)
    }

    /// Flushes the buffer. Call it: dropping the writer flushes too, but
    /// silently discards a write error such as a full disk.
    pub fn finish(self) -> io::Result<()> {
        let label = self.label.clone();
        self.into_inner()?.into_inner().map_err(|e| context(&label, "flush", e.into_error()))?;
        Ok(())
    }
}

impl<W: Write> CsvWriter<W> {
    /// Writes the header to `out`; `label` names it in error messages.
    pub fn from_writer(mut out: W, columns: &[Column<'_>], label: impl Into<PathBuf>) -> io::Result<Self> {
        let label = label.into();
        if columns.is_empty() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("CSV `{}` needs at least one column", label.display()),
            ));
        }
        let mut header = String::new();
        for (i, c) in columns.iter().enumerate() {
            let bad = |s: &str| s.contains([',', '"', '\n', '\r']);
            if c.name.is_empty() || bad(c.name) || bad(c.unit) {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!(
                        "CSV `{}` column {i} (\"{}\", unit \"{}\"): names and units the name must be \
                         non-empty, and neither may hold commas, quotes or line breaks",
                        label.display(),
                        c.name,
                        c.unit
                    ),
                ));
            }
            if i > 0 {
                header.push(',');
            }
            header.push_str(&c.header());
        }
        header.push('\n');
        out.write_all(header.as_bytes()).map_err(|e| context(&label, "write the header of", e))?;
        Ok(CsvWriter {
            out,
            label,
            columns: columns.len(),
            rows: 0,
            line: Vec::with_capacity(24 * columns.len()),
        })
    }

    /// A writer going on with an output that already holds the header of
    /// `columns` and `rows` rows (written by another writer of the same
    /// columns): nothing is written now, rows are counted on from `rows`.
    pub fn resume(out: W, columns: &[Column<'_>], label: impl Into<PathBuf>, rows: u64) -> io::Result<Self> {
        let probe = CsvWriter::from_writer(io::sink(), columns, label)?;
        Ok(CsvWriter { out, label: probe.label, columns: probe.columns, rows, line: probe.line })
    }

    /// Writes one row; `values.len()` must equal the number of columns.
    pub fn write_row(&mut self, values: &[f64]) -> io::Result<()> {
        if values.len() != self.columns {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "CSV `{}` row {}: {} values for {} columns",
                    self.label.display(),
                    self.rows + 1,
                    values.len(),
                    self.columns
                ),
            ));
        }
        self.line.clear();
        for (i, &v) in values.iter().enumerate() {
            if i > 0 {
                self.line.push(b',');
            }
            push_number_bytes(&mut self.line, v);
        }
        self.line.push(b'\n');
        self.out.write_all(&self.line).map_err(|e| context(&self.label, "write a row to", e))?;
        self.rows += 1;
        Ok(())
    }

    /// Rows written so far (not counting the header).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Flushes what was written so far (a live recording, read while it runs).
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush().map_err(|e| context(&self.label, "flush", e))
    }

    /// Flushes and returns the underlying writer.
    pub fn into_inner(mut self) -> io::Result<W> {
        self.out.flush().map_err(|e| context(&self.label, "flush", e))?;
        Ok(self.out)
    }
}

/// Appends `v` as a CSV field that parses back to the same f64.
pub fn push_number(line: &mut String, v: f64) {
    let mut bytes = Vec::with_capacity(24);
    push_number_bytes(&mut bytes, v);
    // Only ASCII is written.
    line.push_str(std::str::from_utf8(&bytes).unwrap_or(""));
}

/// [`push_number`] into a byte buffer (the writer's row).
fn push_number_bytes(line: &mut Vec<u8>, v: f64) {
    if v.is_nan() {
        return;
    }
    if v.is_infinite() {
        line.extend_from_slice(if v > 0.0 { b"inf" } else { b"-inf" });
        return;
    }
    if v == 0.0 {
        // Most sensor readings and commands through the Pi's half-wave
        // chain: `{}`'s "0" and "-0" without the digit search.
        line.extend_from_slice(if v.is_sign_negative() { b"-0" } else { b"0" });
        return;
    }
    let a = v.abs();
    let mut buf = zmij::Buffer::new();
    let text = buf.format_finite(v).as_bytes();
    // zmij writes plain decimals from 1e-5 to below 1e16 (with ".0" on whole
    // numbers) and `d.ddde-x` / `d.ddde+x` exponents outside: the same text
    // as `{}` and `{:e}` except on [1e-5, 1e-4), [1e15, 1e16), the ".0" and
    // the `+` (ryu's text exactly, but for that `+`).
    if (1e-4..1e15).contains(&a) || a == 0.0 {
        line.extend_from_slice(text.strip_suffix(b".0").unwrap_or(text));
    } else if a < 1e-5 {
        line.extend_from_slice(text);
    } else if a >= 1e16 {
        line.extend(text.iter().filter(|&&c| c != b'+'));
    } else if let Some((negative, digits)) = below_1e_minus_4(text) {
        // [1e-5, 1e-4) without parsing: zmij's `0.0000ddd` is `d.dde-5`.
        if negative {
            line.push(b'-');
        }
        line.push(digits[0]);
        if digits.len() > 1 {
            line.push(b'.');
            line.extend_from_slice(&digits[1..]);
        }
        line.extend_from_slice(b"e-5");
    } else {
        let (negative, digits, exp10) = shortest_digits(text);
        if negative {
            line.push(b'-');
        }
        push_exponent_form(line, digits, exp10);
    }
}

/// The sign and the significant digits of zmij's text for a magnitude in
/// [1e-5, 1e-4), `[-]0.0000ddd` (digits without leading or trailing zeros);
/// `None` for any other text.
#[inline]
fn below_1e_minus_4(text: &[u8]) -> Option<(bool, &[u8])> {
    let (negative, body) = match text {
        [b'-', rest @ ..] => (true, rest),
        _ => (false, text),
    };
    let digits = body.strip_prefix(b"0.0000")?;
    match digits {
        [first, .., last] if *first != b'0' && *last != b'0' => Some((negative, digits)),
        [only] if *only != b'0' => Some((negative, digits)),
        _ => None,
    }
}

/// The shortest round-trip digits of a `zmij` output, without leading or
/// trailing zeros (`b"0"` for zero), and `e` such that |v| = digits × 10^e.
fn shortest_digits(bytes: &[u8]) -> (bool, ShortDigits, i32) {
    let (negative, rest) = match bytes.first() {
        Some(b'-') => (true, &bytes[1..]),
        _ => (false, bytes),
    };
    let (mantissa, mut exp10) = match rest.iter().position(|&c| c == b'e') {
        Some(i) => (&rest[..i], parse_exponent(&rest[i + 1..])),
        None => (rest, 0),
    };
    let mut digits = ShortDigits::default();
    let mut after_point = false;
    for &c in mantissa {
        if c == b'.' {
            after_point = true;
        } else {
            if after_point {
                exp10 -= 1;
            }
            if !(digits.len == 0 && c == b'0') {
                digits.push(c);
            }
        }
    }
    while digits.len > 1 && digits.bytes[digits.len - 1] == b'0' {
        digits.len -= 1;
        exp10 += 1;
    }
    if digits.len == 0 {
        digits.push(b'0');
        exp10 = 0;
    }
    (negative, digits, exp10)
}

fn parse_exponent(text: &[u8]) -> i32 {
    let (sign, digits) = match text.first() {
        Some(b'-') => (-1, &text[1..]),
        _ => (1, text),
    };
    sign * digits.iter().fold(0i32, |acc, &c| acc * 10 + i32::from(c - b'0'))
}

/// At most 17 significant digits (an f64's shortest form never needs more).
#[derive(Default)]
struct ShortDigits {
    bytes: [u8; 24],
    len: usize,
}

impl ShortDigits {
    fn push(&mut self, c: u8) {
        self.bytes[self.len] = c;
        self.len += 1;
    }
}

/// Rust's `{:e}`: `d`, or `d.d…d`, then `e` and the exponent.
fn push_exponent_form(line: &mut Vec<u8>, d: ShortDigits, exp10: i32) {
    line.push(d.bytes[0]);
    if d.len > 1 {
        line.push(b'.');
        line.extend_from_slice(&d.bytes[1..d.len]);
    }
    line.push(b'e');
    let e = exp10 + d.len as i32 - 1;
    if e < 0 {
        line.push(b'-');
    }
    // |e| ≤ 324: three digits.
    let mut u = e.unsigned_abs();
    let mut tmp = [0u8; 4];
    let mut i = tmp.len();
    loop {
        i -= 1;
        tmp[i] = b'0' + (u % 10) as u8;
        u /= 10;
        if u == 0 {
            break;
        }
    }
    line.extend_from_slice(&tmp[i..]);
}

fn context(label: &Path, action: &str, e: io::Error) -> io::Error {
    io::Error::new(e.kind(), format!("could not {action} CSV `{}`: {e}", label.display()))
}

#[cfg(test)]
mod tests {
    use super::push_number;
    use proptest::prelude::*;

    /// What the writer did before ryu and zmij: Rust's own shortest round-trip text.
    fn with_core_fmt(v: f64) -> String {
        if v.is_nan() {
            return String::new();
        }
        if v.is_infinite() {
            return if v > 0.0 { "inf" } else { "-inf" }.into();
        }
        let a = v.abs();
        if a != 0.0 && !(1e-4..1e15).contains(&a) {
            format!("{v:e}")
        } else {
            format!("{v}")
        }
    }

    fn ours(v: f64) -> String {
        let mut s = String::new();
        push_number(&mut s, v);
        s
    }

    #[test]
    fn same_text_as_core_fmt_on_edge_values() {
        let values = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            100.0,
            1e-4,
            9.999_999_999_999_999e-5,
            1e15,
            999_999_999_999_999.9,
            1e16,
            1.5e-7,
            0.1 + 0.2,
            123_456.789,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -f64::MAX,
            1e300,
            2.5e-310,
            0.000_123_4,
            // 1940511027730999.25 lies halfway between …999.2 and …999.3:
            // zmij (like ryu) rounds half to even (the one case the texts differ).
            1_940_511_027_730_999.2,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            std::f64::consts::PI * 1e-12,
            // [1e-5, 1e-4), zmij's `0.0000ddd`: the base motion's sizes.
            7.04e-5,
            -7.04e-5,
            1e-5,
            -1e-5,
            9.999_999_999_999_999e-5,
            2.5e-5,
            -3.141_592_653_589_793e-5,
        ];
        for v in values {
            if v == 1_940_511_027_730_999.2 {
                assert_eq!(ours(v), "1.9405110277309992e15");
                assert_eq!(with_core_fmt(v), "1.9405110277309993e15");
            } else {
                assert_eq!(ours(v), with_core_fmt(v), "{v:?}");
            }
        }
        assert_eq!(ours(1.5e-7), "1.5e-7");
        assert_eq!(ours(100.0), "100");
        assert_eq!(ours(-0.0), "-0");
        assert_eq!(ours(0.00012), "0.00012");
        assert_eq!(ours(7.04e-5), "7.04e-5");
        assert_eq!(ours(-1e-5), "-1e-5");
        assert_eq!(ours(-3.141_592_653_589_793e-5), "-3.141592653589793e-5");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn same_text_as_core_fmt_on_any_bits(bits in any::<u64>()) {
            let v = f64::from_bits(bits);
            let (a, b) = (ours(v), with_core_fmt(v));
            if a != b {
                // Only an exact tie between two shortest candidates may differ,
                // in the last digit, and both round-trip.
                prop_assert_eq!(a.len(), b.len(), "{} vs {}", a, b);
                prop_assert_eq!(a.parse::<f64>().map(f64::to_bits), Ok(bits));
                let differing = a.bytes().zip(b.bytes()).filter(|(x, y)| x != y).count();
                prop_assert_eq!(differing, 1, "{} vs {}", a, b);
            }
        }

        #[test]
        fn same_text_as_core_fmt_on_signal_sizes(m in -1.0f64..1.0, e in -9i32..4) {
            let v = m * 10f64.powi(e);
            prop_assert_eq!(ours(v), with_core_fmt(v));
            prop_assert_eq!(ours(v).parse::<f64>().unwrap_or(f64::NAN).to_bits(), v.to_bits());
        }
    }
}
