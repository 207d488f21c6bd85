# Checks phrit's USD files with Pixar's own library (usd-core from PyPI): the stage opens with
# phrit's stage metadata, every validator `usdchecker` runs passes (usd-core 25.x and later: the
# UsdValidation registry's validators; older: UsdUtils.ComplianceChecker), and the motion is
# what phrit meant:
#   skin FILE CLIP.json FRAME  - UsdSkel's joint world positions at FRAME are the clip's keypoints
#                                (a two-hand layer, /Hands/RightHand and /Hands/LeftHand, against
#                                a two-hand clip's "hands": {"right": [...], "left": [...]})
#   points FILE FRAME.obj FRAME [LEFT.obj] - the point cache's points at FRAME are the OBJ's
#                                vertices (a two-hand layer: the right hand's against FRAME.obj,
#                                the left's against LEFT.obj)
#   still FILE                 - opens and passes the checks (a pose)
# Prints "usd OK ..." and exits 0, or exits non-zero saying what is wrong.
import json
import sys

from pxr import Usd, UsdGeom, UsdSkel, UsdUtils

try:
    from pxr import UsdValidation
except ImportError:
    UsdValidation = None

mode, path = sys.argv[1], sys.argv[2]
stage = Usd.Stage.Open(path)
if stage is None:
    sys.exit(f"FAIL {path}: usd-core cannot open it")
top = str(stage.GetDefaultPrim().GetPath())
assert top in ("/Hand", "/Hands"), f"defaultPrim is {top}, not /Hand or /Hands"
if top == "/Hand":
    hands = [("/Hand", None)]
else:
    hands = [(str(p.GetPath()), p.GetName()[:-len("Hand")].lower()) for p in stage.GetDefaultPrim().GetChildren()]
    assert sorted(side for _, side in hands) == ["left", "right"], f"the hands under /Hands: {hands}"
assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y, "upAxis is not Y"
assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0, "metersPerUnit is not 1"
if UsdValidation is not None:
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    errors = UsdValidation.ValidationContext(validators).Validate(stage)
    problems = [f"{e.GetName()}: {e.GetMessage()}" for e in errors]
    checks = f"{len(validators)} validators"
else:
    checker = UsdUtils.ComplianceChecker(arkit=path.endswith(".usdz"), skipARKitRootLayerCheck=False,
                                         rootPackageOnly=False, skipVariants=False, verbose=False)
    checker.CheckCompliance(path)
    problems = list(checker.GetErrors()) + list(checker.GetFailedChecks())
    checks = "the compliance checker"
if problems:
    sys.exit(f"FAIL {path}: usdchecker: " + "; ".join(problems))

FINGERS = ["thumb", "index", "middle", "ring", "pinky"]


def keypoint(joint_path):
    name = joint_path.split("/")[-1]
    if name == "wrist":
        return 0
    return 1 + 4 * FINGERS.index(name[:-1]) + int(name[-1]) - 1


if mode == "skin":
    clip, frame = json.load(open(sys.argv[3])), int(sys.argv[4])
    fps = stage.GetTimeCodesPerSecond()
    time = Usd.TimeCode(frame * fps / clip.get("fps", 30))
    worst, joints = 0.0, 0
    for prim, side in hands:
        frames = clip["frames"] if side is None else clip["hands"][side]
        kp = frames[frame]["keypoints"]
        root = UsdSkel.Root(stage.GetPrimAtPath(prim))
        cache = UsdSkel.Cache()
        cache.Populate(root, Usd.PrimDefaultPredicate)
        query = cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath(prim + "/Skeleton")))
        world = query.ComputeJointWorldTransforms(UsdGeom.XformCache(time))
        for j, m in zip(query.GetJointOrder(), world):
            p, q = m.ExtractTranslation(), kp[keypoint(str(j))]
            worst = max(worst, max(abs(p[i] - q[i]) for i in range(3)))
        joints += len(world)
        binding = UsdSkel.BindingAPI(stage.GetPrimAtPath(prim + "/Mesh"))
        assert binding.GetSkeletonRel().GetTargets(), f"{prim}: the mesh is not bound to the skeleton"
    if worst > 1e-4:
        sys.exit(f"FAIL {path}: UsdSkel's joints at frame {frame} are {worst * 1000:.3f} mm off the clip's keypoints")
    print(f"usd OK {path}: {len(hands)} hand(s), {joints} joints at frame {frame} within {worst * 1000:.4f} mm of the clip; {checks} pass (usd-core {Usd.GetVersion()})")
elif mode == "points":
    frame = int(sys.argv[4])
    objs = {None: sys.argv[3], "right": sys.argv[3], "left": sys.argv[5] if len(sys.argv) > 5 else None}
    worst, points = 0.0, 0
    for prim, side in hands:
        verts = [list(map(float, l.split()[1:4])) for l in open(objs[side]) if l.startswith("v ")]
        mesh = UsdGeom.Mesh(stage.GetPrimAtPath(prim + "/Mesh"))
        pts = mesh.GetPointsAttr().Get(Usd.TimeCode(frame))
        if len(pts) != len(verts):
            sys.exit(f"FAIL {path}: {prim} has {len(pts)} points, its OBJ {len(verts)} vertices")
        worst = max([worst] + [max(abs(p[i] - v[i]) for i in range(3)) for p, v in zip(pts, verts)])
        points += len(pts)
    if worst > 1e-4:
        sys.exit(f"FAIL {path}: the points at frame {frame} are {worst * 1000:.3f} mm off the OBJ's")
    print(f"usd OK {path}: {len(hands)} hand(s), {points} points at frame {frame} within {worst * 1000:.4f} mm of the OBJ; {checks} pass (usd-core {Usd.GetVersion()})")
else:
    print(f"usd OK {path}: {len(hands)} hand(s), opens and passes {checks} (usd-core {Usd.GetVersion()})")
