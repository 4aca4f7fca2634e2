//! Saving a run to a portable file: NumPy's `.npz`, a zip archive (stored, uncompressed) of one
//! `.npy` array per logged series, written by hand.
//!
//! # Format
//!
//! * `<name>.npy` for every array of the run's log (`t`, `q`, `qd`, `q_ref`, ...; see
//!   [`crate::log`]): little-endian `float64` (`'<f8'`), C order, shape `(N,)` or `(N, width)`,
//!   or `(N, a, b)` for an array whose rows have a shape (`RunInfo::array_shapes`: a cooperative
//!   run's wrenches, `(N, arms, 3 or 6)`).
//! * `metadata.npy`: `uint8` bytes of a UTF-8 JSON object `{"format": "adaptarm-run", "version": 1,
//!   "info": ..., "metrics": ..., "certificate": ...}` ([`crate::log::RunInfo`],
//!   [`crate::metrics::Metrics`] or, for a cooperative run, [`crate::metrics::CooperativeMetrics`];
//!   [`crate::passivity::Certificate`]).
//! * `scenario.npy` (when given): `uint8` bytes of the scenario's TOML text.
//!
//! Reading it in Python:
//!
//! ```text
//! import json, numpy as np
//! run = np.load("run.npz")
//! t, q = run["t"], run["q"]                      # (N,), (N, n)
//! meta = json.loads(run["metadata"].tobytes())
//! ```
//!
//! Each `.npy` is format version 1.0: the magic `\x93NUMPY`, version `1 0`, a little-endian
//! `u16` header length, and a Python-literal header dict padded with spaces to a multiple of 64
//! bytes and ended by a newline. Archives written at once ([`save_run`]) have no zip64 records, so
//! each array stays below 4 GiB; a streamed run ([`StreamWriter`], `output.stream = true`) is
//! written with zip64 records where an entry or offset needs them, and [`read_npz`] reads both.
//!
//! # References
//!
//! NumPy Enhancement Proposal 1, "A simple file format for NumPy arrays"
//! (`numpy.lib.format`); PKWARE, *APPNOTE.TXT - .ZIP File Format Specification* 6.3, sections
//! 4.3.7 (local file header), 4.3.12 (central directory), 4.3.16 (end of central directory),
//! 4.4.7 (CRC-32, polynomial 0xEDB88320).

use std::io::Write;
use std::path::Path;

use crate::error::SimError;
use crate::log::Run;

/// The CRC-32 (IEEE 802.3, reflected polynomial `0xEDB88320`) of `data`.
pub fn crc32(data: &[u8]) -> u32 {
    crc32_update(0, data)
}

/// The CRC-32 of `previous || data` from the CRC-32 `crc` of `previous` (0 for none): a CRC
/// computed in pieces.
pub fn crc32_update(crc: u32, data: &[u8]) -> u32 {
    static TABLE: std::sync::OnceLock<[u32; 256]> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let mut t = [0u32; 256];
        for (i, e) in t.iter_mut().enumerate() {
            let mut c = i as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
            }
            *e = c;
        }
        t
    });
    let mut c = crc ^ 0xFFFF_FFFF;
    for &b in data {
        c = table[((c ^ b as u32) & 0xFF) as usize] ^ (c >> 8);
    }
    c ^ 0xFFFF_FFFF
}

/// An `.npy` file (version 1.0) holding `shape` with dtype `descr` and raw little-endian `data`.
fn npy(descr: &str, shape: &[usize], data: &[u8]) -> Vec<u8> {
    let shape_text = match shape {
        [n] => format!("({n},)"),
        dims => format!("({})", dims.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_text}, }}");
    // magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    out
}

/// An `.npy` file of `float64` values.
pub fn npy_f64(shape: &[usize], values: &[f64]) -> Vec<u8> {
    let mut data = Vec::with_capacity(values.len() * 8);
    for v in values {
        data.extend_from_slice(&v.to_le_bytes());
    }
    npy("<f8", shape, &data)
}

/// An `.npy` file of bytes (`uint8`, shape `(len,)`).
pub fn npy_bytes(bytes: &[u8]) -> Vec<u8> {
    npy("|u1", &[bytes.len()], bytes)
}

