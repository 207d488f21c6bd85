//! `phrit render`: a pose or a whole clip drawn as the studio's viewport shows it, offscreen
//! ([`phrit::render::viewport`]), to a PNG, a folder of PNG frames, an animated GIF, or an MP4
//! through `ffmpeg` (the outputs are in `render_out`). A clip is read and cleaned up as
//! `phrit sequence clean` does ([`phrit::motion::read_clip`]), posed with one shape code, and
//! seen by one camera framed on the whole clip.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use glam::Vec3;
use image::RgbImage;
use phrit::camera::OrbitCamera;
use phrit::camera::view::{StandardView, floor_grid, palm_axes, studio_camera};
use phrit::posing::Posing;
use phrit::render::viewport::{self, Look, Shot, Surface};
use phrit::skeleton::Skeleton;
use phrit::template::RenderMesh;
use phrit::{Hand, Template, lbs};
use rayon::prelude::*;
use serde_json::json;

use super::args::Shaped;
use super::args::{ModelArgs, ReadArgs, SmoothArgs};
use super::common::{preset_hand, read_clip, read_skeleton};
use super::render_out::{OutKind, Sink, check_ffmpeg, frame_name, out_kind, parent};

/// Options of `phrit render`.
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
    /// colour (--mode shaded; default: the model folder's own texture.png, which a personal
    /// model baked from coloured scans has).
    #[arg(long, value_name = "PNG")]
    texture: Option<PathBuf>,
    /// Leave out the studio's ground grid.
    #[arg(long)]
    no_grid: bool,
    /// The model and its shape code.
    #[command(flatten)]
    model: ModelArgs,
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
    /// How the keypoint file is read.
    #[command(flatten)]
    read: ReadArgs,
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

/// A clip to render: per frame, the hands' skeletons (one or two, the right hand first), its
/// rate where known, and what it was read from.
struct Clip {
    frames: Vec<Vec<Skeleton>>,
    fps: Option<f32>,
    source: String,
}

/// Reads a sequence and cleans it up as `phrit sequence clean` does (outliers refilled, one
/// skeleton per clip, `--smooth`), and makes each frame's skeletons. `--fps` stands in for
/// the rate of a file that gives neither fps nor timestamps (else 30 fps, with a note).
fn load_sequence(path: &Path, a: &RenderArgs) -> Result<Clip> {
    let name = path.display();
    let mut opts = a
        .read
        .clip_options("--frame picks one frame of --keypoints; --sequence renders every frame")?;
    opts.untimed_fps = a.fps;
    opts.clean = Some(a.smooth.options());
    let clip = read_clip(path, &opts, true)?;
    let rec = &clip.recording;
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
        fps: Some(clip.fps()),
        source: name.to_string(),
    })
}

/// The clip `--sequence`, `--keypoints` or `--preset` names (one frame for the last two).
fn load_clip(a: &RenderArgs) -> Result<Clip> {
    Ok(match (&a.sequence, &a.keypoints, &a.preset) {
        (Some(seq), _, _) => load_sequence(seq, a)?,
        (None, Some(k), _) => Clip {
            frames: vec![vec![read_skeleton(k, &a.read)?]],
            fps: None,
            source: k.display().to_string(),
        },
        (None, None, Some(name)) => Clip {
            frames: vec![vec![preset_hand(
                &Template::bundled()?,
                name,
                a.read.hand(),
            )?]],
            fps: None,
            source: format!("preset {name}"),
        },
        (None, None, None) => bail!("give --keypoints FILE, --preset NAME or --sequence SEQ"),
    })
}

/// Turns skeletons into render meshes: the posing the model flags name, with one shape code
/// for every frame (the part weights per render vertex are the same for every frame and both
/// sides).
struct Poser {
    posing: Posing,
    gamma: Vec<f32>,
}

