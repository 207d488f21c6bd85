//! NumPy `.npz` archives (`np.savez`, stored, and `np.savez_compressed`, deflated): a zip of
//! `.npy` members, read with a bound on the decompressed size.

use std::io::Read;

use super::npy::{self, NdArray, Npy};

/// The arrays of an archive, by name (without `.npy`), in archive order.
#[derive(Debug, Default)]
pub struct Npz {
    /// `(name, array)` pairs.
    pub arrays: Vec<(String, NdArray)>,
}

impl Npz {
    /// The array called `name`.
    pub fn get(&self, name: &str) -> Option<&NdArray> {
        self.arrays.iter().find(|(n, _)| n == name).map(|(_, a)| a)
    }

    /// The member names.
    pub fn names(&self) -> Vec<&str> {
        self.arrays.iter().map(|(n, _)| n.as_str()).collect()
    }
}

/// True when `bytes` start like a zip archive.
pub fn is_zip(bytes: &[u8]) -> bool {
    bytes.starts_with(b"PK\x03\x04") || bytes.starts_with(b"PK\x05\x06")
}

/// The member names of a zip archive (without reading their contents), or `None` when it is
/// not one.
pub fn member_names(bytes: &[u8]) -> Option<Vec<String>> {
    let zip = zip::ZipArchive::new(std::io::Cursor::new(bytes)).ok()?;
    zip.file_names()
        .map(|n| n.ok().map(|n| n.trim_end_matches(".npy").to_string()))
        .collect()
}

/// Reads every numeric array of an archive; `limit` bounds the decompressed bytes in all.
/// Object arrays (pickles) are skipped.
pub fn parse(bytes: &[u8], limit: u64) -> Result<Npz, String> {
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| format!("not a valid .npz (zip) archive: {e}"))?;
    if zip.len() > 1024 {
        return Err(format!(
            "the archive has {} members; at most 1024 are read",
            zip.len()
        ));
    }
    let mut out = Npz::default();
    let mut left = limit;
    for i in 0..zip.len() {
        let mut f = zip
            .by_index(i)
            .map_err(|e| format!("cannot read archive member {i}: {e}"))?;
        if f.is_dir() {
            continue;
        }
        let name = f
            .name()
            .map_err(|e| format!("archive member {i} has an unreadable name: {e}"))?
            .trim_end_matches(".npy")
            .to_string();
        if f.size() > left {
            return Err(format!(
                "member {name:?} is too large ({} bytes uncompressed)",
                f.size()
            ));
        }
        let mut buf = Vec::new();
        // `take` bounds what a lying size field could make us inflate.
        (&mut f)
            .take(left + 1)
            .read_to_end(&mut buf)
            .map_err(|e| format!("cannot read member {name:?}: {e}"))?;
        if buf.len() as u64 > left {
            return Err(format!("member {name:?} decompresses past the size limit"));
        }
        left -= buf.len() as u64;
        match npy::parse(&buf).map_err(|e| format!("member {name:?}: {e}"))? {
            Npy::Array(a) => out.arrays.push((name, a)),
            Npy::Object(_) => {}
        }
    }
    Ok(out)
}

/// Builds a stored (uncompressed) `.npz` of `f32` arrays, as `np.savez` does.
pub fn write_f32(arrays: &[(&str, Vec<usize>, Vec<f32>)]) -> Result<Vec<u8>, String> {
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .large_file(false);
    for (name, shape, data) in arrays {
        w.start_file(format!("{name}.npy"), opts)
            .map_err(|e| e.to_string())?;
        std::io::Write::write_all(&mut w, &npy::write_f32(shape, data))
            .map_err(|e| e.to_string())?;
    }
    Ok(w.finish().map_err(|e| e.to_string())?.into_inner())
}
