//! A sweep as one portable file: what `GET /api/sweeps/{id}/archive` writes and `POST
//! /api/sweeps/import` reads ([`routes`]), so a study moves to another coordinator, or
//! outlives the one it ran on, without copying the whole database.
//!
//! The file is gzip of JSON lines. The first line is a [`Header`] (what the file is, its
//! format, the schema of the database it came from, the sweep's id and name); then one
//! [`Block`] per line: a table's name, the columns given, and rows of values (integers, reals,
//! texts, `null`, and blobs as `{"base64": …}`); the last line is an [`End`] with the count of
//! lines and of rows per table and the SHA-256 of every line before it. A file cut short, or
//! edited after it was written, fails those checks, and a file from a newer format or schema is
//! refused by name: [`Reader`] checks all of it before the store writes anything.
//!
//! Reals travel as JSON numbers with serde_json's `float_roundtrip`, so every stored `f64`
//! comes back bit for bit; blobs (checkpoints, policies) as base64.
//!
//! **Architecture Invariant:** this module knows the file, not the database or HTTP; which
//! tables and columns a sweep is made of, and how ids are given anew, is the store's
//! (`store::archive`).

pub mod routes;

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read, Write};

use base64::Engine;
use flate2::read::GzDecoder;
use flate2::write::GzEncoder;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sha2::{Digest, Sha256};

/// What the header's `archive` field says.
pub const KIND: &str = "waddington-sweep-archive";

/// The newest format this coordinator writes and reads; older ones are read too.
pub const FORMAT: u32 = 1;

/// The archive's media type.
pub const MEDIA_TYPE: &str = "application/gzip";

/// The longest line read (a trial's rows, or one checkpoint in base64): a longer one is refused,
/// so a hostile file cannot make the reader hold gigabytes for one line.
pub const MAX_LINE_BYTES: u64 = 256 << 20;

/// The file's first line.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// Always [`KIND`].
    pub archive: String,
    pub format: u32,
    /// The exporting database's schema: its latest migration's version.
    pub schema: i64,
    /// The exporting coordinator's version.
    pub coordinator: String,
    /// Unix seconds.
    pub exported_at: f64,
    /// The sweep's id on the exporting coordinator.
    pub sweep_id: i64,
    pub name: String,
}

/// Rows of one table.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Block {
    pub table: String,
    pub columns: Vec<String>,
    pub rows: Vec<Vec<Value>>,
}

/// The last line.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct End {
    pub end: Totals,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Totals {
    /// Lines before the end line, the header's included.
    pub lines: u64,
    /// Rows per table.
    pub rows: BTreeMap<String, u64>,
    /// Of the bytes of every line before the end line, their newlines included.
    pub sha256: String,
}

/// Why a file is not an archive this coordinator can import.
#[derive(Debug, thiserror::Error)]
pub enum ArchiveError {
    #[error("{0}")]
    Invalid(String),
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// A blob as the archive carries it.
pub fn blob(bytes: &[u8]) -> Value {
    serde_json::json!({ "base64": base64::engine::general_purpose::STANDARD.encode(bytes) })
}

/// The bytes of a blob value, or None when `v` is not one.
pub fn blob_bytes(v: &Value) -> Option<Result<Vec<u8>, String>> {
    let text = v.as_object().filter(|o| o.len() == 1)?.get("base64")?.as_str()?;
    Some(base64::engine::general_purpose::STANDARD.decode(text).map_err(|e| format!("a blob that is not base64: {e}")))
}

/// Writes an archive: the header, blocks, then [`Writer::finish`] for the end line.
pub struct Writer<W: Write> {
    out: GzEncoder<W>,
    hash: Sha256,
    totals: Totals,
}

impl<W: Write> Writer<W> {
    pub fn new(out: W, header: &Header) -> std::io::Result<Self> {
        let mut w = Writer { out: GzEncoder::new(out, flate2::Compression::fast()), hash: Sha256::new(), totals: Totals::default() };
        w.line(&serde_json::to_vec(header)?)?;
        Ok(w)
    }

    pub fn block(&mut self, block: &Block) -> std::io::Result<()> {
        *self.totals.rows.entry(block.table.clone()).or_default() += block.rows.len() as u64;
        self.line(&serde_json::to_vec(block)?)
    }

    fn line(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.hash.update(bytes);
        self.hash.update(b"\n");
        self.out.write_all(bytes)?;
        self.out.write_all(b"\n")?;
        self.totals.lines += 1;
        Ok(())
    }