impl Poser {
    /// The poser the model flags name.
    fn new(a: &ModelArgs) -> Result<Poser> {
        let template = Template::bundled()?;
        Ok(match a.load()? {
            None => Poser {
                posing: Posing::lbs(&template),
                gamma: Vec::new(),
            },
            Some(Shaped { model, gamma }) => Poser {
                posing: Posing::phrit(&model, &template, a.canonical_resolution())?,
                gamma,
            },
        })
    }

    /// The world-space render mesh of one hand.
    fn pose(&self, skel: &Skeleton) -> Result<RenderMesh> {
        Ok(self.posing.pose(skel, &self.gamma)?)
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
    let (d0, l0) = palm_axes(first);
    let (mut d, mut l) = (Vec3::ZERO, Vec3::ZERO);
    for f in &clip.frames {
        let (fd, fl) = palm_axes(&f[0]);
        d += fd;
        l += fl;
    }
    let d = d.try_normalize().unwrap_or(d0);
    let l = (l - d * l.dot(d)).try_normalize().unwrap_or(l0);
    (d, l, first.hand())
}

/// Checks `--out`, `--size`, `--fps` and `--texture` before any work.
fn check_args(a: &RenderArgs, kind: OutKind) -> Result<()> {
    let (w, h) = a.size;
    let folder = parent(&a.out);
    if !folder.is_dir() {
        bail!(
            "{}: cannot write: no folder {}",
            a.out.display(),
            folder.display()
        );
    }
    if kind == OutKind::Frames && a.out.exists() && !a.out.is_dir() {
        bail!("{}: exists and is not a folder", a.out.display());
    }
    if kind == OutKind::Mp4 {
        if w % 2 == 1 || h % 2 == 1 {
            bail!("--size {w}x{h}: MP4 (yuv420p) needs an even width and height");
        }
        check_ffmpeg()?;
    }
    if let Some(f) = a.fps
        && !(f.is_finite() && f > 0.0 && f <= 1000.0)
    {
        bail!("--fps must be a number above 0 (up to 1000), not {f}");
    }
    if a.texture.is_some() && a.mode != "shaded" {
        bail!("--texture colours --mode shaded, not --mode {}", a.mode);
    }
    Ok(())
}

/// `--texture`, decoded to RGB.
fn load_texture(a: &RenderArgs) -> Result<Option<RgbImage>> {
    // The model's own texture (a personal model's) unless one is given.
    let own = (a.mode == "shaded")
        .then(|| a.model.which.texture())
        .flatten();
    a.texture
        .clone()
        .or(own)
        .as_deref()
        .map(|p| -> Result<RgbImage> {
            let t = phrit::export::Texture::from_file(p)?;
            Ok(image::load_from_memory(&t.bytes)
                .with_context(|| format!("{}: cannot decode the image", p.display()))?
                .to_rgb8())
        })
        .transpose()
}

/// What every frame is drawn with: the poser, the camera and image, the colouring.
struct Scene<'a> {
    poser: &'a Poser,
    shot: Shot,
    look: Look<'a>,
}

