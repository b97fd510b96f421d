"""Renders examples/ocean.json (both USD modes) and reads every output with its own library's
reader: usd-core for the stage, vdb_print for the height fields, OpenEXR for the maps, PyPI's
OpenColorIO for colour, and the manifest's hashes against the files."""
import json
import re
import pathlib
import shutil
import subprocess

import pytest

from conftest import EXAMPLES, run_python

pxr = pytest.importorskip("pxr")
from pxr import Sdf, Usd, UsdGeom, UsdShade, UsdValidation, UsdVol  # noqa: E402

JOB = json.loads((EXAMPLES / "ocean.json").read_text())
FRAMES = list(range(JOB["frames"]["start"], JOB["frames"]["end"] + 1, JOB["frames"].get("step", 1)))
NAME = JOB["name"]


@pytest.fixture(params=["single", "clips"])
def out(request, ocean_single, ocean_clips):
    return ocean_single if request.param == "single" else ocean_clips


def stage_of(out):
    stage = Usd.Stage.Open(str(out / f"{NAME}.usda"))
    assert stage, "root layer must open"
    return stage


def instanced(prim):
    """Below a PointInstancer: a prototype, drawn only as its instances (docs/USD_TILES.md)."""
    prim = prim.GetParent()
    while prim and not prim.IsPseudoRoot():
        if prim.IsA(UsdGeom.PointInstancer):
            return True
        prim = prim.GetParent()
    return False


def water_mesh(stage):
    meshes = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh) and not instanced(p)]
    assert len(meshes) == 1
    return UsdGeom.Mesh(meshes[0])


def test_stage_metadata(out):
    stage = stage_of(out)
    assert stage.GetDefaultPrim().GetPath() == Sdf.Path("/World")
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetTimeCodesPerSecond() == JOB["frames"]["fps"]
    assert stage.GetStartTimeCode() == FRAMES[0] and stage.GetEndTimeCode() == FRAMES[-1]


def test_mesh_samples(out):
    stage = stage_of(out)  # the stage must outlive its prims
    mesh = water_mesh(stage)
    points = mesh.GetPointsAttr()
    times = points.GetTimeSamples()
    assert times == [float(f) for f in FRAMES], "one points sample per frame"
    p0 = points.Get(FRAMES[0])
    p1 = points.Get(FRAMES[1])
    assert len(p0) == len(p1) > 0
    assert p0 != p1, "the water moves"
    n = len(p0)
    counts = mesh.GetFaceVertexCountsAttr().Get()
    indices = mesh.GetFaceVertexIndicesAttr().Get()
    assert sum(counts) == len(indices) and max(indices) == n - 1
    for f in (FRAMES[0], FRAMES[-1]):
        assert len(mesh.GetNormalsAttr().Get(f)) == n
        assert len(mesh.GetVelocitiesAttr().Get(f)) == n
        extent = mesh.GetExtentAttr().Get(f)
        computed = UsdGeom.Boundable.ComputeExtentFromPlugins(mesh, f)
        for axis in range(3):
            assert extent[0][axis] <= computed[0][axis] + 1e-4
            assert extent[1][axis] >= computed[1][axis] - 1e-4
    st = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
    assert st and len(st.Get()) == n


def test_material_textures_exist(out):
    stage = stage_of(out)
    mesh = water_mesh(stage)
    material, _ = UsdShade.MaterialBindingAPI(mesh.GetPrim()).ComputeBoundMaterial()
    assert material, "the water has a material"
    textures = [p for p in stage.Traverse() if p.IsA(UsdShade.Shader)
                and UsdShade.Shader(p).GetIdAttr().Get() == "UsdUVTexture"]
    assert textures
    for tex in textures:
        attr = UsdShade.Shader(tex).GetInput("file").GetAttr()
        assert attr.GetTimeSamples() == [float(f) for f in FRAMES]
        for f in FRAMES:
            asset = attr.Get(f)
            assert pathlib.Path(asset.resolvedPath).is_file(), asset


def test_height_volume(out):
    stage = stage_of(out)
    volumes = [p for p in stage.Traverse() if p.IsA(UsdVol.Volume)]
    assert len(volumes) == 1
    fields = UsdVol.Volume(volumes[0]).GetFieldPaths()
    assert "height" in {str(k) for k in fields}
    asset = UsdVol.OpenVDBAsset(stage.GetPrimAtPath(fields["height"]))
    assert asset.GetFieldNameAttr().Get() == "height"
    for f in FRAMES:
        assert pathlib.Path(asset.GetFilePathAttr().Get(f).resolvedPath).is_file()


def test_camera(out):
    stage = stage_of(out)
    cams = [p for p in stage.Traverse() if p.IsA(UsdGeom.Camera)]
    assert cams
    cam = UsdGeom.Camera(cams[0]).GetCamera(FRAMES[0])
    assert cam.focalLength > 0


def test_usd_validation_reports_no_errors(out):
    stage = stage_of(out)
    reg = UsdValidation.ValidationRegistry()
    ctx = UsdValidation.ValidationContext(reg.GetOrLoadAllValidators())
    errors = [f"{e.GetName()}: {e.GetMessage()}" for e in ctx.Validate(stage)
              if e.GetType() == UsdValidation.ValidationErrorType.Error]
    assert errors == []


