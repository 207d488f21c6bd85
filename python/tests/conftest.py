"""Shared fixtures: the bundled model, keypoints, the `phrit` CLI binary and a GLB reader."""

import json
import os
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

import phrit

# Low resolutions keep the suite fast; `test_cli_agreement` also checks the default 160.
RES = 48


@pytest.fixture(scope="session")
def model():
    return phrit.Model()


@pytest.fixture(scope="session")
def fist():
    return phrit.preset("fist")


def phrit_bin():
    """The `phrit` CLI: $PHRIT_BIN, else one on PATH; None when there is none."""
    b = os.environ.get("PHRIT_BIN") or shutil.which("phrit")
    return b if b and Path(b).exists() else None


@pytest.fixture(scope="session")
def cli():
    b = phrit_bin()
    if b is None:
        if os.environ.get("PHRIT_REQUIRE_CLI"):
            pytest.fail("PHRIT_REQUIRE_CLI is set but no phrit binary was found (set PHRIT_BIN)")
        pytest.skip("no phrit CLI binary (set PHRIT_BIN)")

    def run(*args):
        r = subprocess.run([b, *map(str, args)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        return r.stdout

    return run


def read_glb(path):
    """POSITION, NORMAL, TEXCOORD_0 and indices of a GLB's first primitive."""
    data = Path(path).read_bytes()
    magic, _, _ = struct.unpack_from("<III", data, 0)
    assert magic == 0x46546C67
    jlen, _ = struct.unpack_from("<II", data, 12)
    doc = json.loads(data[20 : 20 + jlen])
    off = 20 + jlen
    blen, _ = struct.unpack_from("<II", data, off)
    binary = data[off + 8 : off + 8 + blen]
    comps = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
    types = {5126: np.float32, 5125: np.uint32, 5123: np.uint16, 5121: np.uint8}

    def accessor(i):
        a = doc["accessors"][i]
        v = doc["bufferViews"][a["bufferView"]]
        n, c = a["count"], comps[a["type"]]
        dt = np.dtype(types[a["componentType"]])
        start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        stride = v.get("byteStride", 0) or dt.itemsize * c
        raw = np.frombuffer(binary, dtype=np.uint8, count=stride * (n - 1) + dt.itemsize * c, offset=start)
        rows = np.lib.stride_tricks.as_strided(raw, shape=(n, dt.itemsize * c), strides=(stride, 1))
        return np.ascontiguousarray(rows).view(dt).reshape(n, c)

    prim = doc["meshes"][0]["primitives"][0]
    attrs = prim["attributes"]
    return {
        "vertices": accessor(attrs["POSITION"]),
        "normals": accessor(attrs["NORMAL"]),
        "uv": accessor(attrs["TEXCOORD_0"]) if "TEXCOORD_0" in attrs else None,
        "faces": accessor(prim["indices"]).reshape(-1, 3).astype(np.int64),
    }
