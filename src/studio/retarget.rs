//! The studio's *File › Retarget onto a character…*, without the GUI: a character's rig
//! opened with its hand bones found ([`crate::retarget::map`]), the rows the window shows, and
//! the session's clip (or its one pose) written onto it as `phrit retarget` writes it.

use std::path::{Path, PathBuf};

use crate::animate::Clip;
use crate::hand::Hand;
use crate::motion::Frame;
use crate::retarget::{self, BoneMap, RetargetError, RetargetOptions, Retargeted, Rig};

/// A character opened for retargeting.
#[derive(Clone, Debug)]
pub struct Character {
    /// Its file.
    pub path: PathBuf,
    /// Its rig.
    pub rig: Rig,
    /// Its hand bones, as found.
    pub map: BoneMap,
}

/// What [`Character::write`] wrote.
#[derive(Clone, Debug)]
pub struct Written {
    /// The retargeted clip (its agreement per hand, its notes).
    pub result: Retargeted,
    /// One line for the status bar.
    pub line: String,
}

impl Character {
    /// Opens a rigged character (.glb, .vrm, .gltf) and finds its hand bones.
    pub fn open(path: &Path) -> Result<Character, RetargetError> {
        let rig = Rig::open(path)?;
        let map = retarget::map::find(&rig)?;
        Ok(Character {
            path: path.to_path_buf(),
            rig,
            map,
        })
    }

    /// The bone map as rows of (hand, part, node names): the wrist, then each finger's bones
    /// (and its tip node, in brackets).
    pub fn rows(&self) -> Vec<(String, String, String)> {
        let name = |n: usize| self.rig.nodes[n].name.clone();
        let mut rows = Vec::new();
        for h in &self.map.hands {
            rows.push((h.hand.name().into(), "wrist".into(), name(h.wrist)));
            for (f, finger) in crate::skeleton::Finger::ALL.iter().enumerate() {
                let mut names: Vec<String> = h.fingers[f].iter().map(|&n| name(n)).collect();
                if let Some(t) = h.tips[f] {
                    names.push(format!("({})", name(t)));
                }
                rows.push((h.hand.name().into(), finger.name().into(), names.join(", ")));
            }
        }
        rows
    }

    /// Retargets `frames` of `hand` (at `fps`; one frame: a pose) and writes them to `out`:
    /// BVH for `.bvh`, else the character's file with the animation added.
    pub fn write(
        &self,
        hand: Hand,
        frames: &[Frame],
        fps: f32,
        opts: &RetargetOptions,
        out: &Path,
    ) -> Result<Written, RetargetError> {
        let bvh = out
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("bvh"));
        if !bvh {
            retarget::write::check_destination(&self.rig, &self.path, out)?;
        }
        let times: Vec<f32> = (0..frames.len()).map(|f| f as f32 / fps).collect();
        let clip =
            Clip::new(hand, frames, &times).map_err(|e| RetargetError::Clip(e.to_string()))?;
        let result = retarget::retarget(&self.rig, &self.map, &[clip], opts)?;
        let (glb, bvh_out) = if bvh {
            (None, Some(out))
        } else {
            (Some(out), None)
        };
        retarget::write::save(&self.rig, &self.map, &result, glb, bvh_out, 1.0 / fps)?;
        let hands: Vec<String> = result
            .hands
            .iter()
            .map(|d| {
                format!(
                    "{} hand within {:.1}° (median)",
                    d.rig.bones.hand, d.agreement.median_deg
                )
            })
            .collect();
        let line = format!(
            "retargeted {} frame(s) onto {}: {}",
            frames.len(),
            out.display(),
            hands.join(", ")
        );
        Ok(Written { result, line })
    }
}
