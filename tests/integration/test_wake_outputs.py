"""Renders a small version of examples/wake.json and reads its outputs back with the readers a
studio uses: the stage with usd-core (the ship's reference resolves and it moves at the job's
speed, the water raised behind the ship and the ocean's own surface far from it, zero
UsdValidation errors in both USD modes, the look: the ocean's water with the wake map's foam
over it), the wake maps with OpenEXR, the height fields with vdb_print and OpenVDB's reader; a
frame alone equals the frame in a full run."""
import json
import math
import shutil
import subprocess

import numpy as np
import pytest

from conftest import EXAMPLES, all_files, render, run_python

OpenEXR = pytest.importorskip("OpenEXR")
from pxr import Gf, Usd, UsdGeom, UsdLux, UsdShade, UsdValidation  # noqa: E402

FRAMES = list(range(1001, 1007))
SMALL = ["--set", "frames.end=1006", "--set", "output.resolution=256",
         "--set", "output.render_resolution=[320,180]", "--set", "params.ocean.grid=256",
         "--set", "params.mesh.margin=160", "--set", "params.mesh.spacing=1.5625"]
FLAT = ["--set", "params.wake.height=0", "--set", "params.shipb.height=0"]


@pytest.fixture(scope="module")
def wake(tmp_path_factory):
    return render(EXAMPLES / "wake.json", tmp_path_factory.mktemp("wake"), *SMALL, "--threads", "2")


@pytest.fixture(scope="module")
def flat(tmp_path_factory):
    """The same job with both raises off: the bare ocean under the same mesh."""
    return render(EXAMPLES / "wake.json", tmp_path_factory.mktemp("flat"), *SMALL, *FLAT,
                  "--set", 'output.write=["usd"]')


def channels(path):
    with OpenEXR.File(str(path), separate_channels=True) as f:
        header = {k: v for k, v in f.header().items()}
        return header, {k: v.pixels for k, v in f.channels().items()}


def validation_errors(stage):
    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    return [f"{e.GetName()}: {e.GetMessage()}" for e in ctx.Validate(stage)
            if e.GetType() == UsdValidation.ValidationErrorType.Error]


def test_ship_reference_resolves_and_moves_at_the_jobs_speed(wake):
    stage = Usd.Stage.Open(str(wake / "wake.usda"))
    ship = stage.GetPrimAtPath("/World/Ship")
    assert ship.IsValid() and ship.HasAuthoredReferences()
    assert stage.GetPrimAtPath("/World/Ship/Hull").IsA(UsdGeom.Mesh), "the asset's hull came in"
    xf = UsdGeom.Xformable(ship)
    a = xf.ComputeLocalToWorldTransform(1001).ExtractTranslation()
    b = xf.ComputeLocalToWorldTransform(1006).ExtractTranslation()
    speed = json.loads((EXAMPLES / "wake.json").read_text())["params"]["ship"]["speed"]
    travelled = (b - a).GetLength()
    assert travelled == pytest.approx(speed * 5 / 24, rel=0.01)
    assert abs(a[1]) < 1e-9, "the ship's origin stays on the water plane"


def mesh_points(out, frame):
    stage = Usd.Stage.Open(str(out / "wake.usda"))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/FX/Water/Geom/WaterSurface"))
    return np.array(mesh.GetPointsAttr().Get(frame)), stage


def test_water_raised_behind_the_ship_and_untouched_far_away(wake, flat):
    raised, stage = mesh_points(wake, 1003)
    bare, _ = mesh_points(flat, 1003)
    assert raised.shape == bare.shape
    ship = UsdGeom.Xformable(stage.GetPrimAtPath("/World/Ship")).ComputeLocalToWorldTransform(1003)
    pos = ship.ExtractTranslation()
    heading = ship.TransformDir(Gf.Vec3d(1, 0, 0))
    forward = np.array([heading[0], heading[2]]) / math.hypot(heading[0], heading[2])
    rel = bare[:, [0, 2]] - np.array([pos[0], pos[2]])
    along, across = rel @ forward, rel @ np.array([-forward[1], forward[0]])
    lift = raised[:, 1] - bare[:, 1]
    near_stern = (along < -16) & (along > -20) & (np.abs(across) < 3)
    assert near_stern.sum() > 5
    assert lift[near_stern].mean() > 0.2, "WakeR raises the water near the stern (eqs. 4-6)"
    far = np.hypot(along, across) > 6 * 30
    assert far.sum() > 100
    assert np.array_equal(raised[far], bare[far]), "6 ship lengths away the mesh is the ocean's"


