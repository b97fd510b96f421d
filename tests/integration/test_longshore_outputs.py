"""Renders a small version of examples/longshore.json in both USD modes and reads it back: the foam
and beach EXRs (OpenEXR), the swash-zone height field (vdb_print and OpenVDB's own reader), the
water and beach meshes with their materials (usd-core, UsdValidation), the render and preview; a
frame rendered alone equals the same frame of a full run, and 1 and 2 threads give the same
bytes."""
import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from conftest import EXAMPLES, all_files, render, run_python

OpenEXR = pytest.importorskip("OpenEXR")
from pxr import Usd, UsdGeom, UsdShade, UsdValidation  # noqa: E402

JOB = json.loads((EXAMPLES / "longshore.json").read_text())
FIRST, LAST = 125, 128  # wave 0 washing back, wave 1 coming in (t = 5.21 .. 5.33 s)
VOXEL = 0.25
SMALL = ["--set", f"frames.start={FIRST}", "--set", f"frames.end={LAST}",
         "--set", "output.resolution=256", "--set", "output.render_resolution=[320,180]",
         "--set", "params.water.mesh_spacing=0.5", "--set", f"params.water.voxel_size={VOXEL}",
         "--set", "params.water.sea_extent=20", "--set", "params.look.map_resolution=256"]


@pytest.fixture(scope="module")
def single(tmp_path_factory):
    return render(EXAMPLES / "longshore.json", tmp_path_factory.mktemp("longshore_single"), *SMALL,
                  "--usd-mode", "single", "--threads", "2")


@pytest.fixture(scope="module")
def clips(tmp_path_factory):
    return render(EXAMPLES / "longshore.json", tmp_path_factory.mktemp("longshore_clips"), *SMALL,
                  "--usd-mode", "clips", "--threads", "2")


@pytest.fixture(params=["single", "clips"])
def out(request, single, clips):
    return single if request.param == "single" else clips


def channels(path):
    with OpenEXR.File(str(path), separate_channels=True) as f:
        header = {k: v for k, v in f.header().items()}
        return header, {k: v.pixels.astype(np.float32) for k, v in f.channels().items()}


def test_foam_maps(single):
    header, ch = channels(single / "textures" / f"foam.{FIRST:04d}.exr")
    assert set(ch) == {"R", "G", "B", "A", "incoming", "backwash", "foam"}
    assert header["colorspace"] == "ACEScg"
    assert ch["foam"].shape == (256, 256)
    for name in ("incoming", "backwash", "foam"):
        assert 0.0 <= ch[name].min() and ch[name].max() <= 1.0
    assert np.allclose(ch["foam"], np.maximum(ch["incoming"], ch["backwash"]), atol=2e-3)
    assert ch["incoming"].max() > 0.9 and ch["backwash"].max() > 0.9, "one wave in each phase"
    covered = (ch["foam"] > 0.5).mean()
    assert 0.01 < covered < 0.5, f"foam covers {covered:.0%} of the swash zone"
    assert np.allclose(ch["A"], ch["foam"], atol=2e-3)


def test_beach_maps(single):
    _, ch = channels(single / "textures" / f"beach.{FIRST:04d}.exr")
    assert set(ch) == {"R", "G", "B", "A", "wet"}
    wet = ch["wet"]
    assert 0.0 <= wet.min() and wet.max() <= 1.0
    # Row 0 is the landward edge: dry far up the beach, wet at the sea.
    assert wet[:10].max() < 0.05 and wet[-10:].min() > 0.99
    lum = ch["R"] + ch["G"] + ch["B"]
    dry, soaked = lum[wet < 0.05], lum[(wet > 0.95) & (ch["R"] < ch["B"] * 2)]
    assert dry.mean() > 1.2 * lum[wet > 0.95].mean() or soaked.size, "wet sand is darker"


