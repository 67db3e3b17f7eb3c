//! Scalars of a training run, written as they come to a JSONL file (one object per iteration)
//! and to a TensorBoard event file, so that `tensorboard --logdir runs/` shows afrl runs beside
//! rsl_rl ones. The event-file writer is the project's own: TFRecord framing with masked CRC-32C
//! around hand-encoded `Event`/`Summary` protobuf messages (scalars only).

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

pub mod tfevents;

/// Appends one JSON object per `log` call, and the same scalars to TensorBoard.
pub struct RunLog {
    jsonl: BufWriter<File>,
    events: tfevents::EventWriter,
    pub jsonl_path: PathBuf,
}

impl RunLog {
    /// Opens `dir/scalars.jsonl` (appending: a resumed run continues the same file) and a new
    /// event file in `dir`.
    pub fn open(dir: &Path) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let jsonl_path = dir.join("scalars.jsonl");
        let jsonl = BufWriter::new(OpenOptions::new().create(true).append(true).open(&jsonl_path)?);
        let events = tfevents::EventWriter::create(dir)?;
        Ok(Self { jsonl, events, jsonl_path })
    }

    /// Logs scalars for one step (iteration). Non-finite values are written as JSON null.
    pub fn log(&mut self, step: u64, scalars: &[(String, f64)]) -> std::io::Result<()> {
        let mut obj = serde_json::Map::new();
        obj.insert("iteration".into(), step.into());
        for (k, v) in scalars {
            obj.insert(k.clone(), serde_json::Number::from_f64(*v).map_or(serde_json::Value::Null, serde_json::Value::Number));
        }
        serde_json::to_writer(&mut self.jsonl, &serde_json::Value::Object(obj))?;
        self.jsonl.write_all(b"\n")?;
        // Whole lines reach the file at once, so `tail -f` and readers never see half a line
        // (a kill can still tear the last one; `read_jsonl` skips it).
        self.jsonl.flush()?;
        self.events.write_scalars(step as i64, scalars)?;
        Ok(())
    }

    /// Flushes both files to the OS (called at every checkpoint and at the end).
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.jsonl.flush()?;
        self.events.flush()
    }
}

/// Reads a scalars JSONL back into (iteration, name → value) rows, skipping a torn last line
/// (a run killed mid-write). A `.gz` file (as results are committed) is decompressed.
pub fn read_jsonl(path: &Path) -> std::io::Result<Vec<serde_json::Map<String, serde_json::Value>>> {
    let text = if path.extension().is_some_and(|e| e == "gz") {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut flate2::read::GzDecoder::new(std::fs::File::open(path)?), &mut s)?;
        s
    } else {
        std::fs::read_to_string(path)?
    };
    Ok(text
        .lines()
        .filter_map(|l| match serde_json::from_str::<serde_json::Value>(l) {
            Ok(serde_json::Value::Object(m)) => Some(m),
            _ => None,
        })
        .collect())
}
