//! File helpers shared by every layer that writes: atomic writes, CSV bytes and the output
//! folder of a job. A leaf: it imports nothing of talus but the error type.

pub mod job;
pub mod progress;
pub mod stamp;
pub mod table;

use std::io::Write;
use std::path::Path;

use crate::error::{parse_toml, Error, Result};

/// The first of `inputs` that is the same file as `output` (both resolved; an output that does
/// not exist yet is none of them): a write there would destroy an input.
pub(crate) fn input_at<'a, P: AsRef<Path>>(output: &Path, inputs: &'a [P]) -> Option<&'a Path> {
    let out = std::fs::canonicalize(output).ok()?;
    inputs.iter().map(|i| i.as_ref()).find(|i| std::fs::canonicalize(i).is_ok_and(|i| i == out))
}

/// Reads a whole input file. Only a regular file (or a symlink to one) is read: a FIFO or a
/// device could block or never end, and a folder is no file.
pub(crate) fn read_bytes(path: &Path, what: &'static str) -> Result<Vec<u8>> {
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => Err(Error::File {
            path: path.to_path_buf(),
            reason: format!(
                "is not a regular file ({}): the {what} must be a file",
                if m.is_dir() { "a folder" } else { "a FIFO, socket or device" }
            ),
        }),
        _ => std::fs::read(path).map_err(|e| Error::io(path, "cannot read", e)),
    }
}

/// Reads a whole input file as UTF-8 text (see [`read_bytes`]).
pub(crate) fn read_text(path: &Path, what: &'static str) -> Result<String> {
    String::from_utf8(read_bytes(path, what)?).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        format: what,
        message: format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
    })
}

/// Reads a TOML file into `T`; errors name the file and, for `what` ("atlas", "experiment"…),
/// the line and key that the parser could not take.
pub(crate) fn read_toml<T: serde::de::DeserializeOwned>(path: &Path, what: &'static str) -> Result<T> {
    parse_toml(&read_text(path, what)?, path, what)
}

/// Writes `value` as pretty JSON (stable key order, a final newline) through [`write_atomic`].
pub(crate) fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let json = serde_json::to_string_pretty(value)
        .map_err(|e| Error::File { path: path.to_path_buf(), reason: format!("cannot be written as JSON: {e}") })?;
    write_atomic(path, format!("{json}\n").as_bytes())
}

/// Writes a file through a temporary sibling and a rename, so a reader never sees half of it.
/// Only a regular file is ever replaced: a symlink, a FIFO, a device or a folder in the way is
/// an error.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    refuse_special(path)?;
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "cannot create folder", e))?;
    job::journal(path)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let _ = std::fs::remove_file(&tmp);
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(|e| Error::io(&tmp, "cannot create", e))?;
    file.write_all(contents).and_then(|_| file.sync_all()).map_err(|e| Error::io(&tmp, "cannot write", e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, "cannot move into place", e))
}

/// An error if `path` exists and is anything but a regular file (checked without following a
/// symlink), so that no write replaces it.
fn refuse_special(path: &Path) -> Result<()> {
    let Ok(meta) = std::fs::symlink_metadata(path) else { return Ok(()) };
    let kind = meta.file_type();
    let what = if kind.is_file() {
        return Ok(());
    } else if kind.is_symlink() {
        "a symbolic link"
    } else if kind.is_dir() {
        "a folder"
    } else {
        "a special file (FIFO, socket or device)"
    };
    Err(Error::File {
        path: path.to_path_buf(),
        reason: format!("is {what}; talus writes only regular files and will not replace it"),
    })
}

/// The SHA-256 of bytes, as 64 lowercase hex digits.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    hex(&sha2::Sha256::digest(bytes))
}

/// Bytes as lowercase hexadecimal.
pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// A CSV table in memory: a header row, then the rows.
pub(crate) fn csv_bytes<S: AsRef<str>>(header: &[S], rows: impl IntoIterator<Item = Vec<String>>) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header.iter().map(|h| h.as_ref())).expect("writing to memory");
    for r in rows {
        w.write_record(&r).expect("writing to memory");
    }
    w.into_inner().expect("writing to memory")
}