/// A zip archive (stored entries) of `(name, contents)`.
///
/// # Errors
///
/// [`SimError::BadOption`] for an entry or archive of 4 GiB or more.
pub fn zip_stored(entries: &[(String, Vec<u8>)]) -> Result<Vec<u8>, SimError> {
    let too_big = |what: &str| SimError::BadOption { name: "npz entry".into(), value: what.into(), allowed: "entries and archives below 4 GiB (no zip64)".into() };
    let mut out = Vec::new();
    let mut central = Vec::new();
    // 1980-01-01 00:00, the zip epoch
    let (time, date) = (0u16, 0x21u16);
    for (name, data) in entries {
        let size = u32::try_from(data.len()).map_err(|_| too_big(name))?;
        let offset = u32::try_from(out.len()).map_err(|_| too_big("archive"))?;
        let crc = crc32(data);
        let name_len = name.len() as u16;
        // local file header (APPNOTE 4.3.7)
        out.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
        out.extend_from_slice(&20u16.to_le_bytes());
        out.extend_from_slice(&0u16.to_le_bytes());
        out.extend_from_slice(&0u16.to_le_bytes());
        out.extend_from_slice(&time.to_le_bytes());
        out.extend_from_slice(&date.to_le_bytes());
        out.extend_from_slice(&crc.to_le_bytes());
        out.extend_from_slice(&size.to_le_bytes());
        out.extend_from_slice(&size.to_le_bytes());
        out.extend_from_slice(&name_len.to_le_bytes());
        out.extend_from_slice(&0u16.to_le_bytes());
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(data);
        // central directory entry (APPNOTE 4.3.12)
        central.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        central.extend_from_slice(&20u16.to_le_bytes());
        central.extend_from_slice(&20u16.to_le_bytes());
        central.extend_from_slice(&0u16.to_le_bytes());
        central.extend_from_slice(&0u16.to_le_bytes());
        central.extend_from_slice(&time.to_le_bytes());
        central.extend_from_slice(&date.to_le_bytes());
        central.extend_from_slice(&crc.to_le_bytes());
        central.extend_from_slice(&size.to_le_bytes());
        central.extend_from_slice(&size.to_le_bytes());
        central.extend_from_slice(&name_len.to_le_bytes());
        central.extend_from_slice(&[0u8; 8]); // extra, comment, disk number, internal attributes
        central.extend_from_slice(&0u32.to_le_bytes()); // external attributes
        central.extend_from_slice(&offset.to_le_bytes());
        central.extend_from_slice(name.as_bytes());
    }
    let cd_offset = u32::try_from(out.len()).map_err(|_| too_big("archive"))?;
    let cd_size = central.len() as u32;
    out.extend_from_slice(&central);
    // end of central directory (APPNOTE 4.3.16)
    let count = entries.len() as u16;
    out.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&count.to_le_bytes());
    out.extend_from_slice(&count.to_le_bytes());
    out.extend_from_slice(&cd_size.to_le_bytes());
    out.extend_from_slice(&cd_offset.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    Ok(out)
}

/// The `.npz` bytes of `run` (and of the scenario text, when given).
///
/// # Errors
///
/// As [`zip_stored`].
pub fn run_to_npz(run: &Run, scenario_toml: Option<&str>) -> Result<Vec<u8>, SimError> {
    let mut entries: Vec<(String, Vec<u8>)> = run.log.series.iter().map(|s| (format!("{}.npy", s.name), npy_f64(&series_shape(run, s), &s.data))).collect();
    entries.push(("metadata.npy".into(), npy_bytes(&run_metadata(run))));
    if let Some(text) = scenario_toml {
        entries.push(("scenario.npy".into(), npy_bytes(text.as_bytes())));
    }
    zip_stored(&entries)
}

/// The shape `s` is saved with: `(N,)`, `(N, width)`, or `(N, ...)` with the row shape of
/// `RunInfo::array_shapes` where it has `width` values.
pub fn series_shape(run: &Run, s: &crate::log::Series) -> Vec<usize> {
    match run.info.array_shapes.get(&s.name) {
        Some(row) if !s.scalar && row.iter().product::<usize>() == s.width => std::iter::once(s.rows()).chain(row.iter().copied()).collect(),
        _ => s.shape(),
    }
}