def uniform_span(values):
    """The lowest and highest of the evenly spaced lines among `values` (a grid's own, not its
    far field's, whose gaps grow)."""
    lines = np.unique(values)
    gaps = np.diff(lines)
    even = np.isclose(gaps, np.median(gaps), rtol=1e-3)
    first = np.argmax(even)
    last = len(even) - np.argmax(even[::-1])
    return lines[first], lines[last]


def test_far_water_is_the_ocean_effects_own_surface(wake, tmp_path):
    """The same waves as the ocean effect, sample for sample, where the ship is far (within the
    water grid: over its outer 40 m the waves calm into its far field)."""
    job = json.loads((EXAMPLES / "wake.json").read_text())
    ocean = {"name": "ocean", "effect": "ocean", "frames": {"start": 1001, "end": 1006, "fps": 24},
             "output": {"resolution": 64, "write": ["usd"]}, "seed": job["seed"],
             "params": {**job["params"]["ocean"], "grid": 256}}
    path = tmp_path / "ocean.json"
    path.write_text(json.dumps(ocean))
    out = render(path, tmp_path / "out")
    stage = Usd.Stage.Open(str(out / "ocean.usda"))
    patch = np.array(UsdGeom.Mesh(stage.GetPrimAtPath("/World/FX/Water/Geom/WaterSurface"))
                     .GetPointsAttr().Get(1002))
    n, size = 256, ocean["params"]["patch_size"]
    grid = patch.reshape(n + 1, n + 1, 3)[:n, :n]
    raised, wstage = mesh_points(wake, 1002)
    st = np.array(UsdGeom.PrimvarsAPI(wstage.GetPrimAtPath("/World/FX/Water/Geom/WaterSurface"))
                  .GetPrimvar("st").Get())
    ship = UsdGeom.Xformable(wstage.GetPrimAtPath("/World/Ship")).ComputeLocalToWorldTransform(1002)
    pos = ship.ExtractTranslation()
    rest = (st - 0.5) * size
    far = np.hypot(rest[:, 0] - pos[0], rest[:, 1] - pos[2]) > 180
    for axis in (0, 1):
        lo, hi = uniform_span(rest[:, axis])
        # (the far field's first line is one spacing out: as even as the grid's)
        far &= (rest[:, axis] > lo + 42) & (rest[:, axis] < hi - 42)
    assert far.sum() > 1000
    idx = np.round((rest[far] + size / 2) / (size / n)).astype(int) % n
    assert np.array_equal(raised[far][:, 1], grid[idx[:, 1], idx[:, 0], 1]), "heights bit for bit"


def test_wake_maps(wake):
    header, ch = channels(wake / "textures" / "wake.1004.exr")
    assert {"R", "G", "B", "A", "foam", "holes", "forms", "ripples", "whitecaps", "hull"} <= set(ch)
    assert header["colorspace"] == "ACEScg"
    union = np.maximum.reduce([ch[k].astype(np.float32) for k in ("holes", "forms", "ripples", "whitecaps")])
    assert np.allclose(ch["foam"].astype(np.float32), np.minimum(union, 1), atol=1e-3), "foam = the union"
    assert ch["holes"].max() > 0.9 and 0.003 < (ch["holes"] > 0.5).mean() < 0.5
    assert ch["forms"].max() > 0.9 and ch["hull"].max() > 0.9
    a = channels(wake / "textures" / "wake.1001.exr")[1]["holes"]
    assert np.abs(a.astype(np.float32) - ch["holes"].astype(np.float32)).mean() > 1e-4, "the wake moves"


