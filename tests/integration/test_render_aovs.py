"""The render EXR as a compositor reads it (issue 21, docs/COMPOSITING.md): its channels and
types through OpenEXR's own reader, its attributes through exrheader, Z and P against the USD
mesh and camera (usd-core), worldToNDC against the ship's USD position, motion vectors that
predict the next frame and do not depend on the frames rendered with it, the props drawn, and
bad input."""
import json
import shutil
import subprocess

import numpy as np
import OpenEXR
import pytest
from pxr import Gf, Usd, UsdGeom

from conftest import EXAMPLES, render, run

# The wake, small: a coarse ocean and mesh, a small shot with the example's aspect.
WAKE_SMALL = ["--set", "params.ocean.grid=64", "--set", "output.resolution=128",
              "--set", "params.mesh.max_vertices=129", "--set", "params.mesh.margin=10",
              "--set", "output.render_resolution=[320,180]"]


def channels(path):
    """{name: 2-D array} of an EXR, read with OpenEXR's own module."""
    f = OpenEXR.File(str(path), separate_channels=True)
    return {n: np.array(c.pixels) for n, c in f.channels().items()}


@pytest.fixture(scope="module")
def wake(tmp_path_factory):
    out = tmp_path_factory.mktemp("aov_wake") / "wake"
    return render(EXAMPLES / "wake.json", out, "--frames", "1001-1003",
                  "--set", 'output.write=["usd","render","preview"]', *WAKE_SMALL)


def test_every_channel_with_its_type(wake):
    f = OpenEXR.File(str(wake / "render" / "wake.1002.exr"), separate_channels=True)
    types = {n: c.pixels.dtype for n, c in f.channels().items()}
    floats = ["Z", "P.X", "P.Y", "P.Z"] + [f"CryptoObject0{i}.{c}" for i in range(3) for c in "RGBA"]
    halves = (["R", "G", "B", "A", "N.X", "N.Y", "N.Z", "forward.u", "forward.v", "backward.u",
               "backward.v"] + [f"matte_{m}.A" for m in ("water", "foam", "trail_foam", "hull_forms",
                                                       "ripples", "whitecaps", "ship", "sky")])
    assert sorted(types) == sorted(floats + halves)
    for n in floats:
        assert types[n] == np.float32, n
    for n in halves:
        assert types[n] == np.float16, n


def test_exrheader_shows_the_camera_and_the_cryptomatte(wake):
    exrheader = shutil.which("exrheader")
    if not exrheader:
        pytest.skip("exrheader (Debian's openexr) is not installed")
    text = subprocess.run([exrheader, str(wake / "render" / "wake.1002.exr")], capture_output=True,
                          text=True, check=True).stdout
    for attribute in ("worldToCamera (type m44f)", "worldToNDC (type m44f)",
                      "cameraFocalLength (type float): 32", "cameraHorizontalAperture (type float)",
                      "cryptomatte/3ae39a5/name (type string): \"CryptoObject\"",
                      "cryptomatte/3ae39a5/hash (type string): \"MurmurHash3_32\"",
                      "cryptomatte/3ae39a5/conversion (type string): \"uint32_to_float32\"",
                      "cryptomatte/3ae39a5/manifest (type string)", "celwater/skyDepth"):
        assert attribute in text, attribute
    manifest = json.loads(OpenEXR.File(str(wake / "render" / "wake.1002.exr")).header()
                          ["cryptomatte/3ae39a5/manifest"])
    assert set(manifest) == {"/World/FX/Water", "/World/Ship", "/World/Lights/Sky"}


def usd_camera(stage, frame):
    return UsdGeom.Camera(stage.GetPrimAtPath("/World/Cameras/ShotCam")).GetCamera(frame)


def ray_mesh(origin, direction, points, tris):
    """Nearest hit of one ray with triangles (Moller-Trumbore, vectorised): distance or None."""
    a, b, c = points[tris[:, 0]], points[tris[:, 1]], points[tris[:, 2]]
    e1, e2 = b - a, c - a
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - a
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return float(t[hit].min()) if hit.any() else None


