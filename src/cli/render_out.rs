//! Where `phrit render` writes its frames: the output kind `--out` names, and the sinks that
//! write a PNG, a folder of PNG frames, an animated GIF or an MP4 (through `ffmpeg`), each
//! complete beside its destination before it is moved into place, so a failure leaves no
//! partial output.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};

use anyhow::{Context, Result, bail};
use image::RgbImage;
use phrit::export::{AtomicFile, write_atomic};

/// What `--out` names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum OutKind {
    /// One image.
    Png,
    /// A folder of numbered PNG frames.
    Frames,
    /// An animated GIF.
    Gif,
    /// An MP4 through ffmpeg.
    Mp4,
}

impl OutKind {
    /// The kind's name in the JSON summary.
    pub(super) fn name(self) -> &'static str {
        match self {
            OutKind::Png => "png",
            OutKind::Frames => "frames",
            OutKind::Gif => "gif",
            OutKind::Mp4 => "mp4",
        }
    }
}

/// The output kind from `--out`'s extension; a path ending in `/`, without an extension or
/// naming a folder is a folder of frames.
pub(super) fn out_kind(path: &Path) -> Result<OutKind> {
    let text = path.to_string_lossy();
    if text.ends_with('/') || text.ends_with(std::path::MAIN_SEPARATOR) || path.is_dir() {
        return Ok(OutKind::Frames);
    }
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    Ok(match ext.as_deref() {
        None => OutKind::Frames,
        Some("png") => OutKind::Png,
        Some("gif") => OutKind::Gif,
        Some("mp4") => OutKind::Mp4,
        Some(e) => bail!(
            "{}: unknown output .{e} (use .png, .gif, .mp4, or a folder for PNG frames)",
            path.display()
        ),
    })
}

/// The error when ffmpeg cannot be run, naming what to install.
pub(super) fn check_ffmpeg() -> Result<()> {
    match Command::new("ffmpeg")
        .arg("-version")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
    {
        Ok(s) if s.success() => Ok(()),
        Ok(s) => bail!("`ffmpeg -version` failed ({s}); MP4 output needs a working ffmpeg"),
        Err(e) => bail!(
            "MP4 output needs ffmpeg, which could not be run ({e}): install it (Debian/Ubuntu: \
             `apt install ffmpeg`, macOS: `brew install ffmpeg`) or write a .gif or a folder of \
             PNG frames"
        ),
    }
}

/// A rendered frame made ready for its output, off the writer's thread.
pub(super) enum Prepared {
    /// PNG bytes (an image, or one file of a folder).
    Png(Vec<u8>),
    /// A quantised GIF frame.
    Gif(gif::Frame<'static>),
    /// Raw RGB for ffmpeg.
    Raw(RgbImage),
}

/// `img` encoded as PNG.
pub(super) fn png_bytes(img: &RgbImage) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .context("encoding PNG")?;
    Ok(bytes)
}

/// The folder `path` goes in (`.` for a bare name).
pub(super) fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Where the frames go, each output written completely beside its destination before it is
/// moved into place, so a failure leaves no partial file.
pub(super) enum Sink {
    /// One image, kept until it is written atomically.
    Png {
        out: PathBuf,
        bytes: Option<Vec<u8>>,
    },
    /// Frames written into a hidden folder beside `out`.
    Frames {
        out: PathBuf,
        tmp: tempfile::TempDir,
        count: usize,
    },
    /// A GIF streamed into an atomic file.
    Gif {
        encoder: gif::Encoder<AtomicFile>,
        out: PathBuf,
        fps: f32,
        count: usize,
    },
    /// Raw frames piped into ffmpeg, which writes a hidden file beside `out`.
    Mp4 {
        out: PathBuf,
        tmp: tempfile::TempPath,
        child: Child,
        stdin: Option<ChildStdin>,
        stderr: Option<std::thread::JoinHandle<String>>,
    },
}

