//! PHRIT Studio's core, without GUI dependencies: the orbit camera, the editable session (one
//! or two hands) and its history, the shape space over the learned codes, textures, the
//! keyframed clip (timeline), the photo view's picture (backdrop), the background fits (to a
//! scan or depth image, to a photo), a photo's and a video's hands found and fitted
//! (*Open photo…*, *Open video…*), a personal model made from the loaded scan, a character to
//! retarget the clip onto, and the poser that turns the session into a mesh. The window itself
//! is `crate::app` (feature `gui`).

pub mod backdrop;

pub mod fitjob;
pub mod hands;
pub mod personaljob;
pub mod photojob;
pub mod poser;
pub mod retarget;
pub mod state;
pub mod timeline;
pub mod videojob;

pub use backdrop::{Backdrop, BackdropKind};
pub use hands::SceneHand;
pub use poser::{PosedHand, Poser};
pub use state::{EditMode, History, Mode, RenderMode, Session, ShapeSpace};
pub use timeline::Timeline;
