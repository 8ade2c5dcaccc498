//! The JSONL recording (SPEC §17): one JSON object per line, buffered. serde_json's float
//! formatting is exact and deterministic, so the same run writes the same bytes.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use serde::Serialize;
use wheelchair_schemas::{EventRecord, SummaryRecord, TickRecord};

use super::Recorder;

/// Writes recording lines to any byte sink.
#[derive(Debug)]
pub struct JsonlWriter<W: Write> {
    out: BufWriter<W>,
}

impl JsonlWriter<File> {
    /// Creates (or truncates) the file, and the folders above it if they are missing.
    pub fn create(path: &Path) -> io::Result<Self> {
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)?;
        }
        Ok(Self::new(File::create(path)?))
    }

    /// Flushes the buffer and asks the disk to keep what was written (`fsync` of the data).
    pub fn sync(&mut self) -> io::Result<()> {
        self.out.flush()?;
        self.out.get_ref().sync_data()
    }
}

impl<W: Write> JsonlWriter<W> {
    pub fn new(out: W) -> Self {
        Self {
            out: BufWriter::with_capacity(1 << 16, out),
        }
    }

    /// Writes one line: `value` as JSON and a newline (into the buffer).
    pub fn line(&mut self, value: &impl Serialize) -> io::Result<()> {
        serde_json::to_writer(&mut self.out, value).map_err(io::Error::other)?;
        self.out.write_all(b"\n")
    }

    /// Hands the buffered lines to the sink.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// Flushes and returns the sink.
    pub fn finish(self) -> io::Result<W> {
        self.out.into_inner().map_err(|e| e.into_error())
    }
}

impl<W: Write> Recorder for JsonlWriter<W> {
    fn tick(&mut self, record: &TickRecord) -> io::Result<()> {
        self.line(record)
    }

    fn event(&mut self, record: &EventRecord) -> io::Result<()> {
        self.line(record)
    }

    fn summary(&mut self, record: &SummaryRecord) -> io::Result<()> {
        self.line(record)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wheelchair_schemas::{EventKind, RecordLine};

    #[test]
    fn one_object_per_line() {
        let mut w = JsonlWriter::new(Vec::new());
        for t in [0.0, 0.5] {
            w.event(&EventRecord {
                t,
                kind: EventKind::End {
                    reason: "duration".into(),
                },
            })
            .expect("write");
        }
        let bytes = w.finish().expect("flush");
        let text = String::from_utf8(bytes).expect("utf-8");
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[1], r#"{"t":0.5,"event":"end","reason":"duration"}"#);
        for line in lines {
            let _: RecordLine = serde_json::from_str(line).expect("each line parses");
        }
    }
}