def test_depth_and_position_are_the_usd_mesh_seen_through_the_usd_camera(wake):
    frame = 1002
    ch = channels(wake / "render" / f"wake.{frame}.exr")
    stage = Usd.Stage.Open(str(wake / "wake.usda"))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/FX/Water/Geom/WaterSurface"))
    points = np.array(mesh.GetPointsAttr().Get(frame), dtype=np.float64)
    counts = np.array(mesh.GetFaceVertexCountsAttr().Get())
    idx = np.array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 4)
    assert (counts == 4).all()
    tris = np.concatenate([idx[:, [0, 1, 2]], idx[:, [0, 2, 3]]])
    cam = usd_camera(stage, frame)
    frustum = cam.frustum
    eye = np.array(frustum.GetPosition())
    view = np.array(frustum.ComputeViewDirection())
    h, w = ch["Z"].shape
    water = ch["matte_water.A"]
    # Pixels wholly on the water, away from its edges, spread over the frame.
    inner = (water == 1.0)
    inner[1:-1, 1:-1] &= (water[:-2, 1:-1] == 1) & (water[2:, 1:-1] == 1) & (water[1:-1, :-2] == 1) & (water[1:-1, 2:] == 1)
    ys, xs = np.nonzero(inner)
    assert len(ys) > 1000
    pick = np.linspace(0, len(ys) - 1, 24).astype(int)
    m = np.array(OpenEXR.File(str(wake / "render" / f"wake.{frame}.exr")).header()["worldToNDC"],
                 dtype=np.float64).reshape(4, 4)
    checked = 0
    for y, x in zip(ys[pick], xs[pick]):
        p = np.array([ch["P.X"][y, x], ch["P.Y"][y, x], ch["P.Z"][y, x]], dtype=np.float64)
        # P is the point of the pixel's largest sample group (its centroid, inside the pixel).
        q = np.append(p, 1.0) @ m
        assert abs(q[0] / q[3] * w - (x + 0.5)) <= 0.5 and abs(q[1] / q[3] * h - (y + 0.5)) <= 0.5
        direction = (p - eye) / np.linalg.norm(p - eye)
        t = ray_mesh(eye, direction, points, tris)
        assert t is not None, (x, y)
        hit = eye + t * direction
        depth = float(np.dot(hit - eye, view))
        assert abs(ch["Z"][y, x] - depth) <= max(0.01 * depth, 0.02), (x, y, ch["Z"][y, x], depth)
        assert np.linalg.norm(p - hit) <= 0.02, (x, y, p, hit)
        checked += 1
    assert checked == 24
    sky_depth = OpenEXR.File(str(wake / "render" / f"wake.{frame}.exr")).header()["celwater/skyDepth"]
    assert sky_depth == 1e10 and (ch["Z"][ch["matte_sky.A"] == 1.0] == sky_depth).all(), "the sky is far"


def test_world_to_ndc_maps_the_ship_to_its_matte(wake):
    frame = 1002
    path = wake / "render" / f"wake.{frame}.exr"
    ch = channels(path)
    m = np.array(OpenEXR.File(str(path)).header()["worldToNDC"], dtype=np.float64).reshape(4, 4)
    stage = Usd.Stage.Open(str(wake / "wake.usda"))
    ship = UsdGeom.Xformable(stage.GetPrimAtPath("/World/Ship"))
    origin = np.array(ship.ComputeLocalToWorldTransform(frame).ExtractTranslation())
    # The ship's origin is at the waterline amidships: a little above it lies inside the hull.
    p = np.append(origin + [0.0, 1.0, 0.0], 1.0) @ m
    h, w = ch["Z"].shape
    x, y = int(p[0] / p[3] * w), int(p[1] / p[3] * h)
    assert 0 <= x < w and 0 <= y < h
    assert ch["matte_ship.A"][y, x] == 1.0, (x, y)
    assert ch["matte_ship.A"].sum() > 200, "the ship is drawn"
    # The beauty there is the hull's colour, not the water's.
    assert ch["R"][y, x] > ch["B"][y, x]