/// Appends `x` as `format!("{x}")` writes it (the shortest digits that read back as `x`, laid
/// out without an exponent), from ryu's digits: a fifth of the instructions, for the rows a
/// study streams.
pub(crate) fn push_f64(out: &mut Vec<u8>, x: f64) {
    if !x.is_finite() || short_decimal(x) {
        // Where two shortest decimals can lie equally close, ryu rounds to even and Display up:
        // only a double whose exact decimal has at most 18 significant digits (or that is huge).
        out.extend_from_slice(format!("{x}").as_bytes());
        return;
    }
    let mut buffer = ryu::Buffer::new();
    let text = buffer.format_finite(x).as_bytes();
    let (negative, text) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, text),
    };
    if negative {
        out.push(b'-');
    }
    // ryu writes d.ddd, ddd.d or d.ddde±x: the digits D and the exponent E of x = 0.D × 10^E.
    let (mantissa, exponent) = match text.iter().position(|&c| c == b'e') {
        Some(k) => {
            (&text[..k], std::str::from_utf8(&text[k + 1..]).ok().and_then(|e| e.parse::<i32>().ok()).unwrap_or(0))
        }
        None => (text, 0),
    };
    let point = mantissa.iter().position(|&c| c == b'.').unwrap_or(mantissa.len());
    // At most 17 significant digits, and a zero before or after the point.
    let mut all = [0u8; 24];
    let mut n_all = 0;
    for &c in mantissa.iter().filter(|&&c| c != b'.') {
        all[n_all] = c;
        n_all += 1;
    }
    let leading = all[..n_all].iter().take_while(|&&c| c == b'0').count();
    let trailing = all[leading..n_all].iter().rev().take_while(|&&c| c == b'0').count();
    let digits = &all[leading..n_all - trailing];
    if digits.is_empty() {
        out.push(b'0');
        return;
    }
    let e = point as i32 - leading as i32 + exponent;
    let n = digits.len() as i32;
    if e <= 0 {
        out.extend_from_slice(b"0.");
        out.extend(std::iter::repeat_n(b'0', (-e) as usize));
        out.extend_from_slice(digits);
    } else if e >= n {
        out.extend_from_slice(digits);
        out.extend(std::iter::repeat_n(b'0', (e - n) as usize));
    } else {
        out.extend_from_slice(&digits[..e as usize]);
        out.push(b'.');
        out.extend_from_slice(&digits[e as usize..]);
    }
}

/// Whether the exact decimal value of a finite `x` has at most 18 significant digits, or
/// `|x|` ≥ 2⁶⁴ (where this is not worked out): the only doubles at which two shortest decimals
/// of at most 17 digits can lie equally close (their midpoint is `x` itself).
fn short_decimal(x: f64) -> bool {
    let bits = x.to_bits();
    let (raw_exponent, fraction) = (((bits >> 52) & 0x7ff) as i32, bits & ((1u64 << 52) - 1));
    let (mantissa, exponent) =
        if raw_exponent == 0 { (fraction, -1074) } else { (fraction | 1 << 52, raw_exponent - 1075) };
    if mantissa == 0 {
        return true;
    }
    // x = m 2^e with m odd.
    let zeros = mantissa.trailing_zeros();
    let (m, e) = ((mantissa >> zeros) as u128, exponent + zeros as i32);
    const LIMIT: u128 = 1_000_000_000_000_000_000; // 10^18
    if e < 0 {
        // x = m 5^-e / 10^-e, and m 5^-e is odd: its digits are x's significant digits.
        -e <= 27 && m * 5u128.pow((-e) as u32) < LIMIT
    } else if e <= 64 {
        let mut v = m << e;
        while v % 10 == 0 {
            v /= 10;
        }
        v < LIMIT
    } else {
        true
    }
}

/// One CSV line in memory, quoted as needed.
pub(crate) fn csv_line<S: AsRef<str>>(fields: &[S]) -> Vec<u8> {
    let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
    w.write_record(fields.iter().map(|f| f.as_ref())).expect("writing to memory");
    w.into_inner().expect("writing to memory")
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::{RngCore, SeedableRng};

    fn text(x: f64) -> String {
        let mut out = Vec::new();
        push_f64(&mut out, x);
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn floats_are_written_as_display_writes_them() {
        for x in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            1e-7,
            1e16,
            1e22,
            1e300,
            5e-324,
            f64::MAX,
            f64::MIN_POSITIVE,
            123.456,
            -4.8,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.000012,
            1234567890123456789.0,
            // A tie: ryu's shortest rounds to even (…225.2), Display up (…225.3).
            f64::from_bits(0x43010ab465d9c14a),
        ] {
            assert_eq!(text(x), format!("{x}"), "{x:e}");
        }
        // A seeded campaign: 10^6 doubles of every exponent (random bit patterns) and 10^6 of a
        // study's sizes (perturbations and outputs, decimals of up to 17 digits).
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(33);
        for k in 0..2_000_000 {
            let x = if k % 2 == 0 {
                f64::from_bits(rng.next_u64())
            } else {
                let digits = 1 + rng.next_u64() % 17;
                let mantissa = (rng.next_u64() % 10u64.pow(digits as u32)) as f64;
                mantissa
                    * 10f64.powi((rng.next_u64() % 30) as i32 - 20)
                    * if rng.next_u64() % 2 == 0 { 1.0 } else { -1.0 }
            };
            assert_eq!(text(x), format!("{x}"), "{:#x}", x.to_bits());
        }
    }
}
