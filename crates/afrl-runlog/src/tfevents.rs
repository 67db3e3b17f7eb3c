//! TensorBoard event files (TFRecord of `tensorflow.Event` protobufs), scalars only.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// CRC-32C (Castagnoli), reflected polynomial 0x82F63B78.
pub fn crc32c(data: &[u8]) -> u32 {
    static TABLE: std::sync::OnceLock<[u32; 256]> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let mut t = [0u32; 256];
        for (i, e) in t.iter_mut().enumerate() {
            let mut c = i as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 { (c >> 1) ^ 0x82F6_3B78 } else { c >> 1 };
            }
            *e = c;
        }
        t
    });
    let mut crc = !0u32;
    for &b in data {
        crc = table[((crc ^ b as u32) & 0xff) as usize] ^ (crc >> 8);
    }
    !crc
}

/// TFRecord's masked CRC, so that a CRC of data containing CRCs stays well distributed.
pub fn masked_crc(data: &[u8]) -> u32 {
    let c = crc32c(data);
    (c.rotate_right(15)).wrapping_add(0xa282_ead8)
}

fn varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn key(field: u32, wire: u32, out: &mut Vec<u8>) {
    varint(((field << 3) | wire) as u64, out);
}

fn bytes_field(field: u32, data: &[u8], out: &mut Vec<u8>) {
    key(field, 2, out);
    varint(data.len() as u64, out);
    out.extend_from_slice(data);
}

/// Event { wall_time = 1 (double), step = 2 (int64), file_version = 3 | summary = 5 }.
fn event(wall_time: f64, step: i64, body: EventBody) -> Vec<u8> {
    let mut e = Vec::new();
    key(1, 1, &mut e);
    e.extend_from_slice(&wall_time.to_le_bytes());
    key(2, 0, &mut e);
    varint(step as u64, &mut e);
    match body {
        EventBody::FileVersion(v) => bytes_field(3, v.as_bytes(), &mut e),
        EventBody::Scalars(vals) => {
            // Summary { repeated Value value = 1 }, Value { tag = 1, simple_value = 2 (float) }.
            let mut s = Vec::new();
            for (tag, v) in vals {
                let mut val = Vec::new();
                bytes_field(1, tag.as_bytes(), &mut val);
                key(2, 5, &mut val);
                val.extend_from_slice(&(*v as f32).to_le_bytes());
                bytes_field(1, &val, &mut s);
            }
            bytes_field(5, &s, &mut e);
        }
    }
    e
}

enum EventBody<'a> {
    FileVersion(&'a str),
    Scalars(&'a [(String, f64)]),
}

pub struct EventWriter {
    out: BufWriter<File>,
    pub path: PathBuf,
}

fn now() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

impl EventWriter {
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        let host = std::fs::read_to_string("/etc/hostname").map(|h| h.trim().to_string()).unwrap_or_else(|_| "localhost".into());
        let t = now();
        let path = dir.join(format!("events.out.tfevents.{}.{}.{}", t as u64, host, std::process::id()));
        let mut w = Self { out: BufWriter::new(File::create(&path)?), path };
        w.record(&event(t, 0, EventBody::FileVersion("brain.Event:2")))?;
        Ok(w)
    }

    fn record(&mut self, data: &[u8]) -> std::io::Result<()> {
        let len = (data.len() as u64).to_le_bytes();
        self.out.write_all(&len)?;
        self.out.write_all(&masked_crc(&len).to_le_bytes())?;
        self.out.write_all(data)?;
        self.out.write_all(&masked_crc(data).to_le_bytes())
    }

    pub fn write_scalars(&mut self, step: i64, scalars: &[(String, f64)]) -> std::io::Result<()> {
        let finite: Vec<(String, f64)> = scalars.iter().filter(|(_, v)| v.is_finite()).cloned().collect();
        self.record(&event(now(), step, EventBody::Scalars(&finite)))
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// Reads the records of an event file back, checking both CRCs of each (for tests and tools).
pub fn read_records(bytes: &[u8]) -> Result<Vec<Vec<u8>>, String> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes.len() - i < 12 {
            return Err(format!("truncated record header at byte {i}"));
        }
        let len_bytes = &bytes[i..i + 8];
        let len = u64::from_le_bytes(len_bytes.try_into().unwrap()) as usize;
        let crc = u32::from_le_bytes(bytes[i + 8..i + 12].try_into().unwrap());
        if crc != masked_crc(len_bytes) {
            return Err(format!("bad length CRC at byte {i}"));
        }
        let start = i + 12;
        if bytes.len() < start + len + 4 {
            return Err(format!("truncated record at byte {i}"));
        }
        let data = &bytes[start..start + len];
        let dcrc = u32::from_le_bytes(bytes[start + len..start + len + 4].try_into().unwrap());
        if dcrc != masked_crc(data) {
            return Err(format!("bad data CRC at byte {i}"));
        }
        out.push(data.to_vec());
        i = start + len + 4;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_check_value() {
        // The standard check value of CRC-32C.
        assert_eq!(crc32c(b"123456789"), 0xE306_9283);
        assert_eq!(crc32c(b""), 0);
    }

    #[test]
    fn event_file_records_verify_and_hold_the_scalars() {
        let dir = std::env::temp_dir().join(format!("afrl-tfevents-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut w = EventWriter::create(&dir).unwrap();
        w.write_scalars(7, &[("loss/value".into(), 0.5), ("bad".into(), f64::NAN)]).unwrap();
        w.flush().unwrap();
        let recs = read_records(&std::fs::read(&w.path).unwrap()).unwrap();
        assert_eq!(recs.len(), 2);
        assert!(recs[0].windows(13).any(|s| s == b"brain.Event:2"));
        let r = &recs[1];
        assert!(r.windows(10).any(|s| s == b"loss/value"));
        assert!(r.windows(4).any(|s| s == 0.5f32.to_le_bytes()));
        assert!(!r.windows(3).any(|s| s == b"bad"), "non-finite scalars are skipped");
        // step = 7 encoded right after the wall time (key 0x10).
        assert_eq!(&r[9..11], &[0x10, 7]);
        let mut corrupt = std::fs::read(&w.path).unwrap();
        let n = corrupt.len();
        corrupt[n - 6] ^= 1;
        assert!(read_records(&corrupt).is_err());
    }
}
