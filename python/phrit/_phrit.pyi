"""Type stubs of phrit's extension module (re-exported by ``phrit``)."""

from os import PathLike
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

_Path = Union[str, "PathLike[str]"]
_Array = npt.ArrayLike

__version__: str
DEFAULT_RESOLUTION: int

class Error(Exception):
    """Base class of every error phrit raises."""

class InputError(Error, ValueError):
    """Bad input: an array's shape, dtype or values, a name, or a file's contents."""

class MissingFileError(Error, FileNotFoundError):
    """A file or folder does not exist."""

class FileError(Error, OSError):
    """Reading or writing a file failed."""

@final
class Posed:
    """A posed hand (render vertices, as ``phrit pose`` writes them)."""

    vertices: npt.NDArray[np.float32]
    """(V, 3) or (B, V, 3) float32, metres, world space."""
    normals: npt.NDArray[np.float32]
    """Unit vertex normals, shaped like ``vertices``."""
    faces: npt.NDArray[np.int64]
    """(F, 3) int64 triangles, counter-clockwise from outside."""
    uv: npt.NDArray[np.float32]
    """(V, 2) float32 texture coordinates (glTF convention)."""
    hand: str
    """"left" or "right"."""

@final
class Model:
    """A PHRIT hand model: the bundled one, a model folder, or the LBS baseline."""

    def __new__(cls, path: Optional[_Path] = None) -> "Model": ...
    @staticmethod
    def lbs() -> "Model": ...
    @property
    def source(self) -> str: ...
    @property
    def latent(self) -> int: ...
    @property
    def identities(self) -> int: ...
    def pose(
        self,
        keypoints: _Array,
        hand: str = "right",
        gamma: Optional[_Array] = None,
        resolution: Optional[int] = 160,
        order: str = "mediapipe",
        units: str = "m",
    ) -> Posed: ...
    def export(
        self,
        path: _Path,
        keypoints: _Array,
        hand: str = "right",
        gamma: Optional[_Array] = None,
        resolution: Optional[int] = 160,
        skinned: bool = False,
        texture: Optional[_Path] = None,
        order: str = "mediapipe",
        units: str = "m",
    ) -> List[Path]: ...
    def animate(
        self,
        path: _Path,
        keypoints: _Array,
        fps: float = 30.0,
        hand: str = "right",
        gamma: Optional[_Array] = None,
        resolution: Optional[int] = 160,
        mode: str = "skin",
        smooth: str = "offline",
        order: str = "mediapipe",
        units: str = "m",
    ) -> Dict[str, Any]: ...
    def mean_gamma(self) -> npt.NDArray[np.float32]: ...
    def identity(self, n: int) -> npt.NDArray[np.float32]: ...
    def shape(self, pca: _Array) -> npt.NDArray[np.float32]: ...
    def shape_space(self) -> Dict[str, npt.NDArray[np.float32]]: ...
    def pose_vjp(
        self,
        keypoints: _Array,
        gamma: Optional[_Array],
        grad_vertices: _Array,
        hand: str = "right",
        resolution: int = 160,
        order: str = "mediapipe",
        units: str = "m",
    ) -> Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
    def fit(
        self,
        points: _Array,
        normals: Optional[_Array] = None,
        keypoints: Optional[_Array] = None,
        iterations: int = 150,
        hand: str = "right",
        resolution: int = 160,
        fit_resolution: int = 64,
        time_limit: float = 300.0,
        trim: float = 0.0,
    ) -> Dict[str, Any]: ...
    def fit_image(
        self,
        image: _Array,
        camera: Optional[Any] = None,
        hand: Optional[str] = None,
        min_confidence: float = 0.3,
        world: bool = True,
        resolution: int = 160,
        boxes: Optional[Sequence[Sequence[float]]] = None,
        proportions: Optional[Any] = None,
    ) -> List[Dict[str, Any]]: ...

def skeleton(
    keypoints: _Array, hand: str = "right", order: str = "mediapipe", units: str = "m"
) -> Dict[str, Any]: ...
def read_keypoints(
    path: _Path,
    format: str = "auto",
    hand: Optional[str] = None,
    units: Optional[str] = None,
    mirrored_image: bool = False,
    min_confidence: float = 0.0,
    select: Optional[str] = None,
    fill_gaps: bool = True,
    mediapipe_labels: Optional[str] = None,
    strict: bool = False,
) -> Dict[str, Any]: ...
def read_scan(path: _Path, to_metres: float = 1.0) -> Dict[str, Any]: ...
def retarget(
    keypoints: _Array,
    rig: _Path,
    out: Optional[_Path] = None,
    bvh: Optional[_Path] = None,
    hand: str = "right",
    fps: float = 30.0,
    rig_hands: str = "auto",
    bone_map: Optional[_Path] = None,
    wrist: bool = True,
    limits: bool = False,
    contacts: bool = True,
    order: str = "mediapipe",
    units: str = "m",
) -> Dict[str, Any]: ...
def read_image(path: _Path) -> Any: ...
def detect(
    image: _Array,
    max_hands: int = 2,
    min_detection: float = 0.5,
    min_presence: float = 0.5,
    boxes: Optional[Sequence[Sequence[float]]] = None,
) -> List[Dict[str, Any]]: ...
def track(
    video: _Path,
    out: Optional[_Path] = None,
    camera: Optional[Any] = None,
    max_hands: int = 2,
    palm_interval: int = 5,
    min_confidence: float = 0.3,
    world: bool = True,
    smooth: str = "offline",
    frames: Optional[int] = None,
    boxes: Optional[Sequence[Sequence[float]]] = None,
    fps: float = 30.0,
    proportions: Optional[Any] = None,
    each_frame_shape: bool = False,
    progress: Optional[Callable[[str, int, Optional[int]], Any]] = None,
) -> Dict[str, Any]: ...
def write_pose(
    path: _Path,
    keypoints: _Array,
    hand: str = "right",
    order: str = "mediapipe",
    units: str = "m",
    fps: Optional[float] = None,
    confidence: Optional[_Array] = None,
) -> List[Path]: ...
def export(
    path: _Path,
    vertices: _Array,
    faces: _Array,
    uv: Optional[_Array] = None,
    texture: Optional[_Path] = None,
    normals: Optional[_Array] = None,
) -> List[Path]: ...
def bench_engine(resolutions: Sequence[int] = ..., frames: int = 20) -> str: ...
def threads() -> int: ...
def preset(name: str = "rest", hand: str = "right") -> npt.NDArray[np.float32]: ...
def presets() -> List[str]: ...