    /// Writes the end line and the gzip trailer; the totals written.
    pub fn finish(mut self) -> std::io::Result<(W, Totals)> {
        self.totals.sha256 = format!("{:x}", self.hash.finalize_reset());
        let end = End { end: self.totals.clone() };
        self.out.write_all(&serde_json::to_vec(&end)?)?;
        self.out.write_all(b"\n")?;
        Ok((self.out.finish()?, end.end))
    }
}

/// Reads an archive line by line, checking as it goes: [`Reader::next_block`] gives each block
/// and, after the last, checks the end line (counts, SHA-256, nothing after it). A caller that
/// reads to the end has read a whole, unedited archive.
pub struct Reader<R: Read> {
    input: BufReader<GzDecoder<R>>,
    hash: Sha256,
    seen: Totals,
    line: u64,
    ended: bool,
}

impl<R: Read> Reader<R> {
    /// Opens the archive and reads its header.
    pub fn new(input: R) -> Result<(Self, Header), ArchiveError> {
        let mut r = Reader { input: BufReader::new(GzDecoder::new(input)), hash: Sha256::new(), seen: Totals::default(), line: 0, ended: false };
        let first = r.next_line()?.ok_or_else(|| invalid("the archive is empty"))?;
        let header: Header = serde_json::from_slice(&first).map_err(|e| {
            // Not an archive at all, or one whose header this coordinator does not know.
            let kind = serde_json::from_slice::<Value>(&first).ok().and_then(|v| v.get("archive").cloned());
            match kind {
                Some(Value::String(k)) if k == KIND => invalid(format!("its header cannot be read: {e}")),
                _ => invalid("it is not a Waddington sweep archive (its first line is no archive header)"),
            }
        })?;
        if header.archive != KIND {
            return Err(invalid(format!("it is a {:?}, not a {KIND}", header.archive)));
        }
        if header.format > FORMAT || header.format == 0 {
            return Err(invalid(format!(
                "it is of archive format {}, newer than this coordinator reads ({FORMAT}): import it with a newer coordinator",
                header.format
            )));
        }
        r.account(&first);
        Ok((r, header))
    }

    /// The next block, or None once the end line has been read and checked.
    pub fn next_block(&mut self) -> Result<Option<Block>, ArchiveError> {
        if self.ended {
            return Ok(None);
        }
        let Some(line) = self.next_line()? else {
            return Err(invalid(format!("it is cut short: it ends after line {} without its end line", self.line)));
        };
        if let Ok(end) = serde_json::from_slice::<End>(&line) {
            self.check_end(end.end)?;
            self.ended = true;
            return Ok(None);
        }
        let block: Block =
            serde_json::from_slice(&line).map_err(|e| invalid(format!("line {} is neither rows of a table nor the end line: {e}", self.line)))?;
        if let Some(bad) = block.rows.iter().position(|r| r.len() != block.columns.len()) {
            return Err(invalid(format!(
                "line {} ({}): row {} has {} values for {} columns",
                self.line,
                block.table,
                bad + 1,
                block.rows[bad].len(),
                block.columns.len()
            )));
        }
        self.account(&line);
        *self.seen.rows.entry(block.table.clone()).or_default() += block.rows.len() as u64;
        Ok(Some(block))
    }

    fn account(&mut self, line: &[u8]) {
        self.hash.update(line);
        self.hash.update(b"\n");
        self.seen.lines += 1;
    }

    fn check_end(&mut self, end: Totals) -> Result<(), ArchiveError> {
        self.seen.sha256 = format!("{:x}", self.hash.finalize_reset());
        if end.sha256 != self.seen.sha256 {
            return Err(invalid(format!(
                "its content does not match its checksum (SHA-256 {} recorded, {} read): it was changed after it was written",
                end.sha256, self.seen.sha256
            )));
        }
        if end != self.seen {
            return Err(invalid(format!(
                "it records {} lines and rows {:?}, and holds {} lines and rows {:?}",
                end.lines, end.rows, self.seen.lines, self.seen.rows
            )));
        }
        if self.next_line()?.is_some() {
            return Err(invalid("it goes on after its end line"));
        }
        Ok(())
    }