/// Renders every frame of `clip` into `sink`, in parallel chunks and in order, with a
/// progress bar for a clip unless `quiet`.
fn render_frames(
    clip: &Clip,
    scene: &Scene,
    kind: OutKind,
    sink: &mut Sink,
    quiet: bool,
) -> Result<()> {
    let n = clip.frames.len();
    let bar = if n > 1 && !quiet {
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
                        .map(|s| scene.poser.pose(s))
                        .collect::<Result<Vec<_>>>()
                        .with_context(|| {
                            if n > 1 {
                                format!("{}, frame {i}", clip.source)
                            } else {
                                clip.source.clone()
                            }
                        })?;
                    let surfaces: Vec<Surface> = meshes
                        .iter()
                        .map(|mesh| Surface {
                            mesh,
                            look: scene.look,
                        })
                        .collect();
                    Sink::prepare(kind, viewport::render_shot(&surfaces, &scene.shot))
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
    rendered
}

/// Runs `phrit render`.
pub(super) fn run(a: &RenderArgs) -> Result<()> {
    let start = Instant::now();
    let kind = out_kind(&a.out)?;
    check_args(a, kind)?;
    let (w, h) = a.size;
    let view: StandardView = a.view.parse().map_err(anyhow::Error::msg)?;
    let fixed_camera = a.camera.as_deref().map(read_camera).transpose()?;
    let texture = load_texture(a)?;

    let clip = load_clip(a)?;
    let n = clip.frames.len();
    if kind == OutKind::Png && n > 1 {
        bail!(
            "{}: {n} frames: write them to a folder, a .gif or an .mp4 (or render one with \
             --keypoints and --frame N)",
            clip.source
        );
    }
    let fps = a.fps.or(clip.fps).unwrap_or(phrit::motion::DEFAULT_FPS);

    let poser = Poser::new(&a.model)?;
    let (lo, hi) = clip_bounds(poser.posing.template(), &clip);
    let (dorsal, lateral, hand) = clip_axes(&clip);
    let camera = fixed_camera
        .unwrap_or_else(|| studio_camera(view, dorsal, lateral, hand, lo, hi, w as f32 / h as f32));
    let colours = (a.mode == "parts").then(|| viewport::part_colours(poser.posing.weights()));
    let look = match (&colours, &texture, a.mode.as_str()) {
        (Some(c), _, _) => Look::Colours(c),
        (_, _, "normals") => Look::Normals,
        (_, Some(t), _) => Look::Textured(t),
        _ => Look::Shaded,
    };
    let scene = Scene {
        poser: &poser,
        shot: Shot {
            camera,
            width: w,
            height: h,
            grid: (!a.no_grid).then(|| floor_grid(&camera, hi)),
        },
        look,
    };
    let mut sink = Sink::open(kind, &a.out, (w, h), fps)?;
    match render_frames(&clip, &scene, kind, &mut sink, a.json) {
        Ok(()) => sink.finish()?,
        Err(e) => {
            sink.abandon();
            return Err(e);
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    print_summary(a, kind, (n, fps), (view, &camera), seconds)
}

/// Prints what was written (JSON with `--json`): `n` frames at `fps`, seen from `camera`.
fn print_summary(
    a: &RenderArgs,
    kind: OutKind,
    (n, fps): (usize, f32),
    (view, camera): (StandardView, &OrbitCamera),
    seconds: f64,
) -> Result<()> {
    let (w, h) = a.size;
    let bytes: u64 = match kind {
        OutKind::Frames => (0..n)
            .filter_map(|i| std::fs::metadata(a.out.join(frame_name(i))).ok())
            .map(|m| m.len())
            .sum(),
        _ => std::fs::metadata(&a.out).map_or(0, |m| m.len()),
    };
    let timed = matches!(kind, OutKind::Gif | OutKind::Mp4);
    if a.json {
        let summary = json!({
            "out": a.out.display().to_string(),
            "kind": kind.name(),
            "frames": n,
            "fps": timed.then_some(fps),
            "width": w,
            "height": h,
            "view": if a.camera.is_some() { "camera" } else { view.name() },
            "camera": camera,
            "mode": a.mode,
            "model": if a.model.which.lbs { "lbs" } else { "phrit" },
            "bytes": bytes,
            "seconds": seconds,
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        let rate = if timed {
            format!(" at {fps} fps")
        } else {
            String::new()
        };
        println!(
            "wrote {}: {n} frame{}, {w}x{h}{rate}, in {seconds:.1} s",
            a.out.display(),
            if n == 1 { "" } else { "s" }
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("640x480"), Ok((640, 480)));
        assert_eq!(parse_size("32X16"), Ok((32, 16)));
        for bad in ["0x10", "10", "15x100", "9000x100", "axb", "-1x20"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }
}