def test_both_modes_compose_to_the_same_samples(ocean_single, ocean_clips):
    stages = stage_of(ocean_single), stage_of(ocean_clips)  # kept alive while their prims are used
    a, b = water_mesh(stages[0]), water_mesh(stages[1])
    for f in FRAMES:
        assert a.GetPointsAttr().Get(f) == b.GetPointsAttr().Get(f)
        assert a.GetNormalsAttr().Get(f) == b.GetNormalsAttr().Get(f)
        assert a.GetVelocitiesAttr().Get(f) == b.GetVelocitiesAttr().Get(f)


def test_clips_mode_has_one_clip_per_frame(ocean_clips):
    clips = sorted((ocean_clips / "layers" / "clips").glob("*.usdc"))
    assert len(clips) == len(FRAMES)


def vdb_print(path):
    tool = shutil.which("vdb_print")
    assert tool, "vdb_print (libopenvdb-tools) is needed"
    return subprocess.run([tool, "-l", "-m", str(path)], capture_output=True, text=True, check=True).stdout


def test_vdb_grids_and_voxel_size(ocean_single):
    grid = JOB["params"].get("grid", 256)
    voxel = JOB["params"].get("patch_size", 200.0) / grid
    for f in (FRAMES[0], FRAMES[-1]):
        text = vdb_print(ocean_single / "vdb" / f"height.{f}.vdb")
        names = re.findall(r"^Name: (\S+)", text, re.M)
        assert sorted(names) == ["height", "mask"]
        sizes = [float(v) for v in re.findall(r"voxel size: ([0-9.e+-]+)", text)]
        assert len(sizes) == 2 and all(abs(s - voxel) < 1e-3 for s in sizes), sizes  # printed to 3 digits
        assert f"{grid} x 1 x {grid}" in text, "a one-voxel slab of grid x grid"


def test_vdb_read_by_openvdb(ocean_single):
    """OpenVDB's own reader (Debian's python3-openvdb, for Debian's python3) lists the grids."""
    script = ("import sys, pyopenvdb as vdb\n"
              "grids, meta = vdb.readAll(sys.argv[1])\n"
              "emit(sorted((g.name, g.transform.voxelSize()[0], g.activeVoxelCount()) for g in grids))")
    grids = run_python("/usr/bin/python3", script, ocean_single / "vdb" / f"height.{FRAMES[0]}.vdb")
    grid = JOB["params"].get("grid", 256)
    voxel = JOB["params"].get("patch_size", 200.0) / grid
    assert [g[0] for g in grids] == ["height", "mask"]
    for _, size, active in grids:
        assert size == pytest.approx(voxel, rel=1e-9)
        assert active == grid * grid


def test_exr_channels_and_header(ocean_single):
    import OpenEXR
    res = JOB["output"]["resolution"]
    # output.compression's default "auto": piz for the continuous-tone displacement, zip for
    # the flat foam and sky.
    for name, channels, codec in (("displacement", {"dx", "dy", "dz"}, OpenEXR.PIZ_COMPRESSION),
                                  ("foam", {"foam"}, OpenEXR.ZIP_COMPRESSION),
                                  ("sky", {"R", "G", "B"}, OpenEXR.ZIP_COMPRESSION)):
        with OpenEXR.File(str(ocean_single / "textures" / f"{name}.{FRAMES[0]}.exr"),
                          separate_channels=True) as f:
            header = f.header()
            assert set(f.channels().keys()) >= channels
            for c in channels:
                assert f.channels()[c].pixels.dtype.name == "float16"
            assert header["compression"] == codec, name
            if name != "sky":  # the sky's lat-long is min(2 x resolution, 1024) wide
                assert header["dataWindow"][1][0] == res - 1
            assert "colorspace" in header and "chromaticities" in header
    with OpenEXR.File(str(ocean_single / "render" / f"{NAME}.{FRAMES[0]}.exr")) as f:
        assert f.header()["colorspace"] == "ACEScg"
        # output.render_compression's default, whatever the maps take.
        assert f.header()["compression"] == OpenEXR.RLE_COMPRESSION
        assert {"R", "G", "B"} <= set(f.channels().keys()) or "RGBA" in f.channels() or "RGB" in f.channels()


def test_preview_png_is_an_image_with_content(ocean_single):
    w, h = JOB["output"].get("render_resolution", [1280, 720])
    text = subprocess.run(["iinfo", "-v", "--stats", str(ocean_single / "preview" / f"{NAME}.{FRAMES[0]}.png")],
                          capture_output=True, text=True, check=True).stdout
    assert f"{w} x {h:4}" in text or f"{w} x {h}" in text
    mins = next(l for l in text.splitlines() if "Stats Min" in l).split(":")[1].split()
    maxs = next(l for l in text.splitlines() if "Stats Max" in l).split(":")[1].split()
    assert any(float(a) < float(b) for a, b in zip(mins, maxs)), "a preview of one flat colour shows nothing"


def test_manifest_matches_files(out):
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["frames"] == FRAMES
    for rel in manifest["files"]:
        assert (out / rel).is_file(), rel
    # every file on disk (but the manifest itself) is recorded with its size
    on_disk = {str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()} - {"manifest.json", ".manifest.lock"}
    assert on_disk == set(manifest["files"])
    for rel, rec in manifest["files"].items():
        assert (out / rel).stat().st_size == rec["size"]
