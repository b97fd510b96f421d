"""A cache folder that travels whole (issue 23): every file the stage composes, the props' assets
and whatever those compose in turn (sublayers, references, payloads, textures), is copied into
OUT/assets/ under a content-hashed name, the copies' own asset paths rewritten to the copies, and
the props reference the copies by relative paths (output.assets = "copy", the default). Checked
with usd-core after moving the folder elsewhere and deleting the job's assets; farm chunks and
--resume give the bytes of one process; output.assets = "reference" keeps the job's file."""
import json
import shutil

import numpy as np
import OpenEXR
import pytest
from pxr import Sdf, Usd, UsdGeom, UsdShade, UsdUtils

from conftest import BLENDER_PYTHON, EXAMPLES, ROOT, all_files, render, run, run_python

WAKE_SMALL = ["--set", "params.ocean.grid=64", "--set", "output.resolution=64", "--set", "params.mesh.margin=10",
              "--set", "output.render_resolution=[64,36]"]
STAGE_ONLY = ["--set", 'output.write=["usd","textures"]']


def ship_asset(root):
    """A ship asset in the ways studios build them: the root layer sublayers its rig, references
    its hull (a crate layer) and payloads its cabin, and its material reads a texture; relative
    paths, one of them into a sibling folder."""
    parts, tex = root / "parts", root / "maps"
    parts.mkdir(parents=True)
    tex.mkdir()
    paint = np.zeros((8, 8), dtype=np.float16)
    paint[::2] = 1
    OpenEXR.File({"type": OpenEXR.scanlineimage}, {"R": paint, "G": paint, "B": paint}).write(str(tex / "paint.exr"))

    hull = Sdf.Layer.CreateNew(str(parts / "hull.usdc"))
    stage = Usd.Stage.Open(hull)
    UsdGeom.Xform.Define(stage, "/Hull")
    mesh = UsdGeom.Mesh.Define(stage, "/Hull/HullMesh")
    mesh.CreatePointsAttr([(-15, -1, -4), (15, -1, -4), (15, 2, 4), (-15, 2, 4)])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Hull"))
    hull.Save()

    cabin = Sdf.Layer.CreateNew(str(parts / "cabin.usda"))
    stage = Usd.Stage.Open(cabin)
    UsdGeom.Cube.Define(stage, "/Cabin").CreateSizeAttr(3.0)
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Cabin"))
    cabin.Save()

    rig = Sdf.Layer.CreateNew(str(parts / "rig.usda"))
    stage = Usd.Stage.Open(rig)
    UsdGeom.Xform.Define(stage, "/Boat/Rig")
    rig.Save()

    ship = Sdf.Layer.CreateNew(str(root / "ship.usda"))
    stage = Usd.Stage.Open(ship)
    boat = UsdGeom.Xform.Define(stage, "/Boat").GetPrim()
    stage.SetDefaultPrim(boat)
    ship.subLayerPaths.append("./parts/rig.usda")
    stage.DefinePrim("/Boat/Hull").GetReferences().AddReference("./parts/hull.usdc")
    stage.DefinePrim("/Boat/Cabin").GetPayloads().AddPayload("parts/cabin.usda")
    material = UsdShade.Material.Define(stage, "/Boat/Looks/Paint")
    texture = UsdShade.Shader.Define(stage, "/Boat/Looks/Paint/PaintTex")
    texture.CreateIdAttr("UsdUVTexture")
    texture.CreateInput("file", Sdf.ValueTypeNames.Asset).Set("../ship/maps/paint.exr")
    surface = UsdShade.Shader.Define(stage, "/Boat/Looks/Paint/Surface")
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        texture.ConnectableAPI(), "rgb")
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    hull_mesh = stage.GetPrimAtPath("/Boat/Hull/HullMesh")  # an over on the referenced mesh
    UsdShade.MaterialBindingAPI.Apply(hull_mesh).Bind(material)
    ship.Save()
    return root / "ship.usda"


def wake_job(tmp_path, **output):
    """The wake example, three frames, its ship the asset above (relative to the job file)."""
    asset = ship_asset(tmp_path / "job" / "ship")
    job = json.loads((EXAMPLES / "wake.json").read_text())
    job["frames"] = {"start": 1001, "end": 1003, "fps": 24}
    job["params"]["ship"]["asset"] = "ship/ship.usda"
    job["output"].update(output)
    path = tmp_path / "job" / "wake.json"
    path.write_text(json.dumps(job))
    return path, asset


