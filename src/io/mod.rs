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
pub fn input_at<'a, P: AsRef<Path>>(output: &Path, inputs: &'a [P]) -> Option<&'a Path> {
    let out = std::fs::canonicalize(output).ok()?;
    inputs.iter().map(|i| i.as_ref()).find(|i| std::fs::canonicalize(i).is_ok_and(|i| i == out))
}

/// Reads a whole input file. Only a regular file (or a symlink to one) is read: a FIFO or a
/// device could block or never end, and a folder is no file.
pub fn read_bytes(path: &Path, what: &'static str) -> Result<Vec<u8>> {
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
pub fn read_text(path: &Path, what: &'static str) -> Result<String> {
    String::from_utf8(read_bytes(path, what)?).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        format: what,
        message: format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
    })
}

/// Reads a TOML file into `T`; errors name the file and, for `what` ("atlas", "experiment"…),
/// the line and key that the parser could not take.
pub fn read_toml<T: serde::de::DeserializeOwned>(path: &Path, what: &'static str) -> Result<T> {
    parse_toml(&read_text(path, what)?, path, what)
}

/// Writes `value` as pretty JSON (stable key order, a final newline) through [`write_atomic`].
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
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
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// A CSV table in memory: a header row, then the rows.
pub fn csv_bytes<S: AsRef<str>>(header: &[S], rows: impl IntoIterator<Item = Vec<String>>) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header.iter().map(|h| h.as_ref())).expect("writing to memory");
    for r in rows {
        w.write_record(&r).expect("writing to memory");
    }
    w.into_inner().expect("writing to memory")
}

/// One CSV line in memory, quoted as needed.
pub fn csv_line<S: AsRef<str>>(fields: &[S]) -> Vec<u8> {
    let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
    w.write_record(fields.iter().map(|f| f.as_ref())).expect("writing to memory");
    w.into_inner().expect("writing to memory")
}
