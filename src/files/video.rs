//! Videos read frame by frame through `ffmpeg` (and `ffprobe` for the size and frame rate):
//! upright 8-bit RGB frames, each with its time, ffmpeg's rotation metadata honoured.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};

use image::RgbImage;
use serde_json::Value;

use super::FileError;
use super::image::MAX_IMAGE_SIDE;

/// File extensions read as videos.
pub const VIDEO_EXTENSIONS: [&str; 7] = ["mp4", "mov", "m4v", "avi", "mkv", "webm", "mpg"];

/// True when `path` names a video by its extension.
pub fn is_video(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| VIDEO_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// A video being read: its size and frame rate, and ffmpeg decoding it.
#[derive(Debug)]
pub struct VideoReader {
    /// The file.
    pub path: PathBuf,
    /// Width and height of the (upright) frames.
    pub size: (u32, u32),
    /// Frames per second (the stream's average rate).
    pub fps: f64,
    /// The number of frames the container states, where it does (for progress only).
    pub frame_count: Option<usize>,
    child: Child,
    out: ChildStdout,
    next: usize,
}

fn tool_missing(tool: &str, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(
        e.kind(),
        format!(
            "reading a video needs {tool}, which could not be run ({e}): install ffmpeg \
             (Debian/Ubuntu: `apt install ffmpeg`, macOS: `brew install ffmpeg`)"
        ),
    )
}

/// A rate such as `30000/1001`.
fn rate(v: Option<&Value>) -> Option<f64> {
    let s = v?.as_str()?;
    let (n, d) = s.split_once('/').unwrap_or((s, "1"));
    let (n, d): (f64, f64) = (n.parse().ok()?, d.parse().ok()?);
    (n > 0.0 && d > 0.0).then_some(n / d)
}

impl VideoReader {
    /// Opens a video: `ffprobe` for its first video stream, then `ffmpeg` decoding it.
    pub fn open(path: &Path) -> Result<VideoReader, FileError> {
        let name = path.display().to_string();
        let bad = |p: String| FileError::invalid(&name, p);
        if !path.is_file() {
            let e = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
            return Err(FileError::io(&name, e));
        }
        let probe = Command::new("ffprobe")
            .args(["-v", "error", "-select_streams", "v:0", "-show_entries"])
            .arg("stream=width,height,avg_frame_rate,r_frame_rate,nb_frames:stream_side_data=rotation")
            .args(["-of", "json"])
            .arg(path)
            .output()
            .map_err(|e| FileError::io(&name, tool_missing("ffprobe", e)))?;
        if !probe.status.success() {
            let err = String::from_utf8_lossy(&probe.stderr);
            let first = err.lines().next().unwrap_or("").trim();
            return Err(bad(format!("not a video ffmpeg can read ({first})")));
        }
        let info: Value = serde_json::from_slice(&probe.stdout)
            .map_err(|e| bad(format!("ffprobe's answer is not JSON: {e}")))?;
        let Some(stream) = info["streams"].as_array().and_then(|s| s.first()) else {
            return Err(bad("has no video stream".into()));
        };
        let side = |k: &str| {
            stream[k]
                .as_u64()
                .filter(|&v| v > 0 && v <= u64::from(MAX_IMAGE_SIDE))
                .map(|v| v as u32)
        };
        let (Some(w), Some(h)) = (side("width"), side("height")) else {
            return Err(bad(format!(
                "a video stream of size {}×{} (phrit reads 1 to {MAX_IMAGE_SIDE} px a side)",
                stream["width"], stream["height"]
            )));
        };
        let rotation = stream["side_data_list"]
            .as_array()
            .into_iter()
            .flatten()
            .find_map(|d| d["rotation"].as_f64())
            .unwrap_or(0.0);
        let size = if (rotation.abs() - 90.0).abs() < 1.0 || (rotation.abs() - 270.0).abs() < 1.0 {
            (h, w)
        } else {
            (w, h)
        };
        let fps = rate(stream.get("avg_frame_rate"))
            .or(rate(stream.get("r_frame_rate")))
            .ok_or_else(|| bad("the video stream states no frame rate".into()))?;
        let frame_count = stream["nb_frames"]
            .as_str()
            .and_then(|n| n.parse().ok())
            .filter(|&n: &usize| n > 0);
        let mut child = Command::new("ffmpeg")
            .args(["-v", "error", "-nostdin", "-i"])
            .arg(path)
            .args(["-map", "0:v:0", "-f", "rawvideo", "-pix_fmt", "rgb24", "-"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| FileError::io(&name, tool_missing("ffmpeg", e)))?;
        let Some(out) = child.stdout.take() else {
            return Err(bad("ffmpeg gave no output pipe".into()));
        };
        Ok(VideoReader {
            path: path.to_path_buf(),
            size,
            fps,
            frame_count,
            child,
            out,
            next: 0,
        })
    }

    /// The next frame and its time (seconds, at the average frame rate), or `None` at the end.
    pub fn next_frame(&mut self) -> Result<Option<(RgbImage, f64)>, FileError> {
        let name = self.path.display().to_string();
        let (w, h) = self.size;
        let mut buf = vec![0u8; w as usize * h as usize * 3];
        let mut got = 0;
        while got < buf.len() {
            match self.out.read(&mut buf[got..]) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(FileError::io(&name, e)),
            }
        }
        if got == 0 {
            let status = self.child.wait().map_err(|e| FileError::io(&name, e))?;
            if !status.success() {
                let mut err = String::new();
                if let Some(mut s) = self.child.stderr.take() {
                    let _ = s.read_to_string(&mut err);
                }
                let first = err.lines().next().unwrap_or("").trim().to_string();
                return Err(FileError::invalid(
                    &name,
                    format!("ffmpeg failed at frame {} ({first})", self.next),
                ));
            }
            return Ok(None);
        }
        if got < buf.len() {
            return Err(FileError::invalid(
                &name,
                format!(
                    "frame {} is cut short ({got} of {} bytes)",
                    self.next,
                    buf.len()
                ),
            ));
        }
        let time = self.next as f64 / self.fps;
        self.next += 1;
        let frame = RgbImage::from_raw(w, h, buf)
            .ok_or_else(|| FileError::invalid(&name, "a frame of the wrong size"))?;
        Ok(Some((frame, time)))
    }

    /// Frames read so far.
    pub fn frames_read(&self) -> usize {
        self.next
    }
}

impl Drop for VideoReader {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