def test_the_folder_composes_whole_after_moving_it(tmp_path):
    job, _ = wake_job(tmp_path)
    out = render(job, tmp_path / "out", *WAKE_SMALL, *STAGE_ONLY)
    copies = sorted(p.name for p in (out / "assets").iterdir())
    # One copy of each file, named by its content's hash.
    assert [c.split(".")[0] for c in copies] == ["cabin", "hull", "paint", "rig", "ship"], copies
    assert all(len(c.split(".")[1]) == 16 for c in copies), copies
    manifest = json.loads((out / "manifest.json").read_text())
    listed = json.dumps(manifest)
    assert all(f"assets/{c}" in listed for c in copies), "the manifest records the copies"

    moved = tmp_path / "elsewhere" / "shot"
    shutil.move(str(out), str(moved))
    shutil.rmtree(tmp_path / "job")  # the job's assets are gone
    stage = Usd.Stage.Open(str(moved / "wake.usda"))
    hull = stage.GetPrimAtPath("/World/Ship/Hull/HullMesh")
    assert hull and hull.IsA(UsdGeom.Mesh) and len(UsdGeom.Mesh(hull).GetPointsAttr().Get()) == 4
    assert stage.GetPrimAtPath("/World/Ship/Cabin").IsA(UsdGeom.Cube)  # the payload, loaded
    assert stage.GetPrimAtPath("/World/Ship/Rig")  # the sublayer
    paint = stage.GetPrimAtPath("/World/Ship/Looks/Paint/PaintTex").GetAttribute("inputs:file").Get()
    assert paint.resolvedPath.startswith(str(moved / "assets")), paint
    layers, assets, unresolved = UsdUtils.ComputeAllDependencies(str(moved / "wake.usda"))
    outside = [p for p in [l.realPath for l in layers] + list(assets) if not p.startswith(str(moved))]
    assert not unresolved and not outside, (unresolved, outside)
    # The copies' own paths are relative, so the folder could move again.
    ship_copy = next(p for p in (moved / "assets").iterdir() if p.name.startswith("ship."))
    assert "@./hull." in ship_copy.read_text() and str(tmp_path) not in ship_copy.read_text()
    if BLENDER_PYTHON.is_file():  # and a lighter's Blender 4.4 imports it so
        got = run_python(BLENDER_PYTHON, BLENDER_IMPORT, ROOT / "dcc" / "blender", moved / "wake.usda")
        assert got["hull"] == 4 and got["cabin"] and got["paint"].startswith(str(moved / "assets")), got


# Imports the stage (argv 2) with the helper (argv 1): the ship's parts as Blender has them.
BLENDER_IMPORT = """
import sys
sys.path.insert(0, sys.argv[1])
import bpy, celwater_blender
bpy.ops.wm.read_factory_settings(use_empty=True)
celwater_blender.import_stage(sys.argv[2])
hull = bpy.data.objects.get("HullMesh")
paint = [i.filepath for i in bpy.data.images if "paint" in i.name]
emit({"hull": len(hull.data.vertices) if hull else 0, "cabin": "Cabin" in bpy.data.objects,
      "paint": bpy.path.abspath(paint[0]) if paint else ""})
"""


def test_farm_chunks_and_resume_give_the_bytes_of_one_process(tmp_path):
    job, _ = wake_job(tmp_path)
    one = render(job, tmp_path / "one", "--usd-mode", "clips", *WAKE_SMALL, *STAGE_ONLY)
    farm = tmp_path / "farm"
    for chunk in ("1003", "1001-1002"):  # the last chunk first: any order
        render(job, farm, "--usd-mode", "clips", "--frames", chunk, "--resume", *WAKE_SMALL, *STAGE_ONLY)
    strip = lambda files: {k: v for k, v in files.items() if not k.startswith(".manifest.lock")}  # noqa: E731
    assert strip(all_files(farm)) == strip(all_files(one))
    before = all_files(one)
    render(job, one, "--usd-mode", "clips", "--resume", *WAKE_SMALL, *STAGE_ONLY)
    assert strip(all_files(one)) == strip(before), "--resume keeps the copies as they are"


def test_reference_mode_keeps_the_jobs_file(tmp_path):
    job, asset = wake_job(tmp_path, assets="reference")
    out = render(job, tmp_path / "out", *WAKE_SMALL, *STAGE_ONLY)
    assert not (out / "assets").exists()
    stage = Usd.Stage.Open(str(out / "wake.usda"))
    refs = stage.GetPrimAtPath("/World/Ship").GetMetadata("references")
    assert [r.assetPath for r in refs.prependedItems] == [str(asset.resolve())]


def test_a_bad_assets_value_is_refused_naming_the_field(tmp_path):
    r = run(["render", EXAMPLES / "wake.json", "--out", tmp_path / "o", "--set", "output.assets=copies"])
    assert r.returncode == 2 and "output.assets" in r.stderr and '"copy"' in r.stderr, r.stderr
    assert not (tmp_path / "o").exists()


def test_an_asset_that_cannot_be_copied_whole_is_bad_input(tmp_path):
    """A file the asset composes that is not there: the copy would not be whole, so the job is
    refused before anything is written, naming the field, the file and the layer that names it
    (output.assets = "reference" keeps such an asset, as the shot does: one warning)."""
    job, asset = wake_job(tmp_path)
    (asset.parent / "parts" / "cabin.usda").unlink()
    r = run(["render", job, "--out", tmp_path / "out", *WAKE_SMALL, *STAGE_ONLY, "-q"])
    assert r.returncode == 2, r.stderr
    assert "params.ship.asset" in r.stderr and "cannot find the asset 'parts/cabin.usda'" in r.stderr, r.stderr
    assert "ship.usda" in r.stderr and 'output.assets to "reference"' in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()
    r = run(["render", job, "--out", tmp_path / "ref", *WAKE_SMALL, *STAGE_ONLY, "-q", "--set", "output.assets=reference"])
    assert r.returncode == 0, r.stderr
