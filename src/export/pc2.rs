//! Blender's point cache, PC2: vertex animation of a mesh with a fixed vertex order. A 32-byte
//! little-endian header (`POINTCACHE2\0`, version 1, vertex count, start frame, sampling
//! interval in frames, frame count) then, per frame, every vertex as three `f32`. Frames are
//! written as they are computed; the file appears at its path only when complete.

use std::io::Write;
use std::path::{Path, PathBuf};

use glam::Vec3;

use super::{AtomicFile, ExportError};

/// Size of the PC2 header in bytes.
pub const HEADER_BYTES: usize = 32;

/// Writes a PC2 file frame by frame.
pub struct Pc2Writer {
    path: PathBuf,
    file: AtomicFile,
    vertices: usize,
    frames: usize,
    written: usize,
}

impl Pc2Writer {
    /// Starts a cache of `frames` frames of `vertices` points, the first at `start_frame`.
    pub fn create(
        path: &Path,
        vertices: usize,
        frames: usize,
        start_frame: f32,
    ) -> Result<Pc2Writer, ExportError> {
        let io = super::cannot_write(path);
        let (Ok(v), Ok(f)) = (i32::try_from(vertices), i32::try_from(frames)) else {
            return Err(ExportError::BadMesh(
                "too many vertices or frames for PC2".into(),
            ));
        };
        if vertices == 0 || frames == 0 {
            return Err(ExportError::BadMesh(
                "a point cache needs vertices and frames".into(),
            ));
        }
        let mut file = AtomicFile::create(path).map_err(&io)?;
        let mut head = Vec::with_capacity(HEADER_BYTES);
        head.extend_from_slice(b"POINTCACHE2\0");
        head.extend_from_slice(&1i32.to_le_bytes());
        head.extend_from_slice(&v.to_le_bytes());
        head.extend_from_slice(&start_frame.to_le_bytes());
        head.extend_from_slice(&1.0f32.to_le_bytes());
        head.extend_from_slice(&f.to_le_bytes());
        file.write_all(&head).map_err(&io)?;
        Ok(Pc2Writer {
            path: path.to_path_buf(),
            file,
            vertices,
            frames,
            written: 0,
        })
    }

    /// Appends the next frame's vertex positions.
    pub fn push(&mut self, positions: &[Vec3]) -> Result<(), ExportError> {
        if positions.len() != self.vertices {
            return Err(ExportError::BadMesh(format!(
                "frame {}: {} vertices, the cache has {}",
                self.written,
                positions.len(),
                self.vertices
            )));
        }
        if self.written == self.frames {
            return Err(ExportError::BadMesh(format!(
                "more than the {} frames announced",
                self.frames
            )));
        }
        if positions.iter().any(|p| !p.is_finite()) {
            return Err(ExportError::BadMesh(format!(
                "frame {}: non-finite vertex positions",
                self.written
            )));
        }
        let bytes: &[u8] = bytemuck::cast_slice(positions);
        if cfg!(target_endian = "big") {
            let swapped: Vec<u8> = bytes
                .chunks_exact(4)
                .flat_map(|c| [c[3], c[2], c[1], c[0]])
                .collect();
            self.file.write_all(&swapped)
        } else {
            self.file.write_all(bytes)
        }
        .map_err(super::cannot_write(&self.path))?;
        self.written += 1;
        Ok(())
    }

    /// Finishes the file (every announced frame must have been pushed).
    pub fn finish(self) -> Result<(), ExportError> {
        if self.written != self.frames {
            return Err(ExportError::BadMesh(format!(
                "{} of {} frames written",
                self.written, self.frames
            )));
        }
        self.file.commit().map_err(super::cannot_write(&self.path))
    }
}

/// A PC2 file read back: `(start frame, frames of vertex positions)`.
pub fn read(bytes: &[u8]) -> Result<(f32, Vec<Vec<Vec3>>), String> {
    if bytes.len() < HEADER_BYTES || &bytes[..12] != b"POINTCACHE2\0" {
        return Err("not a PC2 file (no POINTCACHE2 header)".into());
    }
    let int = |at: usize| i32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
    let float = |at: usize| f32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
    let (vertices, start, frames) = (int(16), float(20), int(28));
    let (Ok(v), Ok(f)) = (usize::try_from(vertices), usize::try_from(frames)) else {
        return Err(format!(
            "negative counts ({vertices} vertices, {frames} frames)"
        ));
    };
    let want = v
        .checked_mul(f)
        .and_then(|n| n.checked_mul(12))
        .and_then(|n| n.checked_add(HEADER_BYTES));
    if want != Some(bytes.len()) {
        return Err(format!(
            "{} bytes, but the header says {f} frames of {v} vertices",
            bytes.len()
        ));
    }
    let frames = (0..f)
        .map(|i| {
            (0..v)
                .map(|j| {
                    let at = HEADER_BYTES + 12 * (i * v + j);
                    Vec3::new(float(at), float(at + 4), float(at + 8))
                })
                .collect()
        })
        .collect();
    Ok((start, frames))
}