impl Sink {
    /// Opens the output `kind` at `out` for `w`×`h` frames at `fps`.
    pub(super) fn open(kind: OutKind, out: &Path, (w, h): (u32, u32), fps: f32) -> Result<Sink> {
        let name = out.display();
        let dir = parent(out);
        let cannot = || format!("{name}: cannot write");
        Ok(match kind {
            OutKind::Png => Sink::Png {
                out: out.to_path_buf(),
                bytes: None,
            },
            OutKind::Frames => {
                if out.exists() && !out.is_dir() {
                    bail!("{name}: exists and is not a folder");
                }
                let tmp = tempfile::Builder::new()
                    .prefix(".phrit-frames-")
                    .tempdir_in(dir)
                    .with_context(cannot)?;
                Sink::Frames {
                    out: out.to_path_buf(),
                    tmp,
                    count: 0,
                }
            }
            OutKind::Gif => {
                let file = AtomicFile::create(out).with_context(cannot)?;
                let mut encoder =
                    gif::Encoder::new(file, w as u16, h as u16, &[]).with_context(cannot)?;
                encoder
                    .set_repeat(gif::Repeat::Infinite)
                    .with_context(cannot)?;
                Sink::Gif {
                    out: out.to_path_buf(),
                    encoder,
                    fps,
                    count: 0,
                }
            }
            OutKind::Mp4 => {
                let tmp = tempfile::Builder::new()
                    .prefix(".phrit-")
                    .suffix(".mp4")
                    .tempfile_in(dir)
                    .with_context(cannot)?
                    .into_temp_path();
                let mut child = Command::new("ffmpeg")
                    .args(["-hide_banner", "-loglevel", "error", "-y"])
                    .args(["-f", "rawvideo", "-pix_fmt", "rgb24"])
                    .args(["-s", &format!("{w}x{h}"), "-r", &fps.to_string()])
                    .args(["-i", "-", "-an", "-pix_fmt", "yuv420p"])
                    .args(["-movflags", "+faststart", "-f", "mp4"])
                    .arg(&*tmp)
                    .stdin(Stdio::piped())
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .context("cannot start ffmpeg")?;
                let stdin = child.stdin.take();
                let stderr = child.stderr.take().map(|mut e| {
                    std::thread::spawn(move || {
                        let mut s = String::new();
                        let _ = e.read_to_string(&mut s);
                        s
                    })
                });
                Sink::Mp4 {
                    out: out.to_path_buf(),
                    tmp,
                    child,
                    stdin,
                    stderr,
                }
            }
        })
    }

    /// Makes a rendered frame ready for this output (run in parallel).
    pub(super) fn prepare(kind: OutKind, img: RgbImage) -> Result<Prepared> {
        Ok(match kind {
            OutKind::Png | OutKind::Frames => Prepared::Png(png_bytes(&img)?),
            OutKind::Gif => Prepared::Gif(gif::Frame::from_rgb_speed(
                img.width() as u16,
                img.height() as u16,
                img.as_raw(),
                10,
            )),
            OutKind::Mp4 => Prepared::Raw(img),
        })
    }

    /// Writes the next frame.
    pub(super) fn push(&mut self, frame: Prepared) -> Result<()> {
        match (self, frame) {
            (Sink::Png { bytes, .. }, Prepared::Png(b)) => *bytes = Some(b),
            (Sink::Frames { tmp, count, .. }, Prepared::Png(b)) => {
                let path = tmp.path().join(frame_name(*count));
                std::fs::write(&path, b)
                    .with_context(|| format!("{}: cannot write", path.display()))?;
                *count += 1;
            }
            (
                Sink::Gif {
                    out,
                    encoder,
                    fps,
                    count,
                },
                Prepared::Gif(mut f),
            ) => {
                // Delays are in hundredths of a second: rounding the frame's end time keeps
                // the clip's length exact (3, 3, 4, … at 30 fps).
                let at = |i: usize| (i as f64 * 100.0 / *fps as f64).round() as i64;
                f.delay = (at(*count + 1) - at(*count)).clamp(2, u16::MAX as i64) as u16;
                encoder
                    .write_frame(&f)
                    .with_context(|| format!("{}: cannot write", out.display()))?;
                *count += 1;
            }
            (
                Sink::Mp4 {
                    child,
                    stdin,
                    stderr,
                    ..
                },
                Prepared::Raw(img),
            ) => {
                let broken = match stdin.as_mut() {
                    Some(s) => s.write_all(img.as_raw()).is_err(),
                    None => true,
                };
                if broken {
                    // ffmpeg stopped reading: its own message says why.
                    *stdin = None;
                    let status = child.wait().context("waiting for ffmpeg")?;
                    let message = stderr
                        .take()
                        .and_then(|h| h.join().ok())
                        .unwrap_or_default();
                    bail!(
                        "ffmpeg stopped reading frames ({status}): {}",
                        message.trim().replace('\n', "; ")
                    );
                }
            }
            _ => bail!("internal: a frame prepared for another output"),
        }
        Ok(())
    }

