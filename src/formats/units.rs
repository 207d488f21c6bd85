//! Length units for formats that do not fix them: given by the caller, or guessed from the
//! hand's size.

use super::Track;
use crate::pose_file::Units;

/// Typical length of the middle finger's chain wrist → MCP → PIP → DIP → tip, in metres (an
/// adult hand: 0.16-0.22 m). The chain's length does not change as the fingers bend.
const TYPICAL_CHAIN_M: f32 = 0.19;

/// The middle-finger chain length of each frame whose five keypoints are valid, in the file's
/// units; the median over frames.
pub fn hand_size(tracks: &[Track]) -> Option<f32> {
    const CHAIN: [usize; 5] = [0, 9, 10, 11, 12];
    let mut sizes: Vec<f32> = Vec::new();
    for t in tracks {
        for f in 0..t.len() {
            if CHAIN.iter().all(|&j| t.is_valid(f, j)) {
                let p = &t.frames[f];
                sizes.push(CHAIN.windows(2).map(|w| p[w[0]].distance(p[w[1]])).sum());
            }
        }
    }
    sizes.retain(|s| s.is_finite() && *s > 0.0);
    if sizes.is_empty() {
        return None;
    }
    sizes.sort_by(f32::total_cmp);
    Some(sizes[sizes.len() / 2])
}

/// The unit (m, cm or mm) in which a hand of `size` file units is closest to a typical hand,
/// comparing on a log scale.
pub fn guess(size: f32) -> Units {
    [Units::M, Units::Cm, Units::Mm]
        .into_iter()
        .min_by(|a, b| {
            let da = (size * a.to_metres() / TYPICAL_CHAIN_M).ln().abs();
            let db = (size * b.to_metres() / TYPICAL_CHAIN_M).ln().abs();
            da.total_cmp(&db)
        })
        .unwrap_or(Units::M)
}

/// Scales tracks in unknown units to metres: by `given`, else by a guess from the hand size
/// (recorded in `notes`).
pub(crate) fn resolve(tracks: &mut [Track], given: Option<Units>, notes: &mut Vec<String>) {
    let units = match given {
        Some(u) => u,
        None => match hand_size(tracks) {
            Some(size) => {
                let u = guess(size);
                let m = size * u.to_metres();
                notes.push(format!(
                    "units not given: guessed {} from the hand's size (middle-finger chain {size:.4} units = {m:.3} m){}",
                    u.name(),
                    if (0.08..0.4).contains(&m) {
                        ""
                    } else {
                        "; that is an unusual hand size, pass --units"
                    }
                ));
                u
            }
            None => {
                notes
                    .push("units not given and no complete finger to guess from: assumed m".into());
                Units::M
            }
        },
    };
    scale(tracks, units.to_metres());
}

/// Multiplies every 3D keypoint by `s`.
pub(crate) fn scale(tracks: &mut [Track], s: f32) {
    if s == 1.0 {
        return;
    }
    for t in tracks {
        for f in &mut t.frames {
            for p in f.iter_mut() {
                *p *= s;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guesses_each_unit() {
        assert_eq!(guess(0.18), Units::M);
        assert_eq!(guess(19.0), Units::Cm);
        assert_eq!(guess(185.0), Units::Mm);
    }
}
