//! Scan datasets: the common scan type, the synthetic generator ([`synth`]), the on-disk format
//! ([`disk`], PLY + JSON) that synthetic and real scans share, and the dataset statistics
//! ([`stats`]) behind the accuracy floor.

pub mod disk;
mod error;
pub mod ply;
pub mod stats;
pub mod synth;

pub use error::DataError;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::geometry::TriMesh;
use crate::skeleton::NUM_KEYPOINTS;

/// Train or test.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Training data.
    Train,
    /// Held-out data (unseen identities and poses).
    Test,
}

impl Split {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
        }
    }
}

impl std::str::FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "train" => Ok(Split::Train),
            "test" => Ok(Split::Test),
            _ => Err(format!("unknown split {s:?} (expected train or test)")),
        }
    }
}

/// What is known about a scan without loading it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScanMeta {
    /// Unique id, e.g. `i03-p12`.
    pub id: String,
    /// Identity index.
    pub identity: usize,
    /// Pose index (0 is the identity's neutral open-hand scan).
    pub pose: usize,
    /// Pose name (`neutral`, a preset, `random-N`, or free text for real scans).
    pub pose_name: String,
    /// Train or test.
    pub split: Split,
    /// Whether some finger joint bends by 45° or more.
    pub flexed: bool,
}

/// A loaded scan.
#[derive(Clone, Debug)]
pub struct Scan {
    /// Its description.
    pub meta: ScanMeta,
    /// The 21 keypoints (mediapipe order, metres, right hand).
    pub keypoints: [Vec3; NUM_KEYPOINTS],
    /// Surface points.
    pub points: Vec<Vec3>,
    /// Unit normals, one per point.
    pub normals: Vec<Vec3>,
    /// Part label (0..16) per point.
    pub labels: Vec<u8>,
    /// The registered template: for each template geometry vertex, its corresponding
    /// ground-truth surface point in this pose (the "MANO annotation" analogue).
    pub registration: Vec<Vec3>,
    /// The ground-truth mesh, when the source has one.
    pub mesh: Option<TriMesh>,
}

/// Anything that yields scans: the on-the-fly synthesiser or a dataset on disk.
pub trait ScanSource {
    /// All scans, in a stable order.
    fn metas(&self) -> &[ScanMeta];
    /// Loads (or generates) scan `index` of [`ScanSource::metas`].
    fn load(&self, index: usize) -> Result<Scan, DataError>;
    /// The index of the scan with this id.
    fn find(&self, id: &str) -> Option<usize> {
        self.metas().iter().position(|m| m.id == id)
    }
}