def test_sheet_map_is_the_sand_seen_through_the_swash(single):
    """The sheet layer (the water's see-through in the stage) on the foam's map: half where the
    swash sheet covers the beach, less under foam, nothing at sea (z < 0: the example's shore is
    the line z = 0, the beach at z > 0)."""
    header, ch = channels(single / "textures" / f"sheet.{FIRST:04d}.exr")
    # Data; the mask also as Y, for readers of R, G, B, A or luminance only (Blender).
    assert set(ch) == {"sheet", "Y"} and header["celwater/dataChannels"] == "sheet,Y"
    assert (ch["Y"] == ch["sheet"]).all()
    _, foam = channels(single / "textures" / f"foam.{FIRST:04d}.exr")
    sheet = ch["sheet"]
    assert sheet.shape == foam["A"].shape == (256, 256)
    assert sheet.min() >= 0 and sheet.max() == pytest.approx(0.5, abs=1e-3)
    assert (sheet <= 0.5 * (1 - foam["A"]) + 2e-3).all(), "foam hides the sand"
    # The map's rows: z from the swash rectangle's top (limit + margin) down to its sea edge.
    p = JOB["params"]
    top = p["limit"] + 2.0  # water.margin's default
    bottom = -(p["trigger"] + p["wave"]["amplitude"] * 1.35 + p["wave"]["width_end"]) - 2.0
    z = top - (np.arange(256) + 0.5) / 256 * (top - bottom)
    assert sheet[z < -0.1].max() == 0, "no sheet at sea"
    assert sheet[z > p["limit"] + 0.1].max() == 0, "none above the limit"
    covered = (sheet > 0.45).mean()
    assert 0.005 < covered < 0.3, f"the sheet covers {covered:.1%} of the map"
    for f in range(FIRST, LAST + 1):
        assert (single / "textures" / f"sheet.{f:04d}.exr").is_file()


def test_height_field_with_foam_mask(single):
    tool = shutil.which("vdb_print")
    assert tool, "vdb_print (libopenvdb-tools) is needed"
    text = subprocess.run([tool, "-l", "-m", str(single / "vdb" / f"height.{FIRST:04d}.vdb")],
                          capture_output=True, text=True, check=True).stdout
    assert sorted(re.findall(r"^Name: (\S+)", text, re.M)) == ["height", "mask"]
    sizes = [float(v) for v in re.findall(r"voxel size: ([0-9.e+-]+)", text)]
    assert all(abs(s - VOXEL) < 1e-3 for s in sizes), sizes
    script = ("import sys, pyopenvdb as vdb\n"
              "grids, meta = vdb.readAll(sys.argv[1])\n"
              "emit({g.name: g.evalMinMax() for g in grids})")
    grids = run_python("/usr/bin/python3", script, single / "vdb" / f"height.{FIRST:04d}.vdb")
    lo, hi = grids["height"]
    assert hi > 0.2, "the swash sheet and the ridges rise above the still water"
    assert -5 < lo and hi < 5
    assert grids["mask"][1] > 0.5, "foam on the water"


def stage_of(out):
    stage = Usd.Stage.Open(str(out / f"{JOB['name']}.usda"))
    assert stage
    return stage


def test_stage_has_water_beach_and_ground_with_their_materials(out):
    stage = stage_of(out)
    meshes = {p.GetName(): UsdGeom.Mesh(p) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)}
    assert sorted(meshes) == ["BeachSurface", "GroundSurface", "WaterSurface"], list(meshes)
    water = meshes["WaterSurface"]
    materials = set()
    for m in meshes.values():
        material, _ = UsdShade.MaterialBindingAPI(m.GetPrim()).ComputeBoundMaterial()
        assert material, m.GetPath()
        materials.add(str(material.GetPath()))
    assert len(materials) == 3, "each with its own material"
    # The ground and the sea reach the horizon (9 km), the ground just under the beach.
    ground = np.array(meshes["GroundSurface"].GetPointsAttr().Get())
    beach = np.array(meshes["BeachSurface"].GetPointsAttr().Get())
    sea = np.array(water.GetPointsAttr().Get(FIRST))
    assert np.abs(ground[:, [0, 2]]).max() > 8000 and np.abs(sea[:, [0, 2]]).max() > 8000
    assert ground[:, 1].max() == pytest.approx(beach[:, 1].max() - 0.01, abs=1e-4)
    pts = water.GetPointsAttr()
    assert pts.Get(FIRST) != pts.Get(LAST), "the water moves"


def test_usd_validation_reports_no_errors(out):
    stage = stage_of(out)
    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    errors = [f"{e.GetName()}: {e.GetMessage()}" for e in ctx.Validate(stage)
              if e.GetType() == UsdValidation.ValidationErrorType.Error]
    assert errors == []


def test_render_and_preview(single):
    _, ch = channels(single / "render" / f"longshore.{FIRST:04d}.exr")
    assert ch["R"].shape == (180, 320)
    assert (single / "preview" / f"longshore.{FIRST:04d}.png").stat().st_size > 1000