    /// Moves the finished output into place.
    pub(super) fn finish(self) -> Result<()> {
        match self {
            Sink::Png { out, bytes } => {
                let bytes = bytes.context("no frame was rendered")?;
                write_atomic(&out, &bytes)
                    .with_context(|| format!("{}: cannot write", out.display()))?;
            }
            Sink::Frames { out, tmp, count } => move_frames(&out, tmp, count)?,
            Sink::Gif { out, encoder, .. } => {
                let cannot = || format!("{}: cannot write", out.display());
                let file = encoder.into_inner().with_context(cannot)?;
                file.commit().with_context(cannot)?;
            }
            Sink::Mp4 {
                out,
                tmp,
                child,
                stdin,
                stderr,
            } => {
                drop(stdin);
                ffmpeg_result(child, stderr)?;
                let cannot = || format!("{}: cannot write", out.display());
                let bytes = std::fs::read(&tmp).with_context(cannot)?;
                write_atomic(&out, &bytes).with_context(cannot)?;
                drop(tmp);
            }
        }
        Ok(())
    }

    /// Stops an unfinished output: the temporary files go, and ffmpeg is stopped.
    pub(super) fn abandon(self) {
        if let Sink::Mp4 {
            mut child, stdin, ..
        } = self
        {
            drop(stdin);
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Waits for ffmpeg; an error carries what it printed.
fn ffmpeg_result(mut child: Child, stderr: Option<std::thread::JoinHandle<String>>) -> Result<()> {
    let status = child.wait().context("waiting for ffmpeg")?;
    let message = stderr.and_then(|h| h.join().ok()).unwrap_or_default();
    if !status.success() {
        let message = message.trim().replace('\n', "; ");
        bail!("ffmpeg failed ({status}): {message}");
    }
    Ok(())
}

/// The name of frame `i` in a frames folder.
pub(super) fn frame_name(i: usize) -> String {
    format!("frame_{i:05}.png")
}

/// Puts a finished frames folder in place: renamed to `out`, or, when `out` is a folder
/// already, its frames moved in and any older `frame_NNNNN.png` past the clip's end removed.
fn move_frames(out: &Path, tmp: tempfile::TempDir, count: usize) -> Result<()> {
    let cannot = || format!("{}: cannot write", out.display());
    if !out.exists() {
        let staged = tmp.keep();
        return std::fs::rename(&staged, out)
            .inspect_err(|_| {
                let _ = std::fs::remove_dir_all(&staged);
            })
            .with_context(cannot);
    }
    for i in 0..count {
        std::fs::rename(tmp.path().join(frame_name(i)), out.join(frame_name(i)))
            .with_context(cannot)?;
    }
    for e in std::fs::read_dir(out).with_context(cannot)?.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        let index = name
            .strip_prefix("frame_")
            .and_then(|r| r.strip_suffix(".png"))
            .filter(|d| d.len() >= 5 && d.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|d| d.parse::<usize>().ok());
        if index.is_some_and(|i| i >= count) {
            std::fs::remove_file(e.path()).with_context(cannot)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_parse() {
        assert_eq!(out_kind(Path::new("a.PNG")).unwrap(), OutKind::Png);
        assert_eq!(out_kind(Path::new("clip.gif")).unwrap(), OutKind::Gif);
        assert_eq!(out_kind(Path::new("clip.mp4")).unwrap(), OutKind::Mp4);
        assert_eq!(out_kind(Path::new("frames/")).unwrap(), OutKind::Frames);
        assert_eq!(out_kind(Path::new("frames")).unwrap(), OutKind::Frames);
        assert!(out_kind(Path::new("clip.avi")).is_err());
    }

    #[test]
    fn stale_frames_are_removed_and_others_kept() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("frames");
        std::fs::create_dir(&out).unwrap();
        for name in [
            "frame_00000.png",
            "frame_00007.png",
            "notes.txt",
            "frame_x.png",
        ] {
            std::fs::write(out.join(name), b"old").unwrap();
        }
        let tmp = tempfile::tempdir_in(dir.path()).unwrap();
        for i in 0..3 {
            std::fs::write(tmp.path().join(frame_name(i)), b"new").unwrap();
        }
        move_frames(&out, tmp, 3).unwrap();
        let mut names: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(
            names,
            [
                "frame_00000.png",
                "frame_00001.png",
                "frame_00002.png",
                "frame_x.png",
                "notes.txt"
            ]
        );
        assert_eq!(std::fs::read(out.join("frame_00000.png")).unwrap(), b"new");
    }
}