def warp(mask, u, v):
    """The pixels of mask (> 0.5) moved by (u right, v up) pixels, to the nearest pixel."""
    h, w = mask.shape
    out = np.zeros(mask.shape, dtype=bool)
    ys, xs = np.nonzero(mask > 0.5)
    X = np.rint(xs + u[ys, xs]).astype(int)
    Y = np.rint(ys - v[ys, xs]).astype(int)
    ok = (X >= 0) & (X < w) & (Y >= 0) & (Y < h)
    out[Y[ok], X[ok]] = True
    return out


def test_forward_vectors_predict_the_next_frame_and_need_no_neighbours(wake, tmp_path):
    a = channels(wake / "render" / "wake.1001.exr")
    b = channels(wake / "render" / "wake.1002.exr")
    moved = warp(a["matte_foam.A"], a["forward.u"].astype(np.float64), a["forward.v"].astype(np.float64))
    still = warp(a["matte_foam.A"], np.zeros_like(a["forward.u"], dtype=np.float64),
                 np.zeros_like(a["forward.v"], dtype=np.float64))
    target = warp(b["matte_foam.A"], np.zeros_like(b["forward.u"], dtype=np.float64),
                  np.zeros_like(b["forward.v"], dtype=np.float64))
    iou = (moved & target).sum() / (moved | target).sum()
    assert iou >= 0.9, iou
    # A fast ship (several pixels a frame) moves with its vectors, forward and backward.
    fast = render(EXAMPLES / "wake.json", tmp_path / "fast", "--frames", "1001-1002",
                  "--set", 'output.write=["render"]', "--set", "params.ship.speed=30", *WAKE_SMALL)
    f1, f2 = (channels(fast / "render" / f"wake.{f}.exr") for f in (1001, 1002))

    def predict(frame, u, v, next_frame):
        got, want = warp(frame["matte_ship.A"], u, v), warp(next_frame["matte_ship.A"], 0 * u, 0 * v)
        return (got & want).sum() / (got | want).sum()
    zero = np.zeros(f1["Z"].shape)
    ahead = predict(f1, f1["forward.u"].astype(np.float64), f1["forward.v"].astype(np.float64), f2)
    back = predict(f2, f2["backward.u"].astype(np.float64), f2["backward.v"].astype(np.float64), f1)
    still = predict(f1, zero, zero, f2)
    assert ahead >= 0.9 and back >= 0.9 and ahead > still + 0.03, (ahead, back, still)
    alone = render(EXAMPLES / "wake.json", tmp_path / "alone", "--frames", "1002",
                   "--set", 'output.write=["render"]', *WAKE_SMALL)
    c = channels(alone / "render" / "wake.1002.exr")
    for n in ("forward.u", "forward.v", "backward.u", "backward.v"):
        assert np.array_equal(b[n], c[n]), n
    assert np.abs(b["forward.u"]).max() > 0.01, "something moves"


def test_the_beauty_does_not_depend_on_the_aovs(wake, tmp_path):
    plain = render(EXAMPLES / "wake.json", tmp_path / "plain", "--frames", "1002",
                   "--set", 'output.write=["render"]', "--set", "output.render_aovs=[]", *WAKE_SMALL)
    some = render(EXAMPLES / "wake.json", tmp_path / "some", "--frames", "1002",
                  "--set", 'output.write=["render"]', "--set", 'output.render_aovs=["depth"]', *WAKE_SMALL)
    full, only, depth = (channels(d / "render" / "wake.1002.exr") for d in (wake, plain, some))
    assert sorted(only) == ["A", "B", "G", "R"]
    assert sorted(depth) == ["A", "B", "G", "R", "Z"]
    for c in "RGBA":
        assert np.array_equal(full[c], only[c]) and np.array_equal(depth[c], only[c]), c


