//! `phrit render`: a pose or a whole clip drawn as the studio's viewport shows it, offscreen
//! ([`phrit::render::viewport`]), to a PNG, a folder of PNG frames, an animated GIF, or an MP4
//! through `ffmpeg`. A clip is cleaned up as `phrit sequence clean` does, posed with one shape
//! code, and seen by one camera framed on the whole clip.

use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use glam::Vec3;
use image::RgbImage;
use phrit::engine::{Engine, LoadedModel};
use phrit::model::uv::{UvView, transfer_uvs};
use phrit::motion::{self, Smoothing};
use phrit::render::viewport::{self, Look, Shot, StandardView, Surface};
use phrit::skeleton::Skeleton;
use phrit::studio::OrbitCamera;
use phrit::template::{PartWeights, RenderMesh};
use phrit::{Hand, Template, lbs};
use rayon::prelude::*;
use serde_json::json;

use super::common::{
    ShapeChoice, model_dir, preset_skeleton, read_recording, read_skeleton, shape_code,
};
use super::{KeypointArgs, SmoothArgs};

/// The options of `phrit render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Input keypoints: a pose file, or any format `phrit formats` lists (one frame: the first,
    /// or --frame N).
    #[arg(
        long,
        value_name = "FILE",
        required_unless_present_any = ["preset", "sequence"],
        conflicts_with_all = ["preset", "sequence"]
    )]
    keypoints: Option<PathBuf>,
    /// A named preset pose on the template's skeleton instead (see `phrit presets`).
    #[arg(long, value_name = "NAME", conflicts_with = "sequence")]
    preset: Option<String>,
    /// A keypoint sequence (any format phrit reads): every frame is rendered, after the
    /// clean-up of `phrit sequence clean` (see docs/motion.md).
    #[arg(long, value_name = "SEQ")]
    sequence: Option<PathBuf>,
    /// Output: an image (.png), a folder of frame_00000.png, frame_00001.png, … (a path ending
    /// in `/`, without an extension, or an existing folder), an animated .gif, or an .mp4
    /// (needs ffmpeg).
    #[arg(long, value_name = "OUT")]
    out: PathBuf,
    /// Image size in pixels (16 to 8192 each; even for .mp4).
    #[arg(long, value_name = "WxH", default_value = "640x480", value_parser = parse_size)]
    size: (u32, u32),
    /// The camera: the studio's standard views (three-quarter is its start-up view); one
    /// camera for the whole clip, framed on all its frames.
    #[arg(long, default_value = "three-quarter", value_parser = ["back", "palm", "side", "three-quarter"])]
    view: String,
    /// A fixed camera instead of --view and the framing: a JSON file with `target`, `yaw`,
    /// `pitch`, `distance` and `fov_y` (as `--json` prints it), or the studio's session
    /// autosave (`~/.local/state/phrit/studio-session.json`), to render what the studio showed.
    #[arg(long, value_name = "FILE", conflicts_with = "view")]
    camera: Option<PathBuf>,
    /// The colouring, as the studio's render modes: lit skin (or --texture), the 16 part
    /// colours, or normals.
    #[arg(long, default_value = "shaded", value_parser = ["shaded", "parts", "normals"])]
    mode: String,
    /// A base-colour texture (PNG or JPEG) through the template's UVs instead of the skin
    /// colour (--mode shaded).
    #[arg(long, value_name = "PNG")]
    texture: Option<PathBuf>,
    /// Leave out the studio's ground grid.
    #[arg(long)]
    no_grid: bool,
    /// The hand: picks one from a two-hand file (a two-hand sequence otherwise shows both), or
    /// the side for files that do not say.
    #[arg(long, value_name = "left|right")]
    hand: Option<Hand>,
    /// Use the LBS baseline instead of the PHRIT model.
    #[arg(long)]
    lbs: bool,
    /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
    #[arg(long, value_name = "MODEL_DIR", conflicts_with = "lbs")]
    model: Option<PathBuf>,
    /// The shape code of training identity N for every frame (default: the mean code).
    #[arg(long, value_name = "N", conflicts_with = "lbs")]
    identity: Option<usize>,
    /// A shape code from a JSON array of floats, for every frame.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["identity", "lbs"])]
    shape_code: Option<PathBuf>,
    /// Marching-cubes resolution of the canonical mesh (extracted once, then cached).
    #[arg(long, default_value_t = phrit::engine::DEFAULT_RESOLUTION, value_name = "R")]
    resolution: usize,
    /// Deform the template mesh itself instead of RefNet's surface (faster, coarser).
    #[arg(long, conflicts_with_all = ["lbs", "resolution"])]
    template_resolution: bool,
    /// How a --sequence is cleaned up (the same flags as `phrit sequence clean`).
    #[command(flatten)]
    smooth: SmoothArgs,
    /// Frames per second of a .gif or .mp4 (default: the clip's; also the clip's rate when its
    /// file gives none).
    #[arg(long, value_name = "N")]
    fps: Option<f32>,
    /// Print a JSON summary (output, frames, fps, size, the camera, seconds).
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    input: KeypointArgs,
}