def frame_files(files, frame):
    return {k: v for k, v in files.items() if f".{frame:04d}." in k and not k.startswith("layers")}


def test_a_frame_alone_equals_the_frame_in_a_full_run(single, tmp_path):
    alone = render(EXAMPLES / "longshore.json", tmp_path / "alone", *SMALL, "--frames", str(LAST - 1))
    a = frame_files(all_files(alone), LAST - 1)
    b = frame_files(all_files(single), LAST - 1)
    assert a and a.keys() == b.keys()
    assert [k for k in a if a[k] != b[k]] == []


def test_same_bytes_with_one_thread(single, tmp_path):
    one = all_files(render(EXAMPLES / "longshore.json", tmp_path / "one", *SMALL,
                           "--usd-mode", "single", "--threads", "1"))
    two = all_files(single)
    assert one.keys() == two.keys()
    assert [k for k in one if one[k] != two[k] and k != "manifest.json"] == []


# beach.texture: an image file the host reads and colour converts (EffectContext::images).
TEXTURE_RUN = SMALL[:2] + ["--set", f"frames.end={FIRST}"] + SMALL[4:]


def _dry_sand(out):
    """R, G, B of the beach map's dry pixels in its landward quarter (no wetness, no foam)."""
    _, ch = channels(out / "textures" / f"beach.{FIRST:04d}.exr")
    rows = ch["wet"].shape[0] // 4
    dry = ch["wet"][:rows] == 0
    assert dry.mean() > 0.9, "the landward quarter of the beach is dry"
    return np.stack([ch[c][:rows][dry] for c in "RGB"], axis=-1)


def test_a_float_texture_is_the_dry_sand_as_stored(tmp_path):
    """An EXR (float: scene-linear, the working space) tiled over the beach gives exactly its
    colours: two vertical stripes, both present, nothing else."""
    stripes = np.zeros((8, 8, 3), np.float32)
    stripes[:, :4] = (0.6, 0.3, 0.1)
    stripes[:, 4:] = (0.05, 0.2, 0.5)
    path = tmp_path / "stripes.exr"
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": stripes}) as f:
        f.write(str(path))
    out = render(EXAMPLES / "longshore.json", tmp_path / "out", *TEXTURE_RUN,
                 "--set", f"params.beach.texture={path}", "--set", "params.beach.texture_size=2")
    sand = _dry_sand(out)
    for colour in stripes[0, 0], stripes[0, 7]:
        near = np.abs(sand - colour).max(axis=1) < 2e-3
        assert near.mean() > 0.3, f"{colour} covers a good part of the dry sand"
    # Between the two only where a texel's bilinear footprint straddles a stripe edge.
    between = np.abs(sand - stripes[0, 0]).max(axis=1) > 2e-3
    between &= np.abs(sand - stripes[0, 7]).max(axis=1) > 2e-3
    assert between.mean() < 0.3


def test_an_srgb_texture_is_colour_managed_like_beach_color(tmp_path):
    """A PNG (8-bit: sRGB-encoded) of one colour gives the dry sand that beach.color of the same
    sRGB values gives (up to the procedural grain, ±10 % around 1); read as if it were already
    in the working space (texture_colorspace = ACEScg) it gives another colour."""
    png = tmp_path / "sand.png"
    subprocess.run(["oiiotool", "--pattern", "constant:color=0.8,0.6,0.35", "16x16", "3",
                    "-d", "uint8", "-o", str(png)], check=True, capture_output=True)
    textured = _dry_sand(render(EXAMPLES / "longshore.json", tmp_path / "png", *TEXTURE_RUN,
                                "--set", f"params.beach.texture={png}"))
    procedural = _dry_sand(render(EXAMPLES / "longshore.json", tmp_path / "proc", *TEXTURE_RUN,
                                  "--set", "params.beach.color=[0.8,0.6,0.35]"))
    assert np.ptp(textured, axis=0).max() < 1e-3, "a one-colour texture has no grain"
    assert np.allclose(textured[0], np.median(procedural, axis=0), rtol=0.03)
    raw = _dry_sand(render(EXAMPLES / "longshore.json", tmp_path / "raw", *TEXTURE_RUN,
                           "--set", f"params.beach.texture={png}",
                           "--set", "params.beach.texture_colorspace=ACEScg"))
    assert np.abs(raw[0] - textured[0]).max() > 0.05
