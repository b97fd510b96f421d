"""Renders a small version of examples/caustics.json and reads its outputs back: the caustic
texture's colour and data channels (OpenEXR), a seamless tile, the underwater camera below the
water plane, the sun light and the material in USD (usd-core, UsdValidation), and the same bytes
with 1 and 2 threads."""
import json

import numpy as np
import pytest

from conftest import EXAMPLES, all_files, render

OpenEXR = pytest.importorskip("OpenEXR")
from pxr import Usd, UsdGeom, UsdLux, UsdShade, UsdValidation  # noqa: E402

SMALL = ["--set", "frames.end=3", "--set", "output.resolution=256", "--set", "output.render_resolution=[480,270]"]


@pytest.fixture(scope="module")
def caustics(tmp_path_factory):
    return render(EXAMPLES / "caustics.json", tmp_path_factory.mktemp("caustics"), *SMALL, "--threads", "2")


def channels(path):
    with OpenEXR.File(str(path), separate_channels=True) as f:
        header = {k: v for k, v in f.header().items()}  # the file's dict does not outlive it
        return header, {k: v.pixels for k, v in f.channels().items()}


def test_caustic_texture_channels(caustics):
    header, ch = channels(caustics / "textures" / "caustics.0001.exr")
    assert set(ch) == {"R", "G", "B", "A", "line", "corner", "cellid"}
    assert header["colorspace"] == "ACEScg"
    assert ch["line"].shape == (256, 256)
    assert 0.0 <= ch["line"].min() and ch["line"].max() <= 1.0
    lit = (ch["line"] > 0.5).mean()
    assert 0.03 < lit < 0.6, f"lines cover {lit:.0%} of the texture"
    assert ch["corner"].max() > 0.5, "round corners are filled"
    ids = ch["cellid"]
    assert ids.dtype == np.float32, "cell ids are 32-bit float: exact beyond half's 2048"
    assert np.all(ids == np.round(ids)) and len(np.unique(ids)) > 50  # ~100 cells, integer ids
    assert ch["line"].dtype == np.float16


def test_caustic_texture_tiles_without_a_seam(caustics):
    _, ch = channels(caustics / "textures" / "caustics.0001.exr")
    line = ch["line"]
    inner = np.abs(np.diff(line, axis=1)).mean()  # a typical step between neighbouring columns
    seam_x = np.abs(line[:, 0] - line[:, -1]).mean()
    seam_y = np.abs(line[0, :] - line[-1, :]).mean()
    assert seam_x < 3 * inner and seam_y < 3 * inner
    ids = ch["cellid"]
    assert (ids[:, 0] == ids[:, -1]).mean() > 0.8, "a cell across the border keeps its id"


def test_caustics_move_smoothly(caustics):
    a = channels(caustics / "textures" / "caustics.0001.exr")[1]["line"]
    b = channels(caustics / "textures" / "caustics.0002.exr")[1]["line"]
    changed = np.abs(a - b).mean()
    assert 0 < changed < 0.1, "the network moves a little from one frame to the next, never jumps"


def test_stage(caustics):
    stage = Usd.Stage.Open(str(caustics / "caustics.usda"))
    mesh = UsdGeom.Mesh([p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)][0])
    material, _ = UsdShade.MaterialBindingAPI(mesh.GetPrim()).ComputeBoundMaterial()
    surface = material.ComputeSurfaceSource()[0]
    source = surface.GetInput("emissiveColor").GetConnectedSources()[0][0].source
    assert source.GetPrim().GetName() == "CausticsTex"
    water_y = mesh.GetPointsAttr().Get(1)[0][1]
    cam = [p for p in stage.Traverse() if p.IsA(UsdGeom.Camera)][0]
    cam_y = UsdGeom.Xformable(cam).ComputeLocalToWorldTransform(1).ExtractTranslation()[1]
    assert cam_y < water_y, "the camera looks from under the water"
    assert [p for p in stage.Traverse() if p.IsA(UsdLux.DistantLight)], "the sun"
    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    errors = [e.GetMessage() for e in ctx.Validate(stage) if e.GetType() == UsdValidation.ValidationErrorType.Error]
    assert errors == []


def test_render_and_scatter(caustics):
    header, ch = channels(caustics / "render" / "caustics.0001.exr")
    assert ch["R"].shape == (270, 480)
    _, scatter = channels(caustics / "textures" / "scatter.0001.exr")
    assert {"R", "G", "B", "A"} <= set(scatter)
    assert scatter["A"].max() > 0, "light beams are drawn"


def test_same_bytes_with_one_thread(caustics, tmp_path_factory):
    # A sibling folder: the fish's references are relative to the stage, so the same depth.
    one = all_files(render(EXAMPLES / "caustics.json", tmp_path_factory.mktemp("one"), *SMALL,
                           "--threads", "1"))
    two = all_files(caustics)
    assert one.keys() == two.keys()
    assert [k for k in one if one[k] != two[k]] == []
