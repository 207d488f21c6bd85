"""phrit: the PHRIT hand model (21 keypoints and a shape code) from NumPy.

A thin layer over the Rust crate ``phrit``: the same engine, skeleton, readers, writers and
fitter as the ``phrit`` command line, so the same inputs give the same vertices.

    >>> import numpy as np, phrit
    >>> model = phrit.Model()                      # the bundled model
    >>> kp = phrit.read_keypoints("pose.json")["keypoints"][0]   # (21, 3), metres
    >>> hand = model.pose(kp)                      # Posed: .vertices (V, 3) float32, .faces
    >>> phrit.export("hand.glb", hand.vertices, hand.faces, uv=hand.uv)

Errors are ``phrit.Error`` subclasses: ``InputError`` (also a ``ValueError``),
``MissingFileError`` (also a ``FileNotFoundError``) and ``FileError`` (also an ``OSError``).
"""

from ._phrit import (
    DEFAULT_RESOLUTION,
    Error,
    FileError,
    InputError,
    MissingFileError,
    Model,
    Posed,
    __version__,
    bench_engine,
    detect,
    export,
    preset,
    presets,
    read_image,
    read_keypoints,
    read_scan,
    retarget,
    skeleton,
    threads,
    track,
    write_pose,
)

__all__ = [
    "DEFAULT_RESOLUTION",
    "Error",
    "FileError",
    "InputError",
    "MissingFileError",
    "Model",
    "Posed",
    "__version__",
    "bench_engine",
    "detect",
    "export",
    "preset",
    "presets",
    "read_image",
    "read_keypoints",
    "read_scan",
    "retarget",
    "skeleton",
    "threads",
    "track",
    "write_pose",
]
