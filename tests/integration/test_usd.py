"""The USD stage writer, read back by usd-core (the downstream reader).

Runs the C++ unit binary (`--gtest_filter=UsdWriter*`), which writes a synthetic 4-frame job in
both modes into $CELWATER_USD_TEST_OUT (`single/`, `clips/`), then opens the stages with `pxr`.
The binary is `$CELWATER_BUILD_DIR/bin/celwater_unit_tests` (default: `<repo>/build`).

    CELWATER_BUILD_DIR=build-usd .venv/bin/python -m pytest tests/integration/test_usd.py
"""

import os
import subprocess
from pathlib import Path

import pytest

pxr = pytest.importorskip("pxr")
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, UsdValidation, UsdVol  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
FRAMES = [1001, 1002, 1003, 1004]
MODES = ["single", "clips"]


def _build_dir():
    d = Path(os.environ.get("CELWATER_BUILD_DIR", REPO / "build"))
    return d if d.is_absolute() else REPO / d


def _run_writer(out, *extra):
    exe = _build_dir() / "bin" / "celwater_unit_tests"
    if not exe.exists():
        pytest.skip(f"{exe} not built (set CELWATER_BUILD_DIR)")
    env = dict(os.environ, CELWATER_USD_TEST_OUT=str(out))
    r = subprocess.run([str(exe), "--gtest_filter=UsdWriter*", *extra], env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr


def _asset_paths(stage):
    """Every resolved path of an asset-valued attribute (defaults and samples)."""
    found = set()
    for prim in Usd.PrimRange(stage.GetPseudoRoot()):
        for a in prim.GetAttributes():
            if a.GetTypeName() != Sdf.ValueTypeNames.Asset:
                continue
            for t in [Usd.TimeCode.Default()] + [Usd.TimeCode(s) for s in a.GetTimeSamples()]:
                v = a.Get(t)
                if v is not None:
                    found.add(v.resolvedPath or v.path)
    return found


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    root = tmp_path_factory.mktemp("usd")
    _run_writer(root)
    # The textures and VDBs are other writers' job: stand-ins, so every asset path resolves.
    for mode in MODES:
        layer_dir = root / mode / "layers"
        for tex in ["foam", "caustics", "displacement", "scatter"]:
            for f in FRAMES:
                p = root / mode / "textures" / f"{tex}.{f}.exr"
                p.parent.mkdir(parents=True, exist_ok=True)
                p.write_bytes(b"")
        for f in FRAMES:
            p = root / mode / "vdb" / f"height.{f}.vdb"
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(b"")
        assert layer_dir.is_dir()
    return root


def _stage(out, mode):
    stage = Usd.Stage.Open(str(out / mode / "shot.usda"))
    assert stage, mode
    return stage


def _surface(stage):
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/FX/Water/Geom/WaterSurface"))
    assert mesh
    return mesh


@pytest.mark.parametrize("mode", MODES)
def test_stage_metadata_and_sublayers(out, mode):
    stage = _stage(out, mode)
    assert stage.GetDefaultPrim().GetPath() == Sdf.Path("/World")
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetTimeCodesPerSecond() == 24.0
    assert stage.GetFramesPerSecond() == 24.0
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (1001, 1004)
    root = stage.GetRootLayer()
    assert list(root.subLayerPaths) == [
        "./layers/camera.usda", "./layers/lights.usda", "./layers/props.usda",
        "./layers/water_height.usda", "./layers/water_look.usda", "./layers/water_mesh.usda"]
    assert len(root.rootPrims) == 0  # metadata and subLayers only


@pytest.mark.parametrize("mode", MODES)
def test_every_layer_opens_alone(out, mode):
    layers = sorted((out / mode / "layers").rglob("*.usd[ac]"))
    assert len(layers) >= 7
    for path in layers:
        layer = Sdf.Layer.FindOrOpen(str(path))
        assert layer, path
        assert layer.defaultPrim == "World", path
        assert layer.GetPrimAtPath("/World").typeName == "Xform", path
        assert layer.GetPrimAtPath("/World").kind == "assembly", path
        info = layer.pseudoRoot.GetInfo
        assert (info("upAxis"), info("metersPerUnit")) == ("Y", 1.0), path
        assert (layer.timeCodesPerSecond, layer.framesPerSecond) == (24.0, 24.0), path
        assert (layer.startTimeCode, layer.endTimeCode) == (1001, 1004), path
        stage = Usd.Stage.Open(layer)
        assert stage.GetDefaultPrim(), path


@pytest.mark.parametrize("mode", MODES)
def test_mesh(out, mode):
    stage = _stage(out, mode)
    mesh = _surface(stage)
    n = 16 * 16
    points = mesh.GetPointsAttr()
    assert points.GetTimeSamples() == FRAMES
    samples = [points.Get(f) for f in FRAMES]
    assert all(len(p) == n for p in samples)
    assert samples[0] != samples[1]  # it moves
    counts = mesh.GetFaceVertexCountsAttr().Get()
    indices = mesh.GetFaceVertexIndicesAttr().Get()
    assert len(counts) == 15 * 15 and set(counts) == {4} and len(indices) == 4 * 15 * 15
    assert not mesh.GetFaceVertexCountsAttr().GetTimeSamples()
    assert mesh.GetSubdivisionSchemeAttr().Get() == UsdGeom.Tokens.none
    assert mesh.GetOrientationAttr().Get() == UsdGeom.Tokens.rightHanded
    assert mesh.GetDoubleSidedAttr().Get() is True
    for f, p in zip(FRAMES, samples):
        lo, hi = mesh.GetExtentAttr().Get(f)
        box = Gf.Range3f(lo, hi)
        assert all(box.Contains(q) for q in p), f
        assert UsdGeom.Boundable.ComputeExtentFromPlugins(mesh, f) == mesh.GetExtentAttr().Get(f)
        assert len(mesh.GetNormalsAttr().Get(f)) == n
        assert len(mesh.GetVelocitiesAttr().Get(f)) == n
        assert len(mesh.GetAccelerationsAttr().Get(f)) == n
    assert mesh.GetNormalsInterpolation() == UsdGeom.Tokens.vertex
    st = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
    assert st.GetTypeName() == Sdf.ValueTypeNames.TexCoord2fArray
    assert st.GetInterpolation() == UsdGeom.Tokens.vertex and len(st.Get()) == n
    assert not st.GetAttr().GetTimeSamples()
    # Winding: with rightHanded orientation every face normal faces +Y, like the authored normals.
    p = samples[0]
    for face in range(len(counts)):
        a, b, c = (p[indices[4 * face + k]] for k in range(3))
        assert Gf.Cross(b - a, c - b)[1] > 0, face
    assert all(nrm[1] > 0.9 for nrm in mesh.GetNormalsAttr().Get(1001))
    # Binding.
    assert mesh.GetPrim().HasAPI(UsdShade.MaterialBindingAPI)
    material, _ = UsdShade.MaterialBindingAPI(mesh).ComputeBoundMaterial()
    assert material.GetPath() == Sdf.Path("/World/FX/Water/Looks/WaterMat")
    # Kinds: contiguous model hierarchy.
    assert Usd.ModelAPI(stage.GetPrimAtPath("/World/FX/Water")).GetKind() == "component"
    assert Usd.ModelAPI(stage.GetPrimAtPath("/World/FX")).GetKind() == "group"


def test_modes_give_the_same_samples(out):
    stages = [_stage(out, m) for m in MODES]  # keep the stages alive
    single, clips = (_surface(s) for s in stages)
    for name in ["points", "normals", "velocities", "accelerations", "extent"]:
        a, b = single.GetPrim().GetAttribute(name), clips.GetPrim().GetAttribute(name)
        assert a.GetTimeSamples() == b.GetTimeSamples() == FRAMES, name
        for t in FRAMES + [1002.5]:
            assert a.Get(t) == b.Get(t), (name, t)
    assert single.GetExtentAttr().Get() == clips.GetExtentAttr().Get()  # conservative default
    # (Usd.ClipsAPI.GetClipSets() crashes in usd-core 26.11 when the root layer has no spec for
    # the prim, so read the dictionary itself.)
    water = clips.GetPrim().GetParent().GetParent()
    assert list(water.GetMetadata("clips").keys()) == ["default"]


def test_clip_metadata(out):
    stage = _stage(out, "clips")
    water = stage.GetPrimAtPath("/World/FX/Water")
    clips = Usd.ClipsAPI(water)
    assert clips.GetClipPrimPath() == "/World/FX/Water"
    assert [a.path for a in clips.GetClipAssetPaths()] == [
        f"./clips/water_mesh.{f}.usdc" for f in FRAMES]
    assert clips.GetClipManifestAssetPath().path == "./water_mesh.manifest.usdc"
    assert [tuple(v) for v in clips.GetClipActive()] == [(f, i) for i, f in enumerate(FRAMES)]
    assert [tuple(v) for v in clips.GetClipTimes()] == [(f, f) for f in FRAMES]
    assert not clips.GetClipTemplateAssetPath()


@pytest.mark.parametrize("mode", MODES)
def test_material(out, mode):
    stage = _stage(out, mode)
    mat = UsdShade.Material(stage.GetPrimAtPath("/World/FX/Water/Looks/WaterMat"))
    surface = mat.ComputeSurfaceSource()[0]
    assert surface.GetIdAttr().Get() == "UsdPreviewSurface"
    looks = "/World/FX/Water/Looks/WaterMat"

    def source(shader_input):
        src = shader_input.GetConnectedSources()[0]
        return (str(src[0].source.GetPath()), src[0].sourceName) if src else None

    assert source(surface.GetInput("diffuseColor")) == (f"{looks}/FoamTex", "rgb")
    assert source(surface.GetInput("emissiveColor")) == (f"{looks}/CausticsTex", "rgb")
    # The mesh points carry the displacement: no shader displacement on top (it would
    # displace twice); the map stays in the material, unconnected.
    assert not surface.GetInput("displacement") or source(surface.GetInput("displacement")) is None
    assert not mat.GetDisplacementOutput() or not mat.ComputeDisplacementSource()[0]
    for stem, name, color in [("foam", "FoamTex", False), ("caustics", "CausticsTex", True),
                              ("displacement", "DisplacementTex", False),
                              ("scatter", "ScatterTex", True)]:
        tex = UsdShade.Shader(stage.GetPrimAtPath(f"{looks}/{name}"))
        assert tex.GetIdAttr().Get() == "UsdUVTexture"
        file = tex.GetInput("file").GetAttr()
        assert file.GetTimeSamples() == FRAMES
        assert file.Get().path == f"../textures/{stem}.1001.exr"
        for f in FRAMES:
            v = file.Get(f)
            assert v.path == f"../textures/{stem}.{f}.exr"
            assert Path(v.resolvedPath) == out / mode / "textures" / f"{stem}.{f}.exr"
        assert file.GetColorSpace() == ("ACEScg" if color else "")
        assert tex.GetInput("sourceColorSpace").Get() == "raw"
        assert tex.GetInput("wrapS").Get() == tex.GetInput("wrapT").Get() == "repeat"
        assert source(tex.GetInput("st")) == (f"{looks}/StReader", "result")
    # Explicit list items, as UsdShade's ConnectToSource and Bind author them.
    look = Sdf.Layer.FindOrOpen(str(out / mode / "layers" / "water_look.usda"))
    spec = look.GetAttributeAtPath(f"{looks}/Surface.inputs:diffuseColor")
    assert spec.connectionPathList.isExplicit
    reader = UsdShade.Shader(stage.GetPrimAtPath(f"{looks}/StReader"))
    assert reader.GetInput("varname").GetTypeName() == Sdf.ValueTypeNames.String
    assert reader.GetInput("varname").Get() == "st"


@pytest.mark.parametrize("mode", MODES)
def test_volume(out, mode):
    stage = _stage(out, mode)
    volume = UsdVol.Volume(stage.GetPrimAtPath("/World/FX/WaterHeight/HeightVolume"))
    assert volume
    fields = volume.GetFieldPaths()
    assert {k: str(v) for k, v in fields.items()} == {
        "height": "/World/FX/WaterHeight/HeightVolume/height",
        "mask": "/World/FX/WaterHeight/HeightVolume/mask"}
    for name, path in fields.items():
        asset = UsdVol.OpenVDBAsset(stage.GetPrimAtPath(path))
        assert asset.GetFieldNameAttr().Get() == name
        assert asset.GetFieldDataTypeAttr().Get() == "float"
        assert asset.GetFilePathAttr().GetTimeSamples() == FRAMES
        assert asset.GetFilePathAttr().Get(1003).path == "../vdb/height.1003.vdb"
    lo, hi = volume.GetExtentAttr().Get()
    assert lo[0] <= -4 and hi[0] >= 3 and lo[1] < 0 < hi[1]
    assert Usd.ModelAPI(stage.GetPrimAtPath("/World/FX/WaterHeight")).GetKind() == "component"


@pytest.mark.parametrize("mode", MODES)
def test_camera_ship_lights(out, mode):
    stage = _stage(out, mode)
    cam = UsdGeom.Camera(stage.GetPrimAtPath("/World/Cameras/ShotCam"))
    assert cam
    # Lens in tenths of a scene unit: 35 mm on a meter stage = 0.35.
    assert cam.GetFocalLengthAttr().Get() == pytest.approx(0.35)
    assert cam.GetHorizontalApertureAttr().Get() == pytest.approx(0.36)
    assert cam.GetProjectionAttr().Get() == "perspective"
    gf = cam.GetCamera(1001)  # Gf.Camera keeps the authored units
    assert gf.focalLength / gf.horizontalAperture == pytest.approx(35.0 / 36.0)
    xf = UsdGeom.Xformable(cam)
    assert [op.GetOpName() for op in xf.GetOrderedXformOps()] == [
        "xformOp:translate", "xformOp:rotateXYZ"]
    assert xf.GetXformOpOrderAttr().GetVariability() == Sdf.VariabilityUniform
    assert cam.GetPrim().GetAttribute("xformOp:translate").GetTypeName() == "double3"
    assert cam.GetPrim().GetAttribute("xformOp:rotateXYZ").GetTypeName() == "float3"
    t = [xf.ComputeLocalToWorldTransform(f).ExtractTranslation() for f in FRAMES]
    assert t[0] == Gf.Vec3d(4, 3, 12) and t[3][1] == pytest.approx(3.3)
    ship = UsdGeom.Xformable(stage.GetPrimAtPath("/World/Ship"))
    assert ship.GetPrim().GetAttribute("xformOp:translate").GetTimeSamples() == FRAMES
    assert ship.ComputeLocalToWorldTransform(1003).ExtractTranslation() == Gf.Vec3d(1, 0, 2)
    assert Usd.ModelAPI(ship.GetPrim()).GetKind() == "component"
    sun = stage.GetPrimAtPath("/World/Lights/Sun")
    assert sun.GetTypeName() == "DistantLight"
    assert stage.GetPrimAtPath("/World/Lights").GetTypeName() == "Scope"
    assert sun.GetAttribute("inputs:intensity").Get() == 3.0
    assert sun.GetAttribute("inputs:angle").Get() == pytest.approx(0.53)
    assert sun.GetAttribute("inputs:color").Get() == Gf.Vec3f(1, 1, 1)


@pytest.mark.parametrize("mode", MODES)
def test_static_transforms_are_one_default_moving_ones_samples(out, mode):
    """The sun is the same in every frame: one default value, not a sample per frame (a 10,000-frame
    job's lights layer stays small); the camera moves: a sample per frame, no default."""
    stage = _stage(out, mode)
    for name in ("xformOp:translate", "xformOp:rotateXYZ"):
        sun = stage.GetPrimAtPath("/World/Lights/Sun").GetAttribute(name)
        assert sun.GetTimeSamples() == [] and sun.Get() is not None, name
    cam = stage.GetPrimAtPath("/World/Cameras/ShotCam").GetAttribute("xformOp:translate")
    assert cam.GetTimeSamples() == FRAMES
    assert cam.Get(1004) == Gf.Vec3d(4, 3.3, 12)


@pytest.mark.parametrize("mode", MODES)
def test_every_asset_resolves(out, mode):
    stage = _stage(out, mode)
    for p in _asset_paths(stage):
        assert Path(p).is_file(), p
    deps = stage.GetRootLayer().GetCompositionAssetDependencies()
    assert len(deps) == 6


@pytest.mark.parametrize("mode", MODES)
def test_validation_has_no_errors(out, mode):
    stage = _stage(out, mode)
    reg = UsdValidation.ValidationRegistry()
    validators = reg.GetOrLoadAllValidators()
    assert len(validators) >= 25
    errors = [e for e in UsdValidation.ValidationContext(validators).Validate(stage)
              if e.GetType() == UsdValidation.ValidationErrorType.Error]
    assert not errors, "\n".join(f"{e.GetName()}: {e.GetMessage()}" for e in errors)


def test_same_bytes_from_another_process(out, tmp_path):
    # Another test order, so Sdf's path tables fill in another order too.
    _run_writer(tmp_path, "--gtest_shuffle", "--gtest_random_seed=3")
    for mode in MODES:
        a = sorted(p.relative_to(out / mode) for p in (out / mode).rglob("*.usd[ac]"))
        b = sorted(p.relative_to(tmp_path / mode) for p in (tmp_path / mode).rglob("*.usd[ac]"))
        assert a == b
        for rel in a:
            assert (out / mode / rel).read_bytes() == (tmp_path / mode / rel).read_bytes(), rel