/// The JSON metadata of `run` as bytes: `{"format": "adaptarm-run", "version": 1, "info", "metrics",
/// "certificate"}`.
pub fn run_metadata(run: &Run) -> Vec<u8> {
    serde_json::json!({
        "format": "adaptarm-run",
        "version": 1,
        "info": run.info,
        "metrics": match &run.cooperative_metrics {
            Some(m) => serde_json::json!(m),
            None => serde_json::json!(run.metrics),
        },
        "certificate": run.certificate,
    })
    .to_string()
    .into_bytes()
}

/// Writes `run` to `path` as `.npz` (parent directories are created).
///
/// # Errors
///
/// [`SimError::Io`] when the file cannot be written; as [`zip_stored`].
pub fn save_run(path: &Path, run: &Run, scenario_toml: Option<&str>) -> Result<(), SimError> {
    let bytes = run_to_npz(run, scenario_toml)?;
    let io = |e: std::io::Error| SimError::Io { path: path.display().to_string(), reason: e.to_string() };
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
    }
    let mut f = std::fs::File::create(path).map_err(io)?;
    f.write_all(&bytes).map_err(io)?;
    Ok(())
}

/// One array read back from an `.npz`: name, shape, dtype text and raw data bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct NpyArray {
    /// The entry name without `.npy`.
    pub name: String,
    /// The shape.
    pub shape: Vec<usize>,
    /// The dtype descriptor (`"<f8"`, `"|u1"`).
    pub descr: String,
    /// The raw little-endian data.
    pub data: Vec<u8>,
}

impl NpyArray {
    /// The data as `float64` values (for `'<f8'` arrays).
    pub fn to_f64(&self) -> Vec<f64> {
        self.data.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect()
    }
}

/// Reads the stored (uncompressed) `.npz` files this module writes, walking the local headers.
///
/// # Errors
///
/// [`SimError::BadOption`] for bytes that are not such an archive.
pub fn read_npz(bytes: &[u8]) -> Result<Vec<NpyArray>, SimError> {
    let bad = |why: &str| SimError::BadOption { name: "npz".into(), value: why.into(), allowed: "a stored .npz written by adaptarm".into() };
    let u16_at = |i: usize| -> Result<u16, SimError> { bytes.get(i..i + 2).map(|b| u16::from_le_bytes([b[0], b[1]])).ok_or_else(|| bad("truncated")) };
    let u32_at = |i: usize| -> Result<u32, SimError> { bytes.get(i..i + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]])).ok_or_else(|| bad("truncated")) };
    let mut out = Vec::new();
    let mut i = 0;
    while u32_at(i)? == 0x0403_4b50 {
        if u16_at(i + 8)? != 0 {
            return Err(bad("a compressed entry"));
        }
        let mut size = u32_at(i + 18)? as usize;
        let name_len = u16_at(i + 26)? as usize;
        let extra = u16_at(i + 28)? as usize;
        let name = String::from_utf8_lossy(bytes.get(i + 30..i + 30 + name_len).ok_or_else(|| bad("truncated"))?).to_string();
        if size == 0xFFFF_FFFF {
            // zip64: the sizes are in the extra field (APPNOTE 4.5.3), id 0x0001
            let e = i + 30 + name_len;
            if u16_at(e)? != 0x0001 {
                return Err(bad("a zip64 entry without its extra field"));
            }
            let lo = u32_at(e + 4)? as u64;
            let hi = u32_at(e + 8)? as u64;
            size = usize::try_from(lo | (hi << 32)).map_err(|_| bad("an entry larger than this machine's memory"))?;
        }
        let start = i + 30 + name_len + extra;
        let data = bytes.get(start..start + size).ok_or_else(|| bad("truncated"))?;
        if crc32(data) != u32_at(i + 14)? {
            return Err(bad("a CRC mismatch"));
        }
        if data.get(..6) != Some(b"\x93NUMPY".as_slice()) {
            return Err(bad("an entry that is not .npy"));
        }
        let hlen = u16::from_le_bytes([data[8], data[9]]) as usize;
        let header = String::from_utf8_lossy(&data[10..10 + hlen]).to_string();
        let descr = header.split("'descr': '").nth(1).and_then(|s| s.split('\'').next()).unwrap_or_default().to_string();
        let shape_text = header.split("'shape': (").nth(1).and_then(|s| s.split(')').next()).unwrap_or_default();
        let shape = shape_text.split(',').filter(|s| !s.trim().is_empty()).map(|s| s.trim().parse().unwrap_or(0)).collect();
        out.push(NpyArray { name: name.trim_end_matches(".npy").to_string(), shape, descr, data: data[10 + hlen..].to_vec() });
        i = start + size;
    }
    Ok(out)
}