    /// The next line without its newline; None at the end of the data. A line longer than
    /// [`MAX_LINE_BYTES`], or data that is not gzip or is cut short, is an error.
    fn next_line(&mut self) -> Result<Option<Vec<u8>>, ArchiveError> {
        let mut buf = Vec::new();
        let n = (&mut self.input)
            .take(MAX_LINE_BYTES + 1)
            .read_until(b'\n', &mut buf)
            .map_err(|e| invalid(format!("it is not whole gzip ({e}) after line {}: cut short or damaged", self.line)))?;
        if n == 0 {
            return Ok(None);
        }
        self.line += 1;
        if buf.last() != Some(&b'\n') {
            if buf.len() as u64 > MAX_LINE_BYTES {
                return Err(invalid(format!("line {} is longer than {} MiB", self.line, MAX_LINE_BYTES >> 20)));
            }
            return Err(invalid(format!("it is cut short: line {} has no end", self.line)));
        }
        buf.pop();
        Ok(Some(buf))
    }
}

fn invalid(message: impl Into<String>) -> ArchiveError {
    ArchiveError::Invalid(message.into())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> Header {
        Header { archive: KIND.into(), format: FORMAT, schema: 15, coordinator: "0.1.0".into(), exported_at: 1.5, sweep_id: 3, name: "s".into() }
    }

    fn archive() -> Vec<u8> {
        let mut w = Writer::new(Vec::new(), &header()).unwrap();
        w.block(&Block {
            table: "episodes".into(),
            columns: vec!["trial_id".into(), "reward".into(), "policy".into()],
            rows: vec![vec![Value::from(7), Value::from(0.1 + 0.2), blob(&[0, 1, 255])], vec![Value::from(7), Value::from(-1e-300), Value::Null]],
        })
        .unwrap();
        w.finish().unwrap().0
    }

    fn read_all(bytes: &[u8]) -> Result<Vec<Block>, ArchiveError> {
        let (mut r, _) = Reader::new(bytes)?;
        let mut blocks = Vec::new();
        while let Some(b) = r.next_block()? {
            blocks.push(b);
        }
        Ok(blocks)
    }

    fn message(e: ArchiveError) -> String {
        e.to_string()
    }

    #[test]
    fn an_archive_reads_back_bit_for_bit() {
        let blocks = read_all(&archive()).unwrap();
        assert_eq!(blocks.len(), 1);
        let rows = &blocks[0].rows;
        assert_eq!(rows[0][1].as_f64().unwrap().to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(rows[1][1].as_f64().unwrap().to_bits(), (-1e-300f64).to_bits());
        assert_eq!(blob_bytes(&rows[0][2]).unwrap().unwrap(), vec![0, 1, 255]);
        assert!(blob_bytes(&rows[1][2]).is_none());
    }

    #[test]
    fn an_archive_cut_short_anywhere_is_refused() {
        let bytes = archive();
        for cut in [1, 10, bytes.len() / 2, bytes.len() - 9, bytes.len() - 1] {
            let e = read_all(&bytes[..cut]).map(|_| ()).expect_err(&format!("cut at {cut} of {}", bytes.len()));
            assert!(matches!(e, ArchiveError::Invalid(_)), "cut at {cut}: {e}");
        }
    }

    #[test]
    fn an_edited_row_fails_the_checksum() {
        let mut text = Vec::new();
        GzDecoder::new(&archive()[..]).read_to_end(&mut text).unwrap();
        let edited = String::from_utf8(text).unwrap().replacen("[7,", "[8,", 1);
        let mut enc = GzEncoder::new(Vec::new(), flate2::Compression::fast());
        enc.write_all(edited.as_bytes()).unwrap();
        let e = message(read_all(&enc.finish().unwrap()).unwrap_err());
        assert!(e.contains("changed after it was written"), "{e}");
    }

    #[test]
    fn a_newer_format_and_a_foreign_file_are_refused_by_name() {
        let newer = Writer::new(Vec::new(), &Header { format: FORMAT + 1, ..header() }).unwrap().finish().unwrap().0;
        let e = message(read_all(&newer).unwrap_err());
        assert!(e.contains("newer than this coordinator reads"), "{e}");
        let mut enc = GzEncoder::new(Vec::new(), flate2::Compression::fast());
        enc.write_all(b"{\"hello\": 1}\n").unwrap();
        let e = message(read_all(&enc.finish().unwrap()).unwrap_err());
        assert!(e.contains("not a Waddington sweep archive"), "{e}");
        let e = message(read_all(b"plain text, not gzip").unwrap_err());
        assert!(e.contains("not whole gzip"), "{e}");
    }
}