def test_wake_map_placement_follows_the_ship(wake):
    stage = Usd.Stage.Open(str(wake / "wake.usda"))
    mat = UsdShade.Material(stage.GetPrimAtPath("/World/FX/Water/Looks/WaterMat"))
    tex = UsdShade.Shader(stage.GetPrimAtPath("/World/FX/Water/Looks/WaterMat/WakeTex"))
    assert tex.GetInput("wrapS").Get() == "black"
    placement = tex.GetInput("st").GetConnectedSources()[0][0].source
    assert placement.GetPrim().GetAttribute("info:id").Get() == "UsdTransform2d"
    translation = placement.GetPrim().GetAttribute("inputs:translation")
    assert translation.GetTimeSamples() == FRAMES, "placed anew every frame"
    surface = mat.ComputeSurfaceSource()[0]
    assert surface.GetInput("emissiveColor").GetConnectedSources()[0][0].source.GetPrim().GetName() == "WakeTex"


def look_colours(stage, tex_name):
    """(base, scale) of a look's overlay texture in the WaterMat, checked for an emitted look."""
    mat = "/World/FX/Water/Looks/WaterMat"
    surface = UsdShade.Shader(stage.GetPrimAtPath(f"{mat}/Surface"))
    tex = UsdShade.Shader(stage.GetPrimAtPath(f"{mat}/{tex_name}"))
    src = surface.GetInput("emissiveColor").GetConnectedSources()[0][0]
    assert (src.source.GetPrim().GetName(), src.sourceName) == (tex_name, "rgb")
    assert tuple(surface.GetInput("diffuseColor").Get()) == (0, 0, 0)
    bias, scale = tex.GetInput("bias").Get(), tex.GetInput("scale").Get()
    assert tuple(bias)[:3] == pytest.approx(tuple(surface.GetInput("emissiveColor").Get()))
    assert bias[3] == 0 and scale[3] == 1
    assert bias[2] > bias[0] and max(bias[:3]) < 0.5, "a blue-green sea"
    return np.array(bias[:3]), np.array(scale[:3])


def test_wake_look_is_the_oceans_water_with_the_wakes_foam_over_it(wake, tmp_path):
    """docs/LOOK.md: the wake's material is the ocean effect's emitted water colour, its map's
    premultiplied foam laid over by UsdUVTexture scale/bias so that where the foam is 1 the
    colour is the ocean's lit foam, where it is 0 the water's; the dome sky is the ocean's."""
    stage = Usd.Stage.Open(str(wake / "wake.usda"))
    base, gain = look_colours(stage, "WakeTex")
    mat = "/World/FX/Water/Looks/WaterMat"
    tex = stage.GetPrimAtPath(f"{mat}/WakeTex")
    assert tex.GetAttribute("inputs:file").GetColorSpace() == "ACEScg"
    assert not tex.GetAttribute("inputs:scale").HasColorSpace(), "a per-channel gain"
    surface = stage.GetPrimAtPath(f"{mat}/Surface")
    assert surface.GetAttribute("inputs:ior").Get() == pytest.approx(1.333)
    assert surface.GetAttribute("inputs:opacity").Get() == 1
    # The ocean effect with the wake's waves and the same (default) look and sun.
    job = json.loads((EXAMPLES / "wake.json").read_text())
    ocean = {"name": "ocean", "effect": "ocean", "frames": {"start": 1001, "end": 1001, "fps": 24},
             "output": {"resolution": 64, "write": ["usd", "textures"]}, "seed": job["seed"],
             "params": {**job["params"]["ocean"], "grid": 64}}
    path = tmp_path / "ocean.json"
    path.write_text(json.dumps(ocean))
    ostage = Usd.Stage.Open(str(render(path, tmp_path / "ocean") / "ocean.usda"))
    water, foam_minus_water = look_colours(ostage, "FoamTex")
    assert base == pytest.approx(water, abs=1e-6), "the ocean's water colour"
    # Texels where the wake's foam is 1 and 0: scale · rgb + bias is the ocean's lit foam there,
    # the water where there is none (the map's rgb is the foam colour times the foam).
    _, ch = channels(wake / "textures" / "wake.1004.exr")
    rgb = np.stack([ch[k].astype(np.float64) for k in "RGB"], axis=-1)
    a = ch["A"].astype(np.float64)
    assert (a == 1).sum() > 100 and (a == 0).sum() > 100
    full = rgb[a == 1] * gain + base
    assert np.abs(full - (water + foam_minus_water)).max() < 2e-3, "the lit foam where foam = 1"
    assert np.abs(rgb[a == 0] * gain + base - base).max() == 0, "the water where there is none"
    half = (a > 0.3) & (a < 0.7)
    mixed = rgb[half] * gain + base
    expect = water + a[half, None] * foam_minus_water
    assert half.sum() > 10 and np.abs(mixed - expect).max() < 5e-3, "the renderer's mix between"
    sky = lambda st: UsdLux.DomeLight(st.GetPrimAtPath("/World/Lights/Sky"))
    assert sky(stage).GetIntensityAttr().Get() == 1
    assert tuple(sky(stage).GetColorAttr().Get()) == pytest.approx(tuple(sky(ostage).GetColorAttr().Get()))