/// The raw bytes of one `.npy` header for `descr` and `shape` (the data follows it).
fn npy_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    npy(descr, shape, &[])
}

/// A run's log written to an `.npz` while the run goes (`output.stream = true`): each array's
/// rows are appended to a file of their own in a folder beside the target, in chunks, so the
/// memory the log takes stays bounded; [`StreamWriter::finish`] assembles the `.npz` (zip64 where
/// needed) and removes the folder.
#[derive(Debug)]
pub struct StreamWriter {
    path: std::path::PathBuf,
    parts: std::path::PathBuf,
    series: Vec<(String, usize, bool, std::io::BufWriter<std::fs::File>)>,
    rows: u64,
    /// Entries and offsets at or above this many bytes get zip64 records (the format's limit;
    /// lower only to test them).
    zip64_from: u64,
}

impl StreamWriter {
    /// A writer for arrays `(name, width, scalar)` into `path`.
    ///
    /// # Errors
    ///
    /// [`SimError::Io`] when the folder or its files cannot be made.
    pub fn create(path: &Path, layout: &[(String, usize, bool)]) -> Result<Self, SimError> {
        let io = |p: &Path, e: std::io::Error| SimError::Io { path: p.display().to_string(), reason: e.to_string() };
        if let Some(dir) = path.parent() {
            if !dir.as_os_str().is_empty() {
                std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
            }
        }
        let parts = path.with_extension(format!("parts-{}", std::process::id()));
        std::fs::create_dir_all(&parts).map_err(|e| io(&parts, e))?;
        let mut series = Vec::with_capacity(layout.len());
        for (k, (name, width, scalar)) in layout.iter().enumerate() {
            let f = parts.join(format!("{k}.f64"));
            let file = std::fs::File::create(&f).map_err(|e| io(&f, e))?;
            series.push((name.clone(), *width, *scalar, std::io::BufWriter::with_capacity(1 << 16, file)));
        }
        Ok(StreamWriter { path: path.to_path_buf(), parts, series, rows: 0, zip64_from: 0xFFFF_FFFF })
    }

    /// Gives every entry and offset of at least `bytes` zip64 records (the format needs them from
    /// 4 GiB; a lower threshold exercises them in tests).
    pub fn with_zip64_from(mut self, bytes: u64) -> Self {
        self.zip64_from = bytes.min(0xFFFF_FFFF);
        self
    }

    /// The file the run goes to.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Appends every row of `log` (same arrays, same order).
    ///
    /// # Errors
    ///
    /// [`SimError::Io`] when a write fails.
    pub fn append(&mut self, log: &crate::log::RunLog) -> Result<(), SimError> {
        for ((name, _, _, w), s) in self.series.iter_mut().zip(&log.series) {
            let mut buf = [0u8; 8 * 64];
            for chunk in s.data.chunks(64) {
                for (k, v) in chunk.iter().enumerate() {
                    buf[8 * k..8 * k + 8].copy_from_slice(&v.to_le_bytes());
                }
                w.write_all(&buf[..8 * chunk.len()]).map_err(|e| SimError::Io { path: format!("{} ({name})", self.parts.display()), reason: e.to_string() })?;
            }
        }
        self.rows += log.len() as u64;
        Ok(())
    }

