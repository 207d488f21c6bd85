"""The Python package against the crate's CLI and against itself."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import phrit
from conftest import RES, read_glb

DATA = Path(__file__).parent / "data"


def mirror(p):
    return p * np.array([-1.0, 1.0, 1.0], dtype=p.dtype)


# --- Shapes and dtypes


def test_pose_shapes_and_dtypes(model, fist):
    p = model.pose(fist, resolution=RES)
    v = p.vertices
    assert v.ndim == 2 and v.shape[1] == 3 and v.dtype == np.float32
    assert p.normals.shape == v.shape and p.normals.dtype == np.float32
    assert np.allclose(np.linalg.norm(p.normals, axis=1), 1.0, atol=1e-4)
    assert p.faces.ndim == 2 and p.faces.shape[1] == 3 and p.faces.dtype == np.int64
    assert p.faces.min() == 0 and p.faces.max() == len(v) - 1
    assert p.uv.shape == (len(v), 2) and p.uv.dtype == np.float32
    assert p.hand == "right"
    # Any float dtype, lists too, give the same vertices.
    for kp in (fist.astype(np.float64), fist.astype(np.float16).astype(np.float32), fist.tolist()):
        q = model.pose(kp, resolution=RES).vertices
        assert q.shape == v.shape
    assert np.array_equal(model.pose(fist.astype(np.float64), resolution=RES).vertices, v)
    # The hand spans a plausible size (metres).
    assert 0.1 < np.ptp(v, axis=0).max() < 0.3


def test_units_and_order(model, fist):
    base = model.pose(fist, resolution=RES).vertices
    assert np.allclose(model.pose(fist * 100.0, resolution=RES, units="cm").vertices, base, atol=1e-6)
    # mano order: the same points permuted give the same hand.
    mano = phrit.read_keypoints(DATA / "fist.json")["keypoints"][0]
    path = DATA.parent / "_tmp_mano.json"
    try:
        phrit.write_pose(path, mano, order="mano")
        text = json.loads(path.read_text())
        kp_mano = np.array(text["keypoints"], dtype=np.float64)
        assert text["order"] == "mano"
        assert np.allclose(model.pose(kp_mano, order="mano", resolution=RES).vertices, base, atol=1e-6)
    finally:
        path.unlink(missing_ok=True)


# --- Agreement with the CLI (`phrit pose` writes the same vertices)


@pytest.mark.parametrize(
    "file,hand,args,kwargs",
    [
        ("fist.json", "right", [], {}),
        ("pinch-left.json", "left", ["--identity", "3"], {"identity": 3}),
        ("fist.json", "right", ["--resolution", "64"], {"resolution": 64}),
        ("fist.json", "right", ["--template-resolution"], {"resolution": None}),
        ("fist.json", "right", ["--lbs"], {"lbs": True}),
    ],
)
def test_cli_agreement(cli, model, tmp_path, file, hand, args, kwargs):
    out = tmp_path / "cli.glb"
    cli("pose", "--keypoints", DATA / file, "--out", out, *args)
    g = read_glb(out)
    kp = phrit.read_keypoints(DATA / file)["keypoints"][0]
    m = phrit.Model.lbs() if kwargs.get("lbs") else model
    gamma = model.identity(kwargs["identity"]) if "identity" in kwargs else None
    res = kwargs.get("resolution", 160)
    p = m.pose(kp, hand=hand, gamma=gamma, resolution=res)
    assert g["vertices"].shape == p.vertices.shape
    assert np.abs(g["vertices"] - p.vertices).max() <= 1e-6
    assert np.array_equal(g["faces"], p.faces)
    assert np.abs(g["normals"] - p.normals).max() <= 1e-5
    if g["uv"] is not None:
        assert np.abs(g["uv"] - p.uv).max() <= 1e-6


@pytest.mark.parametrize(
    "file,hand,args",
    [("fist.json", "right", ["--skinned"]), ("pinch-left.json", "left", ["--skinned", "--identity", "2"]), ("fist.json", "right", ["--lbs", "--skinned"])],
)
def test_cli_skinned_export_is_the_same_file(cli, model, tmp_path, file, hand, args):
    cli("pose", "--keypoints", DATA / file, "--out", tmp_path / "cli.glb", *args)
    kp = phrit.read_keypoints(DATA / file)["keypoints"][0]
    m = phrit.Model.lbs() if "--lbs" in args else model
    gamma = model.identity(2) if "--identity" in args else None
    files = m.export(tmp_path / "py.glb", kp, hand=hand, gamma=gamma, skinned=True)
    assert [Path(f).name for f in files] == ["py.glb"]
    assert (tmp_path / "py.glb").read_bytes() == (tmp_path / "cli.glb").read_bytes()


def test_cli_usd_export_is_the_same_file(cli, model, tmp_path):
    kp = phrit.read_keypoints(DATA / "fist.json")["keypoints"][0]
    # The same file name in two folders: a .usdz holds its layer under the file's own stem.
    (tmp_path / "cli").mkdir()
    (tmp_path / "py").mkdir()
    for name in ["hand.usda", "hand.usdc", "hand.usdz"]:
        cli("pose", "--keypoints", DATA / "fist.json", "--out", tmp_path / "cli" / name, "--skinned")
        files = model.export(tmp_path / "py" / name, kp, skinned=True)
        assert [Path(f).name for f in files] == [name]
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    assert (tmp_path / "py" / "hand.usdc").read_bytes().startswith(b"PXR-USDC")


def test_cli_preset_keypoints(cli, tmp_path):
    for name, hand in [("rest", "right"), ("ok", "left")]:
        out = tmp_path / "t.json"
        args = [] if name == "rest" else ["--preset", name]
        cli("template", "--out", out, "--hand", hand, *args)
        assert np.abs(phrit.read_keypoints(out)["keypoints"][0] - phrit.preset(name, hand)).max() <= 1e-6


def test_cli_skeleton(cli, fist):
    s = phrit.skeleton(fist)
    j = json.loads(cli("skeleton", "--keypoints", DATA / "fist.json"))
    for p, part in enumerate(j["parts"]):
        m = s["lcs"][p]
        assert np.allclose(m[:3, 3], part["origin"], atol=1e-6)
        assert np.allclose(m[:3, 0], part["x_axis"], atol=1e-6)
        assert np.allclose(m[:3, 2], part["z_axis"], atol=1e-6)
        assert np.allclose(s["theta"][p], part["theta"], atol=1e-6)
    assert np.allclose(s["bone_lengths"], [b["length"] for b in j["bones"]], atol=1e-7)
    assert np.allclose(s["flexion"], [b["flexion"] for b in j["bones"]], atol=1e-6)


# --- Batches, left hands, shape codes


def test_batch_equals_loop(model, fist):
    rng = np.random.default_rng(1)
    batch = fist[None] + rng.normal(0, 0.002, (5, 21, 3)).astype(np.float32)
    b = model.pose(batch, resolution=RES)
    assert b.vertices.shape[0] == 5 and b.vertices.ndim == 3
    for i in range(5):
        one = model.pose(batch[i], resolution=RES)
        assert np.array_equal(b.vertices[i], one.vertices)
        assert np.array_equal(b.normals[i], one.normals)
    # One code per frame.
    codes = np.stack([model.identity(i) for i in range(5)])
    bc = model.pose(batch, gamma=codes, resolution=RES)
    for i in range(5):
        assert np.array_equal(bc.vertices[i], model.pose(batch[i], gamma=codes[i], resolution=RES).vertices)


def test_left_hand_is_the_mirror(model, fist):
    r = model.pose(fist, resolution=RES)
    l = model.pose(mirror(fist), hand="left", resolution=RES)
    assert l.hand == "left"
    assert np.allclose(l.vertices, mirror(r.vertices), atol=1e-6)
    # Mirroring flips the winding, so the faces are reversed.
    assert np.array_equal(l.faces, r.faces[:, [0, 2, 1]])
    sr, sl = phrit.skeleton(fist), phrit.skeleton(mirror(fist), hand="left")
    assert np.allclose(sr["bone_lengths"], sl["bone_lengths"], atol=1e-7)
    assert np.allclose(sr["flexion"], sl["flexion"], atol=1e-5)


def test_shape_codes(model, fist):
    d = model.latent
    mean = model.mean_gamma()
    assert mean.shape == (d,) and mean.dtype == np.float32 and d > 0
    assert model.identities > 1
    a, b = model.identity(0), model.identity(1)
    assert a.shape == (d,) and not np.allclose(a, b)
    space = model.shape_space()
    assert space["directions"].shape[1] == d and np.all(space["sigma"] > 0)
    assert np.allclose(model.shape([]), space["mean"])
    s = model.shape([1.0, -0.5])
    expect = space["mean"] + space["sigma"][0] * space["directions"][0] - 0.5 * space["sigma"][1] * space["directions"][1]
    assert np.allclose(s, expect, atol=1e-5)
    v0 = model.pose(fist, resolution=RES).vertices
    v1 = model.pose(fist, gamma=model.shape([2.0]), resolution=RES).vertices
    assert np.abs(v1 - v0).max() > 1e-4  # the shape code moves the surface
    assert np.array_equal(model.pose(fist, gamma=mean, resolution=RES).vertices, v0)
    with pytest.raises(phrit.InputError, match="identity"):
        model.identity(10_000)
    with pytest.raises(phrit.InputError):
        model.shape(np.zeros(1000))


# --- Skeleton, files, export


def test_skeleton(fist):
    s = phrit.skeleton(fist)
    lcs = s["lcs"]
    assert lcs.shape == (16, 4, 4)
    assert np.allclose(lcs[:, 3], [0, 0, 0, 1])
    r = lcs[:, :3, :3]
    assert np.allclose(r @ r.transpose(0, 2, 1), np.eye(3), atol=1e-5)
    assert len(s["theta"]) == 16 and all(t.ndim == 1 for t in s["theta"])
    assert s["bone_lengths"].shape == (20,) and np.all(s["bone_lengths"] > 0.005)
    # The wrist → thumb CMC bone is the first bone.
    assert np.isclose(s["bone_lengths"][0], np.linalg.norm(fist[1] - fist[0]), atol=1e-6)
    assert s["flexion"].shape == (20,) and s["quaternions"].shape == (20, 4)
    assert np.allclose(np.linalg.norm(s["quaternions"], axis=1), 1.0, atol=1e-5)
    b = phrit.skeleton(np.stack([fist, fist]))
    assert b["lcs"].shape == (2, 16, 4, 4) and np.array_equal(b["lcs"][1], lcs)


def test_read_write_roundtrip(tmp_path, fist):
    rng = np.random.default_rng(2)
    seq = fist[None] + rng.normal(0, 0.001, (4, 21, 3)).astype(np.float32)
    for name in ["seq.json", "seq.npz", "seq.npy"]:
        phrit.write_pose(tmp_path / name, seq, hand="left", fps=30.0 if name != "seq.npy" else None)
        r = phrit.read_keypoints(tmp_path / name, hand="left")
        assert r["format"] == "phrit" and r["frames"] == 4
        assert r["keypoints"].shape == (4, 21, 3)
        assert np.allclose(r["keypoints"], seq, atol=1e-6)
        if name != "seq.npy":
            assert r["fps"] == 30.0 and r["hand"] == "left"
    phrit.write_pose(tmp_path / "one.json", fist, units="cm", order="biomech")
    text = json.loads((tmp_path / "one.json").read_text())
    assert text["units"] == "cm" and text["order"] == "biomech"
    assert np.allclose(phrit.read_keypoints(tmp_path / "one.json")["keypoints"][0], fist, atol=1e-6)


def test_read_other_formats(tmp_path, fist):
    # A FreiHAND xyz file (a list of 21×3 frames, metres) is detected and read.
    (tmp_path / "training_xyz.json").write_text(json.dumps([fist.tolist(), fist.tolist()]))
    r = phrit.read_keypoints(tmp_path / "training_xyz.json")
    assert r["format"] == "freihand" and r["keypoints"].shape == (2, 21, 3)
    assert np.allclose(r["keypoints"][1], fist, atol=1e-6)
    r = phrit.read_keypoints(tmp_path / "training_xyz.json", format="freihand")
    assert r["format"] == "freihand"


def test_mediapipe_labels_say_how_handedness_is_meant(tmp_path, fist):
    # A MediaPipe Tasks result (JS form) with one hand labelled Right.
    pts = [{"x": float(p[0]), "y": float(p[1]), "z": float(p[2])} for p in fist]
    doc = {"worldLandmarks": [pts], "handednesses": [[{"score": 0.9, "categoryName": "Right"}]]}
    (tmp_path / "mp.json").write_text(json.dumps(doc))
    assert phrit.read_keypoints(tmp_path / "mp.json")["hand"] == "right"
    assert phrit.read_keypoints(tmp_path / "mp.json", mediapipe_labels="subject")["hand"] == "right"
    r = phrit.read_keypoints(tmp_path / "mp.json", mediapipe_labels="mirrored")
    assert r["format"] == "mediapipe" and r["hand"] == "left"
    with pytest.raises(phrit.InputError, match="mediapipe_labels"):
        phrit.read_keypoints(tmp_path / "mp.json", mediapipe_labels="sideways")


def test_strict_refuses_a_hand_read_in_the_wrong_order(tmp_path):
    kp = phrit.preset("rest")
    pose = {"order": "mano", "units": "m", "hand": "right", "keypoints": kp.tolist()}
    (tmp_path / "mano.json").write_text(json.dumps(pose))
    r = phrit.read_keypoints(tmp_path / "mano.json")
    assert any("does not look like a hand" in n for n in r["notes"])
    with pytest.raises(phrit.InputError, match="does not look like a hand"):
        phrit.read_keypoints(tmp_path / "mano.json", strict=True)
    pose["order"] = "mediapipe"
    (tmp_path / "ok.json").write_text(json.dumps(pose))
    assert phrit.read_keypoints(tmp_path / "ok.json", strict=True)["hand"] == "right"


def test_export(tmp_path, model, fist):
    p = model.pose(fist, resolution=RES)
    files = phrit.export(tmp_path / "hand.glb", p.vertices, p.faces, uv=p.uv)
    assert [Path(f) for f in files] == [tmp_path / "hand.glb"]
    g = read_glb(tmp_path / "hand.glb")
    assert np.array_equal(g["vertices"], p.vertices) and np.array_equal(g["faces"], p.faces)
    files = phrit.export(tmp_path / "hand.obj", p.vertices, p.faces)
    assert (tmp_path / "hand.obj").stat().st_size > 1000
    lines = [l for l in (tmp_path / "hand.obj").read_text().splitlines() if l.startswith("v ")]
    assert len(lines) == len(p.vertices)
    with pytest.raises(phrit.InputError, match="faces"):
        phrit.export(tmp_path / "bad.glb", p.vertices, p.faces + len(p.vertices))
    with pytest.raises(phrit.InputError, match="unknown output format"):
        phrit.export(tmp_path / "bad.xyz", p.vertices, p.faces)
    with pytest.raises(phrit.MissingFileError):
        phrit.export(tmp_path / "t.glb", p.vertices, p.faces, uv=p.uv, texture=tmp_path / "none.png")
    assert not (tmp_path / "bad.glb").exists() and not (tmp_path / "t.glb").exists()


# --- Bad input raises (and never crashes)


def test_bad_input(model, fist, tmp_path):
    bad = fist.copy()
    bad[3, 1] = np.nan
    for call in (lambda k: model.pose(k, resolution=RES), phrit.skeleton):
        with pytest.raises(phrit.InputError, match="non-finite"):
            call(bad)
        with pytest.raises(ValueError):
            call(bad)
        with pytest.raises(phrit.InputError, match="shape"):
            call(fist[:20])
        with pytest.raises(phrit.InputError, match="shape"):
            call(np.zeros((2, 3, 21, 3)))
        with pytest.raises(phrit.InputError):
            call(np.array([["a"] * 3] * 21))
        with pytest.raises(phrit.InputError):
            call(np.array([[object()] * 3] * 21, dtype=object))
        with pytest.raises(phrit.InputError, match="scale"):
            call(fist * 100)  # centimetres passed as metres
    batch = np.stack([fist, bad])
    with pytest.raises(phrit.InputError, match=r"keypoints\[1\]"):
        model.pose(batch, resolution=RES)
    with pytest.raises(phrit.InputError, match="hand"):
        model.pose(fist, hand="middle")
    with pytest.raises(phrit.InputError, match="units"):
        model.pose(fist, units="inch")
    with pytest.raises(phrit.InputError, match="shape code|gamma"):
        model.pose(fist, gamma=np.zeros(3), resolution=RES)
    with pytest.raises(phrit.InputError, match="non-finite"):
        model.pose(fist, gamma=np.full(model.latent, np.inf), resolution=RES)
    with pytest.raises(phrit.InputError, match="resolution"):
        model.pose(fist, resolution=4)
    with pytest.raises(phrit.InputError, match="LBS"):
        phrit.Model.lbs().pose(fist, gamma=model.mean_gamma())
    with pytest.raises(phrit.MissingFileError) as e:
        phrit.read_keypoints(tmp_path / "nope.json")
    assert isinstance(e.value, FileNotFoundError) and "nope.json" in str(e.value)
    with pytest.raises(phrit.MissingFileError, match="nope"):
        phrit.Model(tmp_path / "nope")
    (tmp_path / "junk.json").write_text("{not json")
    with pytest.raises(phrit.InputError, match="junk.json"):
        phrit.read_keypoints(tmp_path / "junk.json")
    with pytest.raises(phrit.InputError, match="format"):
        phrit.read_keypoints(tmp_path / "junk.json", format="nosuch")
    with pytest.raises(phrit.Error):
        phrit.write_pose(tmp_path / "missing-dir" / "x" / "p.json", fist)


def test_no_leak_over_1000_calls(model, fist):
    def rss_mb():
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * 4096 / 2**20

    for _ in range(50):
        model.pose(fist, resolution=32)
        phrit.skeleton(fist)
    before = rss_mb()
    for _ in range(1000):
        p = model.pose(fist, resolution=32)
        phrit.skeleton(fist)
        try:
            model.pose(fist[:20])
        except phrit.InputError:
            pass
    del p
    grown = rss_mb() - before
    assert grown < 20, f"RSS grew {grown:.1f} MB over 1000 calls"


# --- Differentiable


def test_pose_vjp_matches_finite_differences(model, fist):
    kp = fist.astype(np.float64)
    g0 = model.mean_gamma().astype(np.float64)
    v = model.pose(kp, resolution=RES).vertices
    rng = np.random.default_rng(3)
    grad = rng.standard_normal(v.shape)
    dk, dg = model.pose_vjp(kp, g0, grad, resolution=RES)
    assert dk.shape == (21, 3) and dg.shape == (model.latent,)

    def loss(k, g):
        return float((grad * model.pose(k, gamma=g, resolution=RES).vertices.astype(np.float64)).sum())

    num, ana = [], []
    for j, a in [(0, 0), (0, 2), (4, 1), (8, 2), (12, 0), (16, 1), (20, 1), (5, 0)]:
        h = 1e-3
        kp_p, kp_m = kp.copy(), kp.copy()
        kp_p[j, a] += h
        kp_m[j, a] -= h
        num.append((loss(kp_p, g0) - loss(kp_m, g0)) / (2 * h))
        ana.append(dk[j, a])
    num, ana = np.array(num), np.array(ana)
    assert np.linalg.norm(num - ana) <= 0.02 * np.linalg.norm(num), (num, ana)
    num, ana = [], []
    for i in [0, 5, 40, 77, 127]:
        h = 1e-2
        gp, gm = g0.copy(), g0.copy()
        gp[i] += h
        gm[i] -= h
        num.append((loss(kp, gp) - loss(kp, gm)) / (2 * h))
        ana.append(dg[i])
    num, ana = np.array(num), np.array(ana)
    assert np.linalg.norm(num - ana) <= 0.02 * np.linalg.norm(num), (num, ana)


def test_pose_vjp_left_batch_and_units(model, fist):
    left = mirror(fist).astype(np.float64)
    g0 = model.mean_gamma()
    v = model.pose(left, hand="left", resolution=RES).vertices
    rng = np.random.default_rng(4)
    grad = rng.standard_normal(v.shape)
    dk, _ = model.pose_vjp(left, g0, grad, hand="left", resolution=RES)

    def loss(k):
        return float((grad * model.pose(k, hand="left", resolution=RES).vertices.astype(np.float64)).sum())

    h, j, a = 1e-3, 8, 0
    kp_p, kp_m = left.copy(), left.copy()
    kp_p[j, a] += h
    kp_m[j, a] -= h
    num = (loss(kp_p) - loss(kp_m)) / (2 * h)
    assert abs(num - dk[j, a]) <= 0.03 * abs(num) + 1e-2, (num, dk[j, a])
    # A batch is the frames' VJPs; one shared code gets their sum.
    dkb, dgb = model.pose_vjp(np.stack([left, left]), g0, np.stack([grad, 2 * grad]), hand="left", resolution=RES)
    assert np.allclose(dkb[0], dk, rtol=1e-4, atol=1e-4) and np.allclose(dkb[1], 2 * dk, rtol=1e-4, atol=1e-3)
    _, dg1 = model.pose_vjp(left, g0, grad, hand="left", resolution=RES)
    assert np.allclose(dgb, 3 * dg1, rtol=1e-3, atol=1e-4)
    # Centimetres: the gradient per centimetre is a hundredth of the gradient per metre.
    dkc, _ = model.pose_vjp(left * 100, g0, grad, hand="left", resolution=RES, units="cm")
    assert np.allclose(dkc, dk / 100, rtol=1e-4, atol=1e-5)
    # Another joint order: the gradient rows follow the keypoints' rows.
    mano_path = DATA.parent / "_tmp_vjp_mano.json"
    try:
        phrit.write_pose(mano_path, left, hand="left", order="mano")
        kp_mano = np.array(json.loads(mano_path.read_text())["keypoints"], dtype=np.float64)
    finally:
        mano_path.unlink(missing_ok=True)
    perm = [int(np.argmin(np.linalg.norm(left - k, axis=1))) for k in kp_mano]
    assert sorted(perm) == list(range(21))
    dkm, _ = model.pose_vjp(kp_mano, g0, grad, hand="left", resolution=RES, order="mano")
    assert np.allclose(dkm, dk[perm], rtol=1e-3, atol=1e-3)
    with pytest.raises(phrit.InputError, match="grad_vertices"):
        model.pose_vjp(left, g0, grad[:-1], hand="left", resolution=RES)


# --- Fitting


def test_fit_small_synthetic_scan(model):
    # The scan: the model's own surface at a known pose and identity, subsampled.
    truth = phrit.preset("ok")
    code = model.identity(2)
    scan = model.pose(truth, gamma=code, resolution=64)
    rng = np.random.default_rng(5)
    pick = rng.choice(len(scan.vertices), 3000, replace=False)
    pts, nrm = scan.vertices[pick], scan.normals[pick]
    # From a given starting pose (the rest pose).
    start = phrit.preset("rest")
    r = model.fit(pts, normals=nrm, keypoints=start, iterations=60, resolution=64, fit_resolution=32)
    assert r["keypoints"].shape == (21, 3) and r["gamma"].shape == (model.latent,)
    assert isinstance(r["posed"], phrit.Posed) and r["posed"].vertices.shape[1] == 3
    assert r["hypothesis"] == "keypoints" and r["iterations"] == 60
    assert r["scores"]["v2s_scan_to_fit_mm"] < 3.0, r["scores"]
    err = np.linalg.norm(r["keypoints"] - truth, axis=1).mean() * 1e3
    before = np.linalg.norm(start - truth, axis=1).mean() * 1e3
    assert err < 0.5 * before, (err, before)
    # With no keypoints, as `phrit fit` by default: orientation, scale and pose from the cloud.
    r = model.fit(pts, normals=nrm, iterations=60, resolution=64, fit_resolution=32)
    assert r["scores"]["v2s_scan_to_fit_mm"] < 1.0, r["scores"]
    assert np.linalg.norm(r["keypoints"] - truth, axis=1).mean() * 1e3 < 3.0
    # The fitted mesh is the model posed at the fitted keypoints and code.
    again = model.pose(r["keypoints"], gamma=r["gamma"], resolution=64)
    assert np.array_equal(again.vertices, r["posed"].vertices)
    with pytest.raises(phrit.InputError):
        model.fit(pts[:3])
    with pytest.raises(phrit.InputError, match="points"):
        model.fit(np.full((100, 3), np.nan))


# --- Errors are the documented classes


def test_error_classes():
    assert issubclass(phrit.InputError, phrit.Error) and issubclass(phrit.InputError, ValueError)
    assert issubclass(phrit.MissingFileError, FileNotFoundError)
    assert issubclass(phrit.FileError, OSError)
    assert phrit.Error.__module__ == "phrit"
    assert "keypoints" in (phrit.Model.pose.__doc__ or "")


def test_readme_example_runs(tmp_path, monkeypatch):
    readme = (Path(__file__).parents[2] / "README.md").read_text()
    block = readme.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)
    scope = {}
    exec(compile(block, "README.md", "exec"), scope)
    assert scope["hand"].vertices.shape[1] == 3 and scope["batch"].vertices.shape[0] == 2
    assert scope["lcs"].shape == (16, 4, 4) and scope["dk"].shape == (21, 3)
    assert (tmp_path / "ok.glb").stat().st_size > 10_000


def test_animate_matches_the_cli(cli, model, tmp_path):
    seq = tmp_path / "clip.json"
    cli("sequence", "demo", "--out", seq, "--frames", "12")
    kp = phrit.read_keypoints(seq)["keypoints"]
    assert kp.shape == (12, 21, 3)
    lbs = phrit.Model.lbs()
    for name, m, args in [("clip.bvh", lbs, []), ("skin.glb", lbs, ["--lbs"]), ("skin.usdc", lbs, ["--lbs"])]:
        cli("animate", "--sequence", seq, "--out", tmp_path / ("cli-" + name), *args)
        s = m.animate(tmp_path / ("py-" + name), kp, fps=30.0)
        assert s["frames"] == 12 and s["fps"] == pytest.approx(30.0)
        assert (tmp_path / ("py-" + name)).read_bytes() == (tmp_path / ("cli-" + name)).read_bytes(), name
    s = model.animate(tmp_path / "morph.glb", kp, mode="morph", resolution=None)
    assert s["frames"] == 12 and s["vertices"] > 1000
    s = model.animate(tmp_path / "cache.pc2", kp, resolution=None, smooth="none")
    assert [Path(f).suffix for f in s["files"]] == [".pc2", ".mtl", ".obj"]
    with pytest.raises(phrit.InputError, match="unknown animation format"):
        model.animate(tmp_path / "x.fbx", kp)
    with pytest.raises(phrit.InputError, match="mode"):
        model.animate(tmp_path / "x.glb", kp, mode="bones")
    bad = kp.copy()
    bad[4, 8] = np.nan
    with pytest.raises(phrit.InputError):
        model.animate(tmp_path / "y.glb", bad)
    assert not (tmp_path / "x.glb").exists() and not (tmp_path / "y.glb").exists()


PHOTOS = Path(__file__).resolve().parents[2] / "tests" / "data" / "detector"


def test_detect_matches_mediapipe_and_the_cli(cli, tmp_path):
    ref = json.loads((PHOTOS / "reference.json").read_text())
    entry = next(e for e in ref["images"] if len(e["hands"]) == 2)
    image = phrit.read_image(PHOTOS / entry["image"])
    assert image.shape == (entry["height"], entry["width"], 3) and image.dtype == np.uint8
    hands = phrit.detect(image)
    assert len(hands) == 2
    for ours, theirs in zip(hands, entry["hands"]):
        # MediaPipe's labels assume a mirrored image; phrit's are the subject's hand.
        assert ours["hand"] == ("right" if theirs["label"] == "Left" else "left")
        assert ours["keypoints"].shape == (21, 2) and ours["world"].shape == (21, 3)
        d = np.linalg.norm(ours["keypoints"] - np.array(theirs["landmarks"])[:, :2], axis=1)
        assert np.median(d) * 640 / max(image.shape[:2]) < 2.0
    out = tmp_path / "hands.json"
    cli("detect", PHOTOS / entry["image"], "--out", out)
    doc = json.loads(out.read_text())
    for ours, theirs in zip(hands, doc["hands"]):
        np.testing.assert_allclose(ours["keypoints"], theirs["keypoints"], atol=1e-3)
    with pytest.raises(phrit.InputError):
        phrit.detect(np.zeros((4, 4), np.uint8))
    assert phrit.detect(np.zeros((1, 1, 3), np.uint8)) == []


def test_fit_image_fits_every_hand_like_the_cli(cli, tmp_path):
    photo = PHOTOS / "call_17d804b5-7118-462d-8191-58d764f591b8.jpg"
    image = phrit.read_image(photo)
    model = phrit.Model.lbs()
    hands = model.fit_image(image)
    assert sorted(h["hand"] for h in hands) == ["left", "right"]
    out = tmp_path / "hands.glb"
    cli("fit", "--image", photo, "--out", out, "--lbs")
    pose = json.loads((tmp_path / "hands.pose.json").read_text())
    for h in hands:
        assert h["keypoints3d"].shape == (21, 3) and h["mean_reprojection_px"] < 10.0
        assert 0.2 < h["keypoints3d"][0, 2] < 3.0
        # The same fit as `phrit fit --image`.
        theirs = np.array(pose["hands"][h["hand"]][0]["keypoints"])
        assert np.abs(h["keypoints3d"] - theirs).max() < 1e-4
        assert h["posed"].vertices.shape[1] == 3
    # A camera as a dict; one side only.
    k = {"fx": 500.0, "fy": 500.0, "cx": image.shape[1] / 2, "cy": image.shape[0] / 2}
    (left,) = model.fit_image(image, camera=k, hand="left")
    assert left["hand"] == "left"
    with pytest.raises(phrit.InputError):
        model.fit_image(np.zeros((64, 64, 3), np.uint8))  # no hand


def test_a_box_finds_the_hand_the_palm_detector_misses(cli, tmp_path):
    # InterHand2.6M's grey thumb-up close-up: no palm found, but the hand is in its box.
    photo = PHOTOS.parent / "photos3d" / "image2017.jpg"
    image = phrit.read_image(photo)
    assert phrit.detect(image) == []
    with pytest.raises(phrit.InputError, match="boxes="):
        phrit.Model.lbs().fit_image(image)
    box = (162.0, 43.0, 238.0, 197.0)
    (hand,) = phrit.detect(image, boxes=[box])
    assert hand["hand"] == "right" and hand["keypoints"].shape == (21, 2)
    lo, hi = hand["keypoints"].min(axis=0), hand["keypoints"].max(axis=0)
    assert (lo > np.array(box[:2]) - 40).all() and (hi < np.array(box[2:]) + 40).all()
    model = phrit.Model.lbs()
    (fitted,) = model.fit_image(image, boxes=[box])
    out = tmp_path / "hand.glb"
    cli("fit", "--image", photo, "--box", ",".join(map(str, box)), "--out", out, "--lbs")
    pose = json.loads((tmp_path / "hand.pose.json").read_text())
    theirs = np.array(pose["hands"]["right"][0]["keypoints"])
    assert np.abs(fitted["keypoints3d"] - theirs).max() < 1e-4
    for bad in ([(0, 0, 8, 8)], [(1, 2, 3)], [(0, 0, float("nan"), 9)]):
        with pytest.raises(phrit.InputError):
            phrit.detect(image, boxes=bad)
    with pytest.raises(phrit.InputError):
        model.fit_image(image, boxes=[box, box])  # two right hands
    # A video of the still photo: the hand followed from its box on the first frame.
    video = tmp_path / "still.mp4"
    subprocess.run(
        ["ffmpeg", "-loglevel", "error", "-loop", "1", "-i", str(photo), "-frames:v", "4",
         "-r", "10", "-c:v", "mpeg4", "-q:v", "2", str(video)],
        check=True,
    )
    clip = phrit.track(video, boxes=[box])
    assert list(clip["fitted"]) == ["right"] and clip["fitted"]["right"].all()
    assert clip["hands"]["right"]["keypoints"].shape == (4, 21, 3)
    with pytest.raises(phrit.InputError):
        phrit.track(video, boxes=[(0, 0, 8, 8)])


def _bones(kp):
    # MediaPipe's 20 bones: each finger's chain from the wrist.
    pairs = [(0 if j % 4 == 1 else j - 1, j) for j in range(1, 21)]
    return np.array([np.linalg.norm(kp[b] - kp[a]) for a, b in pairs])


def test_the_hands_own_proportions_bind_the_fit_like_the_cli(cli, tmp_path):
    # The thumb-up's true skeleton (InterHand2.6M's), as a personal model would know it.
    truth = json.loads((PHOTOS.parent / "photos3d" / "truth.json").read_text())
    entry = next(e for e in truth["images"] if e["image"] == "image2017.jpg")
    own = np.array(entry["hands"][0]["keypoints"])
    photo = PHOTOS.parent / "photos3d" / entry["image"]
    image = phrit.read_image(photo)
    box = (162.0, 43.0, 238.0, 197.0)
    camera = entry["camera"]
    model = phrit.Model.lbs()
    (fitted,) = model.fit_image(image, camera=camera, boxes=[box], proportions=own)
    (free,) = model.fit_image(image, camera=camera, boxes=[box])
    # The bones as the fit's skeleton can hold them (its proximal phalanges start where its
    # palm puts the knuckles: a few per cent off), far nearer than the free fit's.
    off = np.abs(_bones(fitted["keypoints3d"]) / _bones(own) - 1)
    free_off = np.abs(_bones(free["keypoints3d"]) / _bones(own) - 1)
    assert off.mean() < 0.02 and off.max() < 0.06 and free_off.mean() > 3 * off.mean()
    assert abs(fitted["keypoints3d"][0, 2] / own[0, 2] - 1) < 0.05
    # The same as `phrit fit --image --box --proportions`.
    phrit.write_pose(tmp_path / "own.json", own, hand="right")
    (tmp_path / "K.json").write_text(json.dumps(camera))
    cli("fit", "--image", photo, "--camera", tmp_path / "K.json", "--box",
        ",".join(map(str, box)), "--proportions", tmp_path / "own.json",
        "--out", tmp_path / "hand.glb", "--lbs")
    pose = json.loads((tmp_path / "hand.pose.json").read_text())
    theirs = np.array(pose["hands"]["right"][0]["keypoints"])
    assert np.abs(fitted["keypoints3d"] - theirs).max() < 1e-4
    # A left hand's keypoints come with their side; bad ones are named.
    mirrored = own * np.array([-1.0, 1.0, 1.0])
    (left_given,) = model.fit_image(image, camera=camera, boxes=[box],
                                    proportions=(mirrored, "left"))
    np.testing.assert_allclose(left_given["keypoints3d"], fitted["keypoints3d"], atol=2e-3)
    # One of each side: the right hand takes the right's, not the other's (here a smaller hand).
    (both,) = model.fit_image(image, camera=camera, boxes=[box],
                              proportions=[(mirrored * 0.8, "left"), (own, "right")])
    np.testing.assert_allclose(both["keypoints3d"], fitted["keypoints3d"], atol=1e-6)
    (other,) = model.fit_image(image, camera=camera, boxes=[box],
                               proportions=[(mirrored * 0.8, "left")])
    assert abs(_bones(other["keypoints3d"]).sum() / _bones(own).sum() - 0.8) < 0.05
    with pytest.raises(phrit.InputError, match="two of the right hand"):
        model.fit_image(image, boxes=[box], proportions=[(own, "right"), (own, "right")])
    for bad in (own[:20], np.full((21, 3), np.nan), np.stack([own, own])):
        with pytest.raises(phrit.InputError, match="proportions"):
            model.fit_image(image, boxes=[box], proportions=bad)
    # And every frame of a video.
    video = tmp_path / "still.mp4"
    subprocess.run(
        ["ffmpeg", "-loglevel", "error", "-loop", "1", "-i", str(photo), "-frames:v", "3",
         "-r", "10", "-c:v", "mpeg4", "-q:v", "2", str(video)],
        check=True,
    )
    clip = phrit.track(video, boxes=[box], proportions=own)
    for frame in clip["hands"]["right"]["keypoints"]:
        assert np.abs(_bones(frame) / _bones(own) - 1).mean() < 0.02
    # One of each side: the right hand's frames take the right's.
    clip = phrit.track(video, boxes=[box], proportions=[(mirrored * 0.8, "left"), (own, "right")])
    for frame in clip["hands"]["right"]["keypoints"]:
        assert np.abs(_bones(frame) / _bones(own) - 1).mean() < 0.02


def test_track_gives_the_cli_clip(cli, tmp_path):
    video = PHOTOS / "pan.mp4"
    clip = phrit.track(video, frames=6, out=tmp_path / "py.json")
    assert clip["frames"] == 6 and "left" in clip["hands"]
    assert clip["fitted"]["left"].shape == (6,) and clip["fitted"]["left"].all()
    cli("track", video, "--frames", "6", "--out", tmp_path / "cli.json")
    a, b = phrit.read_keypoints(tmp_path / "py.json"), phrit.read_keypoints(tmp_path / "cli.json")
    for side in clip["hands"]:
        np.testing.assert_allclose(a["hands"][side]["keypoints"], b["hands"][side]["keypoints"], atol=1e-5)
        np.testing.assert_allclose(clip["hands"][side]["keypoints"], b["hands"][side]["keypoints"], atol=1e-5)
    with pytest.raises(phrit.InputError):
        phrit.track(tmp_path / "py.json")  # not a video


def test_track_reports_progress_and_stops_when_asked():
    video = PHOTOS / "pan.mp4"
    seen = []
    clip = phrit.track(video, frames=6, progress=lambda *a: seen.append(a))
    frames = [a for a in seen if a[0] == "frames"]
    assert frames == [("frames", i, 6) for i in range(1, 7)]
    shape = [a for a in seen if a[0] == "shape"]
    # Every hand of a side seen in 5 frames or more fitted again (here the left's 6).
    assert shape and shape[-1] == ("shape", 6, 6), shape
    assert clip["fitted"]["left"].sum() == 6
    # False stops it: phrit.Error, not a clip.
    with pytest.raises(phrit.Error, match="cancelled"):
        phrit.track(video, frames=6, progress=lambda stage, done, total: done < 3)
    # An exception in the callable comes back as it was raised (as Ctrl-C's would).
    class Stop(Exception):
        pass

    def stop(stage, done, total):
        raise Stop(stage)

    with pytest.raises(Stop, match="frames"):
        phrit.track(video, frames=6, progress=stop)
    with pytest.raises(phrit.InputError, match="callable"):
        phrit.track(video, frames=6, progress=3)


OPENPOSE = Path(__file__).resolve().parents[2] / "tests" / "data" / "formats" / "openpose"


def test_track_lifts_a_keypoint_folder_as_the_cli_does(cli, tmp_path):
    # Nine frames OpenPose itself wrote (2D hands only, no image size): the camera gives it.
    cam = {"fx": 1280, "fy": 1280, "cx": 640, "cy": 360, "width": 1280, "height": 720}
    clip = phrit.track(OPENPOSE, camera=cam, fps=25, out=tmp_path / "py.json")
    assert clip["frames"] == 9 and sorted(clip["hands"]) == ["left", "right"]
    assert clip["fitted"]["left"].all()
    (tmp_path / "K.json").write_text(json.dumps(cam))
    cli("track", OPENPOSE, "--camera", tmp_path / "K.json", "--fps", "25", "--out", tmp_path / "cli.json")
    a, b = phrit.read_keypoints(tmp_path / "py.json"), phrit.read_keypoints(tmp_path / "cli.json")
    for side in ("left", "right"):
        np.testing.assert_allclose(a["hands"][side]["keypoints"], b["hands"][side]["keypoints"], atol=1e-5)
    # Each frame its own shape, as --each-frame-shape: another clip than the one shape's.
    each = phrit.track(OPENPOSE, camera=cam, fps=25, each_frame_shape=True)
    cli("track", OPENPOSE, "--camera", tmp_path / "K.json", "--fps", "25", "--each-frame-shape",
        "--out", tmp_path / "cli_each.json")
    c = phrit.read_keypoints(tmp_path / "cli_each.json")
    np.testing.assert_allclose(each["hands"]["left"]["keypoints"], c["hands"]["left"]["keypoints"], atol=1e-5)
    assert not np.allclose(each["hands"]["left"]["keypoints"], clip["hands"]["left"]["keypoints"], atol=1e-4)
    with pytest.raises(phrit.InputError, match="do not state the image's size"):
        phrit.track(OPENPOSE)
    with pytest.raises(phrit.InputError, match="width"):
        phrit.track(OPENPOSE, camera={"fx": 1280, "fy": 1280, "cx": 640, "cy": 360})
    with pytest.raises(phrit.InputError, match="boxes"):
        phrit.track(OPENPOSE, camera=cam, boxes=[(0, 0, 9, 9)])


def test_a_personal_model_is_a_model(cli, tmp_path):
    # A hand beyond the training set, scanned once, made into a personal model by the CLI.
    cli("data", "synth", "--beyond", "1", "--identities", "2", "--poses", "3", "--points", "8000",
        "--levels", "1", "--seed", "7", "--out", tmp_path / "set")
    cli("data", "export-scan", tmp_path / "set", "i00-p02", "--out", tmp_path / "scan.ply")
    cli("data", "show", tmp_path / "set", "i00-p02", "--out", tmp_path / "scan.glb",
        "--keypoints-out", tmp_path / "scan.pose.json")
    out = tmp_path / "myhand"
    cli("personalise", "--points", tmp_path / "scan.ply", "--keypoints", tmp_path / "scan.pose.json",
        "--out", out, "--steps", "4", "--batch", "256", "--json")
    report = json.loads((out / "personal.json").read_text())
    m = phrit.Model(out)
    assert m.identities == 1
    assert np.abs(np.asarray(m.mean_gamma()) - np.asarray(report["scans"][0]["gamma"])).max() < 1e-6
    p = m.pose(phrit.preset("fist"), resolution=RES)
    assert p.vertices.shape[0] > 1000 and np.isfinite(p.vertices).all()
    # The CLI poses it the same way.
    cli("pose", "--model", out, "--preset", "fist", "--resolution", RES, "--out", tmp_path / "fist.glb")
    assert np.abs(read_glb(tmp_path / "fist.glb")["vertices"] - p.vertices).max() <= 1e-6


RIGS = Path(__file__).resolve().parents[2] / "tests" / "data" / "rigs"


def test_retarget_matches_the_cli(cli, tmp_path):
    seq = tmp_path / "clip.json"
    cli("sequence", "demo", "--out", seq, "--frames", "10")
    kp = phrit.read_keypoints(seq)["keypoints"]
    rig = RIGS / "rigify_human_metarig.glb"
    c = json.loads(cli("retarget", "--sequence", seq, "--rig", rig, "--out", tmp_path / "cli.glb", "--json"))
    r = phrit.retarget(kp, rig, out=tmp_path / "py.glb", bvh=tmp_path / "py.bvh")
    # The CLI cleans the clip up first (one skeleton per clip, smoothing); Python takes the
    # keypoints as given: the same rig, bones and report, each following its own keypoints.
    assert r["found_by"] == c["found_by"] == "names (Rigify)" and r["frames"] == c["frames"] == 10
    assert r["map"] == c["map"]
    assert [p.name for p in map(Path, r["files"])] == ["py.glb", "py.bvh"]
    glb = (tmp_path / "py.glb").read_bytes()
    assert glb[:4] == b"glTF" and len(glb) > (rig.stat().st_size)
    assert r["map"]["right"]["index"] == ["f_index.01.R", "f_index.02.R", "f_index.03.R"]
    assert r["hands"][0]["hand"] == "right" and r["hands"][0]["median_deg"] < 1.0
    assert "f_index.01.R" in (tmp_path / "py.bvh").read_text()
    both = phrit.retarget(kp[0], rig, rig_hands="both", contacts=False)
    assert [h["hand"] for h in both["hands"]] == ["right", "left"]
    assert all(h["worst_deg"] < 0.5 for h in both["hands"])
    with pytest.raises(phrit.InputError, match="no finger bones"):
        phrit.retarget(kp, RIGS / "VRMC_vrm_expressions_isBinary_Overridden.vrm", out=tmp_path / "x.vrm")
    with pytest.raises(phrit.MissingFileError):
        phrit.retarget(kp, tmp_path / "missing.glb")
    with pytest.raises(phrit.InputError, match="rig_hands"):
        phrit.retarget(kp, rig, rig_hands="three")
    assert not (tmp_path / "x.vrm").exists()