def test_the_caustics_fish_are_drawn_with_their_mattes(tmp_path):
    out = render(EXAMPLES / "caustics.json", tmp_path / "c", "--frames", "12",
                 "--set", "output.resolution=256", "--set", "output.render_resolution=[480,270]",
                 "--set", 'output.write=["render"]')
    ch = channels(out / "render" / "caustics.0012.exr")
    fish = ch["matte_Fish_1.A"].astype(np.float64) + ch["matte_Fish_2.A"]
    assert fish.sum() > 5, "the fish are in the shot"
    total = sum(ch[f"matte_{m}.A"].astype(np.float64) for m in ("lines", "beams", "water", "sky")) + fish
    assert np.abs(total - 1.0).max() < 0.01, "the mattes share every pixel"
    manifest = json.loads(OpenEXR.File(str(out / "render" / "caustics.0012.exr")).header()
                          ["cryptomatte/3ae39a5/manifest"])
    assert "/World/Props/Fish_1" in manifest and "/World/FX/Water" in manifest


def test_an_unknown_aov_group_is_bad_input(tmp_path):
    out = tmp_path / "bad"
    r = run(["render", EXAMPLES / "ocean.json", "--out", out, "--frames", "1001",
             "--set", 'output.render_aovs=["depth","glow"]'])
    assert r.returncode == 2
    assert "output.render_aovs[1]" in r.stderr and '"cryptomatte"' in r.stderr and '"glow"' in r.stderr
    assert not out.exists()


def test_an_unreadable_prop_asset_is_left_out_with_one_warning(tmp_path):
    job = json.loads((EXAMPLES / "wake.json").read_text())
    job["params"]["ship"]["asset"] = "assets/no_such_ship.usda"
    (tmp_path / "assets").mkdir()
    path = tmp_path / "wake.json"
    path.write_text(json.dumps(job))
    out = tmp_path / "out"
    r = run(["render", path, "--out", out, "--frames", "1001-1002", "--set", 'output.write=["usd","render"]',
             *WAKE_SMALL])
    assert r.returncode == 0, r.stderr
    lines = [l for l in r.stderr.splitlines() if "no_such_ship.usda" in l]
    assert len(lines) == 1 and "params.ship.asset" in lines[0], r.stderr
    assert channels(out / "render" / "wake.1001.exr")["matte_ship.A"].max() == 0.0
    stage = Usd.Stage.Open(str(out / "wake.usda"))
    refs = stage.GetPrimAtPath("/World/Ship").GetMetadata("references")
    assert "no_such_ship.usda" in str(refs)


def test_the_longshore_tells_backwash_foam_from_the_foam_coming_in(tmp_path):
    """Frames 125-130 of the example: a wave washing back while the next comes in."""
    out = render(EXAMPLES / "longshore.json", tmp_path / "l", "--frames", "130",
                 "--set", "output.resolution=256", "--set", "output.render_resolution=[320,180]",
                 "--set", "params.look.map_resolution=256", "--set", 'output.write=["render"]')
    ch = channels(out / "render" / "longshore.0130.exr")
    foam, back = ch["matte_foam_bands.A"].astype(np.float64), ch["matte_backwash_foam.A"].astype(np.float64)
    assert (back <= foam + 1e-3).all(), "the backwash foam is part of the foam"
    assert (back > 0.5).sum() > 50, "some foam washes back"
    assert ((foam > 0.5) & (back < 0.01)).sum() > 50, "some foam comes in"
    for m in ("water", "wet_sand", "dry_sand", "sky"):
        assert ch[f"matte_{m}.A"].max() > 0.99, m
    manifest = json.loads(OpenEXR.File(str(out / "render" / "longshore.0130.exr")).header()
                          ["cryptomatte/3ae39a5/manifest"])
    assert "/World/FX/Beach" in manifest