    /// Writes the `.npz` at the path: every array with its final shape, then `metadata` (and
    /// `scenario`), and removes the folder of parts.
    ///
    /// # Errors
    ///
    /// [`SimError::Io`] when a file cannot be read or written.
    pub fn finish(self, metadata: &[u8], scenario_toml: Option<&str>) -> Result<(), SimError> {
        let StreamWriter { path, parts, series, rows, zip64_from } = self;
        let io = |p: &Path, e: std::io::Error| SimError::Io { path: p.display().to_string(), reason: e.to_string() };
        let rows = usize::try_from(rows).map_err(|_| SimError::OutOfMemory { bytes: u64::MAX, what: "the row count".into() })?;
        let mut out = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(&path).map_err(|e| io(&path, e))?);
        let mut central: Vec<u8> = Vec::new();
        let mut offset: u64 = 0;
        let mut count: u64 = 0;
        let entry = |out: &mut std::io::BufWriter<std::fs::File>, name: &str, header: &[u8], data_file: Option<&Path>, data: &[u8], central: &mut Vec<u8>, offset: &mut u64| -> Result<(), SimError> {
            // the CRC over the header and the data, in a first pass over the data file
            let mut crc = crc32_update(0, header);
            let mut data_len = data.len() as u64;
            if let Some(f) = data_file {
                let mut r = std::io::BufReader::with_capacity(1 << 20, std::fs::File::open(f).map_err(|e| io(f, e))?);
                let mut buf = vec![0u8; 1 << 20];
                data_len = 0;
                loop {
                    let k = std::io::Read::read(&mut r, &mut buf).map_err(|e| io(f, e))?;
                    if k == 0 {
                        break;
                    }
                    crc = crc32_update(crc, &buf[..k]);
                    data_len += k as u64;
                }
            } else {
                crc = crc32_update(crc, data);
            }
            let size = header.len() as u64 + data_len;
            let big = size >= zip64_from || *offset >= zip64_from;
            let name_len = name.len() as u16;
            let (time, date) = (0u16, 0x21u16);
            let size32 = if big { 0xFFFF_FFFFu32 } else { size as u32 };
            let mut local = Vec::with_capacity(64);
            local.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
            local.extend_from_slice(&(if big { 45u16 } else { 20u16 }).to_le_bytes());
            local.extend_from_slice(&0u16.to_le_bytes());
            local.extend_from_slice(&0u16.to_le_bytes());
            local.extend_from_slice(&time.to_le_bytes());
            local.extend_from_slice(&date.to_le_bytes());
            local.extend_from_slice(&crc.to_le_bytes());
            local.extend_from_slice(&size32.to_le_bytes());
            local.extend_from_slice(&size32.to_le_bytes());
            local.extend_from_slice(&name_len.to_le_bytes());
            local.extend_from_slice(&(if big { 20u16 } else { 0u16 }).to_le_bytes());
            local.extend_from_slice(name.as_bytes());
            if big {
                local.extend_from_slice(&0x0001u16.to_le_bytes());
                local.extend_from_slice(&16u16.to_le_bytes());
                local.extend_from_slice(&size.to_le_bytes());
                local.extend_from_slice(&size.to_le_bytes());
            }
            out.write_all(&local).map_err(|e| io(&path, e))?;
            out.write_all(header).map_err(|e| io(&path, e))?;
            if let Some(f) = data_file {
                let mut r = std::fs::File::open(f).map_err(|e| io(f, e))?;
                std::io::copy(&mut r, out).map_err(|e| io(&path, e))?;
            } else {
                out.write_all(data).map_err(|e| io(&path, e))?;
            }
            // central directory entry, with a zip64 extra field for sizes and offset when needed
            central.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
            central.extend_from_slice(&(if big { 45u16 } else { 20u16 }).to_le_bytes());
            central.extend_from_slice(&(if big { 45u16 } else { 20u16 }).to_le_bytes());
            central.extend_from_slice(&0u16.to_le_bytes());
            central.extend_from_slice(&0u16.to_le_bytes());
            central.extend_from_slice(&time.to_le_bytes());
            central.extend_from_slice(&date.to_le_bytes());
            central.extend_from_slice(&crc.to_le_bytes());
            central.extend_from_slice(&size32.to_le_bytes());
            central.extend_from_slice(&size32.to_le_bytes());
            central.extend_from_slice(&name_len.to_le_bytes());
            central.extend_from_slice(&(if big { 28u16 } else { 0u16 }).to_le_bytes());
            central.extend_from_slice(&[0u8; 6]); // comment length, disk number, internal attributes
            central.extend_from_slice(&0u32.to_le_bytes()); // external attributes
            central.extend_from_slice(&(if big { 0xFFFF_FFFFu32 } else { *offset as u32 }).to_le_bytes());
            central.extend_from_slice(name.as_bytes());
            if big {
                central.extend_from_slice(&0x0001u16.to_le_bytes());
                central.extend_from_slice(&24u16.to_le_bytes());
                central.extend_from_slice(&size.to_le_bytes());
                central.extend_from_slice(&size.to_le_bytes());
                central.extend_from_slice(&offset.to_le_bytes());
            }
            *offset += local.len() as u64 + size;
            Ok(())
        };
        for (k, (name, width, scalar, w)) in series.into_iter().enumerate() {
            let file = w.into_inner().map_err(|e| io(&parts, e.into_error()))?;
            drop(file);
            let shape: Vec<usize> = if scalar { vec![rows] } else { vec![rows, width] };
            entry(&mut out, &format!("{name}.npy"), &npy_header("<f8", &shape), Some(&parts.join(format!("{k}.f64"))), &[], &mut central, &mut offset)?;
            count += 1;
        }
        entry(&mut out, "metadata.npy", &npy_header("|u1", &[metadata.len()]), None, metadata, &mut central, &mut offset)?;
        count += 1;
        if let Some(text) = scenario_toml {
            entry(&mut out, "scenario.npy", &npy_header("|u1", &[text.len()]), None, text.as_bytes(), &mut central, &mut offset)?;
            count += 1;
        }
        let cd_offset = offset;
        let cd_size = central.len() as u64;
        out.write_all(&central).map_err(|e| io(&path, e))?;
        let z64_end = cd_offset >= zip64_from || cd_size >= zip64_from;
        if z64_end {
            // zip64 end of central directory record and locator (APPNOTE 4.3.14, 4.3.15)
            let z64 = cd_offset + cd_size;
            let mut rec = Vec::new();
            rec.extend_from_slice(&0x0606_4b50u32.to_le_bytes());
            rec.extend_from_slice(&44u64.to_le_bytes());
            rec.extend_from_slice(&45u16.to_le_bytes());
            rec.extend_from_slice(&45u16.to_le_bytes());
            rec.extend_from_slice(&0u32.to_le_bytes());
            rec.extend_from_slice(&0u32.to_le_bytes());
            rec.extend_from_slice(&count.to_le_bytes());
            rec.extend_from_slice(&count.to_le_bytes());
            rec.extend_from_slice(&cd_size.to_le_bytes());
            rec.extend_from_slice(&cd_offset.to_le_bytes());
            rec.extend_from_slice(&0x0706_4b50u32.to_le_bytes());
            rec.extend_from_slice(&0u32.to_le_bytes());
            rec.extend_from_slice(&z64.to_le_bytes());
            rec.extend_from_slice(&1u32.to_le_bytes());
            out.write_all(&rec).map_err(|e| io(&path, e))?;
        }
        let mut end = Vec::new();
        end.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
        end.extend_from_slice(&0u16.to_le_bytes());
        end.extend_from_slice(&0u16.to_le_bytes());
        end.extend_from_slice(&(count.min(0xFFFF) as u16).to_le_bytes());
        end.extend_from_slice(&(count.min(0xFFFF) as u16).to_le_bytes());
        end.extend_from_slice(&(if z64_end { 0xFFFF_FFFF } else { cd_size as u32 }).to_le_bytes());
        end.extend_from_slice(&(if z64_end { 0xFFFF_FFFF } else { cd_offset as u32 }).to_le_bytes());
        end.extend_from_slice(&0u16.to_le_bytes());
        out.write_all(&end).map_err(|e| io(&path, e))?;
        out.flush().map_err(|e| io(&path, e))?;
        std::fs::remove_dir_all(&parts).map_err(|e| io(&parts, e))?;
        Ok(())
    }

    /// Removes the folder of parts without writing the `.npz` (a run that could not finish its
    /// file).
    pub fn abandon(self) {
        let _ = std::fs::remove_dir_all(&self.parts);
    }
}