def vdb_print(path):
    tool = shutil.which("vdb_print")
    assert tool, "vdb_print (libopenvdb-tools) is needed"
    return subprocess.run([tool, "-l", str(path)], capture_output=True, text=True, check=True).stdout


def test_height_fields_cover_the_ship_and_its_trail(wake):
    text = vdb_print(wake / "vdb" / "height.1004.vdb")
    assert "height" in text and "mask" in text
    script = ("import sys, json, pyopenvdb as vdb\n"
              "h = vdb.read(sys.argv[1], 'height'); m = vdb.read(sys.argv[1], 'mask')\n"
              "box = h.evalActiveVoxelBoundingBox(); vs = h.transform.voxelSize()[0]\n"
              "ax = vdb.FloatGrid().copyToArray\n"
              "import numpy as np\n"
              "lo, hi = box; shape = (hi[0]-lo[0]+1, 1, hi[2]-lo[2]+1)\n"
              "a = np.zeros(shape, np.float32); m.copyToArray(a, ijk=lo)\n"
              "emit({'lo': lo, 'hi': hi, 'vs': vs, 'mask_max': float(a.max()),\n"
              "      'mask_mean': float(a.mean())})\n")
    info = run_python("/usr/bin/python3", script, wake / "vdb" / "height.1004.vdb")
    side = (info["hi"][0] - info["lo"][0]) * info["vs"]
    assert side >= 4 * 30, "at least 4 ship lengths across"
    assert info["mask_max"] > 0.9, "the wake's foam is in the union mask"


@pytest.mark.parametrize("mode", ["single", "clips"])
def test_stage_validates(wake, tmp_path, mode):
    out = wake if mode == "single" else render(EXAMPLES / "wake.json", tmp_path / "clips", *SMALL,
                                               "--usd-mode", "clips")
    stage = Usd.Stage.Open(str(out / "wake.usda"))
    assert validation_errors(stage) == []


def test_a_frame_alone_equals_the_frame_in_the_full_run(wake, tmp_path):
    alone = all_files(render(EXAMPLES / "wake.json", tmp_path / "alone", *SMALL, "--frames", "1004",
                             "--set", 'output.write=["textures","vdb","render","preview"]'))
    full = all_files(wake)
    # The frame's own files; its farm record (.frames/) waits for the run that completes the job.
    frame_files = [k for k in alone if k != "manifest.json" and not k.startswith(".frames/")]
    assert len(frame_files) >= 4, "something was written"
    assert [k for k in frame_files if alone[k] != full.get(k)] == []


def test_same_bytes_with_one_thread(wake, tmp_path_factory):
    # A sibling folder: the ship's reference is relative to the stage, so the same depth.
    one = all_files(render(EXAMPLES / "wake.json", tmp_path_factory.mktemp("one"), *SMALL,
                           "--threads", "1"))
    two = all_files(wake)
    assert one.keys() == two.keys()
    assert [k for k in one if one[k] != two[k]] == []