/// Parses `WxH` for `--size`: each side a whole number from 16 to 8192.
fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?}: expected WIDTHxHEIGHT, e.g. 640x480"))?;
    let side = |v: &str| match v.trim().parse::<u32>() {
        Ok(n) if (16..=8192).contains(&n) => Ok(n),
        _ => Err(format!(
            "{s:?}: each side must be a whole number from 16 to 8192"
        )),
    };
    Ok((side(w)?, side(h)?))
}

/// What `--out` names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum OutKind {
    Png,
    Frames,
    Gif,
    Mp4,
}

impl OutKind {
    fn name(self) -> &'static str {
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
fn out_kind(path: &Path) -> Result<OutKind> {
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
fn check_ffmpeg() -> Result<()> {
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

/// Reads `--camera`: a camera object, or one under `camera` or `session.camera` (the studio's
/// autosave).
fn read_camera(path: &Path) -> Result<OrbitCamera> {
    let name = path.display();
    let text = std::fs::read_to_string(path).with_context(|| format!("{name}: cannot read"))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{name}: not JSON"))?;
    let found = [&v, &v["camera"], &v["session"]["camera"]]
        .into_iter()
        .find(|c| c.get("yaw").is_some());
    let cam: OrbitCamera = match found {
        Some(c) => serde_json::from_value(c.clone()).with_context(|| format!("{name}: camera"))?,
        None => bail!(
            "{name}: no camera (expected target, yaw, pitch, distance and fov_y, at the top or \
             under \"camera\" or \"session.camera\")"
        ),
    };
    let ok = cam.target.is_finite()
        && [cam.yaw, cam.pitch, cam.distance, cam.fov_y]
            .iter()
            .all(|x| x.is_finite())
        && cam.distance > 0.0
        && cam.fov_y > 0.0
        && cam.fov_y < std::f32::consts::PI;
    if !ok {
        bail!("{name}: the camera needs finite values, a distance above 0 and fov_y in (0, π)");
    }
    Ok(cam)
}

/// A clip to render: per frame, the hands' skeletons (one or two), its rate where known, and
/// what it was read from.
struct Clip {
    frames: Vec<Vec<Skeleton>>,
    fps: Option<f32>,
    source: String,
}

/// The clip's frame rate: the file's fps, else from its timestamps.
fn clip_fps(rec: &phrit::formats::Recording) -> Option<f32> {
    if let Some(f) = rec.fps.filter(|f| f.is_finite() && *f > 0.0) {
        return Some(f);
    }
    let t = rec.times.as_ref()?;
    let span = t.last()? - t.first()?;
    (t.len() > 1 && span > 0.0).then(|| (t.len() - 1) as f32 / span)
}

/// Reads a sequence as `phrit sequence` does, cleans it up as `phrit sequence clean` does
/// (outliers refilled, one skeleton per clip, `smooth`), and makes each frame's skeletons.
/// `fps` stands in for the rate of a file that gives neither fps nor timestamps.
fn load_sequence(
    path: &Path,
    hand: Option<Hand>,
    input: &KeypointArgs,
    smooth: &SmoothArgs,
    fps: Option<f32>,
) -> Result<Clip> {
    let name = path.display();
    if input.frame.is_some() {
        bail!("--frame picks one frame of --keypoints; --sequence renders every frame");
    }
    let mut rec = read_recording(path, &input.options(hand))?;
    if rec.hands.is_empty() || rec.frame_count() == 0 {
        bail!("{name}: the file holds no frames");
    }
    if rec.fps.is_none() && rec.times.is_none() {
        rec.fps = fps;
    }
    let mut opts = smooth.options();
    if rec.frame_count() == 1 {
        // One frame has nothing to smooth (and often no frame rate).
        opts.smoothing = Smoothing::None;
    }
    if opts.smoothing != Smoothing::None && rec.fps.is_none() && rec.times.is_none() {
        bail!(
            "{name}: the file gives neither fps nor timestamps, which smoothing needs: give \
             --fps N (the clip's rate) or --smooth none"
        );
    }
    let (rec, _) = motion::clean(&rec, &opts).with_context(|| format!("{name}"))?;
    let frames = (0..rec.frame_count())
        .map(|i| {
            rec.hands
                .iter()
                .map(|t| Skeleton::new(t.frames[i], t.hand))
                .collect::<Result<Vec<_>, _>>()
                .with_context(|| format!("{name}, frame {i}"))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Clip {
        frames,
        fps: clip_fps(&rec),
        source: name.to_string(),
    })
}

/// Turns skeletons into render meshes: LBS on the template, or the PHRIT engine with one
/// shape code for every frame. The part weights per render vertex are the same for every
/// frame (and both sides).
struct Poser {
    template: Template,
    model: Option<(Engine, UvView, Vec<f32>)>,
    weights: Vec<PartWeights>,
}

impl Poser {
    fn new(args: &RenderArgs) -> Result<Poser> {
        let template = Template::bundled()?;
        if args.lbs {
            let weights = template
                .render_to_geometry
                .iter()
                .map(|&g| template.weights[g as usize])
                .collect();
            return Ok(Poser {
                template,
                model: None,
                weights,
            });
        }
        let model = LoadedModel::open(model_dir(args.model.as_deref()))?;
        let gamma = shape_code(
            &model,
            ShapeChoice {
                identity: args.identity,
                file: args.shape_code.clone(),
                code: None,
            },
        )?;
        let canonical = if args.template_resolution {
            phrit::model::infer::Canonical::template(&template)
        } else {
            model.canonical(&template, args.resolution)?
        };
        let view = transfer_uvs(&template, &canonical.mesh);
        let weights = view
            .source
            .iter()
            .map(|&g| canonical.weights[g as usize])
            .collect();
        let engine = Engine::new(model.weights.clone(), &template.rest, canonical)?;
        Ok(Poser {
            template,
            model: Some((engine, view, gamma)),
            weights,
        })
    }

    /// The world-space render mesh of one hand.
    fn pose(&self, skel: &Skeleton) -> Result<RenderMesh> {
        let Some((engine, view, gamma)) = &self.model else {
            return Ok(lbs::pose(&self.template, skel));
        };
        let posed = engine.pose(skel, gamma)?;
        if posed.positions.iter().any(|p| !p.is_finite()) {
            bail!("the model produced non-finite vertices for this pose");
        }
        Ok(phrit::studio::poser::render_view(
            view,
            &posed.positions,
            &posed.normals,
            skel.hand(),
        ))
    }
}

/// The box around every frame's hands, from the template posed by LBS (close to the model's
/// surface, and cheap), so one camera frames the whole clip.
fn clip_bounds(t: &Template, clip: &Clip) -> (Vec3, Vec3) {
    clip.frames
        .par_iter()
        .flat_map_iter(|f| f.iter())
        .map(|s| {
            let m = lbs::pose(t, s);
            m.positions
                .iter()
                .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
                    (lo.min(p), hi.max(p))
                })
        })
        .reduce(
            || (Vec3::INFINITY, Vec3::NEG_INFINITY),
            |a, b| (a.0.min(b.0), a.1.max(b.1)),
        )
}

/// The first hand's dorsal and thumb-side directions averaged over the clip (its first
/// frame's where the average vanishes).
fn clip_axes(clip: &Clip) -> (Vec3, Vec3, Hand) {
    let first = &clip.frames[0][0];
    let (d0, l0) = viewport::palm_axes(first);
    let (mut d, mut l) = (Vec3::ZERO, Vec3::ZERO);
    for f in &clip.frames {
        let (fd, fl) = viewport::palm_axes(&f[0]);
        d += fd;
        l += fl;
    }
    let d = d.try_normalize().unwrap_or(d0);
    let l = (l - d * l.dot(d)).try_normalize().unwrap_or(l0);
    (d, l, first.hand())
}

/// A rendered frame made ready for its output, off the writer's thread.
enum Prepared {
    /// PNG bytes (an image, or one file of a folder).
    Png(Vec<u8>),
    /// A quantised GIF frame.
    Gif(gif::Frame<'static>),
    /// Raw RGB for ffmpeg.
    Raw(RgbImage),
}

fn png_bytes(img: &RgbImage) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .context("encoding PNG")?;
    Ok(bytes)
}

/// Flushes a finished temporary file and gives it ordinary permissions (they start as 0600).
fn finish_file(file: &std::fs::File) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        file.set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    file.sync_all()
}

/// The folder `path` goes in (`.` for a bare name).
fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Where the frames go, each output written completely beside its destination before it is
/// moved into place, so a failure leaves no partial file.
enum Sink {
    Png {
        out: PathBuf,
        bytes: Option<Vec<u8>>,
    },
    Frames {
        out: PathBuf,
        tmp: tempfile::TempDir,
        count: usize,
    },
    Gif {
        out: PathBuf,
        encoder: gif::Encoder<BufWriter<tempfile::NamedTempFile>>,
        fps: f32,
        count: usize,
    },
    Mp4 {
        out: PathBuf,
        tmp: tempfile::TempPath,
        child: Child,
        stdin: Option<ChildStdin>,
        stderr: Option<std::thread::JoinHandle<String>>,
    },
}

impl Sink {
    fn open(kind: OutKind, out: &Path, (w, h): (u32, u32), fps: f32) -> Result<Sink> {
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
                let file = tempfile::Builder::new()
                    .prefix(".phrit-")
                    .suffix(".gif")
                    .tempfile_in(dir)
                    .with_context(cannot)?;
                let mut encoder = gif::Encoder::new(BufWriter::new(file), w as u16, h as u16, &[])
                    .with_context(cannot)?;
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
    fn prepare(kind: OutKind, img: RgbImage) -> Result<Prepared> {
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
    fn push(&mut self, frame: Prepared) -> Result<()> {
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
    fn finish(self) -> Result<()> {
        match self {
            Sink::Png { out, bytes } => {
                let bytes = bytes.context("no frame was rendered")?;
                phrit::export::write_atomic(&out, &bytes)
                    .with_context(|| format!("{}: cannot write", out.display()))?;
            }
            Sink::Frames { out, tmp, count } => move_frames(&out, tmp, count)?,
            Sink::Gif { out, encoder, .. } => {
                let cannot = || format!("{}: cannot write", out.display());
                let file = encoder
                    .into_inner()
                    .with_context(cannot)?
                    .into_inner()
                    .map_err(|e| e.into_error())
                    .with_context(cannot)?;
                finish_file(file.as_file()).with_context(cannot)?;
                file.persist(&out)
                    .map_err(|e| e.error)
                    .with_context(cannot)?;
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
                let file = std::fs::File::open(&tmp).with_context(cannot)?;
                finish_file(&file).with_context(cannot)?;
                tmp.persist(&out)
                    .map_err(|e| e.error)
                    .with_context(cannot)?;
            }
        }
        Ok(())
    }

    /// Stops an unfinished output: the temporary files go, and ffmpeg is stopped.
    fn abandon(self) {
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
fn frame_name(i: usize) -> String {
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

/// The clip `--sequence`, `--keypoints` or `--preset` names (one frame for the last two).
fn load_clip(args: &RenderArgs) -> Result<Clip> {
    Ok(match (&args.sequence, &args.keypoints, &args.preset) {
        (Some(seq), _, _) => load_sequence(seq, args.hand, &args.input, &args.smooth, args.fps)?,
        (None, Some(k), _) => Clip {
            frames: vec![vec![read_skeleton(k, args.hand, &args.input)?]],
            fps: None,
            source: k.display().to_string(),
        },
        (None, None, Some(name)) => {
            let t = Template::bundled()?;
            let s = preset_skeleton(&t, name)?;
            let hand = args.hand.unwrap_or(Hand::Right);
            Clip {
                frames: vec![vec![Skeleton::new(
                    s.keypoints().map(|p| hand.mirror_point(p)),
                    hand,
                )?]],
                fps: None,
                source: format!("preset {name}"),
            }
        }
        (None, None, None) => bail!("give --keypoints FILE, --preset NAME or --sequence SEQ"),
    })
}

/// Runs `phrit render`.
pub(super) fn run(args: RenderArgs) -> Result<()> {
    let start = Instant::now();
    let kind = out_kind(&args.out)?;
    let (w, h) = args.size;
    let folder = parent(&args.out);
    if !folder.is_dir() {
        bail!(
            "{}: cannot write: no folder {}",
            args.out.display(),
            folder.display()
        );
    }
    if kind == OutKind::Frames && args.out.exists() && !args.out.is_dir() {
        bail!("{}: exists and is not a folder", args.out.display());
    }
    if kind == OutKind::Mp4 {
        if w % 2 == 1 || h % 2 == 1 {
            bail!("--size {w}x{h}: MP4 (yuv420p) needs an even width and height");
        }
        check_ffmpeg()?;
    }
    if let Some(f) = args.fps
        && !(f.is_finite() && f > 0.0 && f <= 1000.0)
    {
        bail!("--fps must be a number above 0 (up to 1000), not {f}");
    }
    if args.texture.is_some() && args.mode != "shaded" {
        bail!("--texture colours --mode shaded, not --mode {}", args.mode);
    }
    let view: StandardView = args.view.parse().map_err(anyhow::Error::msg)?;
    let fixed_camera = args.camera.as_deref().map(read_camera).transpose()?;
    let texture = args
        .texture
        .as_deref()
        .map(|p| -> Result<RgbImage> {
            let t = phrit::export::Texture::from_file(p)?;
            Ok(image::load_from_memory(&t.bytes)
                .with_context(|| format!("{}: cannot decode the image", p.display()))?
                .to_rgb8())
        })
        .transpose()?;

    let clip = load_clip(&args)?;
    let n = clip.frames.len();
    if kind == OutKind::Png && n > 1 {
        bail!(
            "{}: {n} frames: write them to a folder, a .gif or an .mp4 (or render one with \
             --keypoints and --frame N)",
            clip.source
        );
    }
    let fps = args.fps.or(clip.fps).unwrap_or(30.0);
    if args.fps.is_none()
        && clip.fps.is_none()
        && n > 1
        && matches!(kind, OutKind::Gif | OutKind::Mp4)
    {
        eprintln!(
            "note: {}: no frame rate in the file; using 30 fps (--fps N sets it)",
            clip.source
        );
    }

    let poser = Poser::new(&args)?;
    let (lo, hi) = clip_bounds(&poser.template, &clip);
    let (dorsal, lateral, hand) = clip_axes(&clip);
    let camera = fixed_camera.unwrap_or_else(|| {
        viewport::studio_camera(view, dorsal, lateral, hand, lo, hi, w as f32 / h as f32)
    });
    let shot = Shot {
        camera,
        width: w,
        height: h,
        grid: (!args.no_grid).then(|| viewport::floor_grid(&camera, hi)),
    };
    let colours = (args.mode == "parts").then(|| viewport::part_colours(&poser.weights));
    let look = match (&colours, &texture, args.mode.as_str()) {
        (Some(c), _, _) => Look::Colours(c),
        (_, _, "normals") => Look::Normals,
        (_, Some(t), _) => Look::Textured(t),
        _ => Look::Shaded,
    };

    let bar = if n > 1 && !args.json {
        let bar = indicatif::ProgressBar::new(n as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "rendering {bar:30} {pos}/{len} {elapsed}<{eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut sink = Sink::open(kind, &args.out, (w, h), fps)?;
    let chunk = (rayon::current_num_threads() * 2).max(1);
    let rendered = (|| -> Result<()> {
        for (c, frames) in clip.frames.chunks(chunk).enumerate() {
            let prepared = frames
                .par_iter()
                .enumerate()
                .map(|(k, hands)| {
                    let i = c * chunk + k;
                    let meshes = hands
                        .iter()
                        .map(|s| poser.pose(s))
                        .collect::<Result<Vec<_>>>()
                        .with_context(|| {
                            if n > 1 {
                                format!("{}, frame {i}", clip.source)
                            } else {
                                clip.source.clone()
                            }
                        })?;
                    let surfaces: Vec<Surface> =
                        meshes.iter().map(|mesh| Surface { mesh, look }).collect();
                    Sink::prepare(kind, viewport::render_shot(&surfaces, &shot))
                })
                .collect::<Result<Vec<_>>>()?;
            for p in prepared {
                sink.push(p)?;
            }
            bar.inc(frames.len() as u64);
        }
        Ok(())
    })();
    bar.finish_and_clear();
    match rendered {
        Ok(()) => sink.finish()?,
        Err(e) => {
            sink.abandon();
            return Err(e);
        }
    }

    let bytes = match kind {
        OutKind::Frames => (0..n)
            .filter_map(|i| std::fs::metadata(args.out.join(frame_name(i))).ok())
            .map(|m| m.len())
            .sum(),
        _ => std::fs::metadata(&args.out).map_or(0, |m| m.len()),
    };
    let seconds = start.elapsed().as_secs_f64();
    if args.json {
        let summary = json!({
            "out": args.out.display().to_string(),
            "kind": kind.name(),
            "frames": n,
            "fps": (kind == OutKind::Gif || kind == OutKind::Mp4).then_some(fps),
            "width": w,
            "height": h,
            "view": if args.camera.is_some() { "camera" } else { view.name() },
            "camera": camera,
            "mode": args.mode,
            "model": if args.lbs { "lbs" } else { "phrit" },
            "bytes": bytes,
            "seconds": seconds,
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        let rate = match kind {
            OutKind::Gif | OutKind::Mp4 => format!(" at {fps} fps"),
            _ => String::new(),
        };
        println!(
            "wrote {}: {n} frame{}, {w}x{h}{rate}, in {seconds:.1} s",
            args.out.display(),
            if n == 1 { "" } else { "s" }
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_outputs_parse() {
        assert_eq!(parse_size("640x480"), Ok((640, 480)));
        assert_eq!(parse_size("32X16"), Ok((32, 16)));
        for bad in ["0x10", "10", "15x100", "9000x100", "axb", "-1x20"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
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
