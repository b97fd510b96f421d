"""The ocean's repeated patches in the stage (docs/USD_TILES.md), read back with usd-core: a
PointInstancer /World/FX/Water/Tiles whose prototype references the water's Geom, one copy per
(a, b) in [-k, k]² but (0, 0) at (a·Lx, 0, b·Lz); the copies compose the mesh's time-sampled
points in both USD modes (through the clips in clips mode) and its material; none without a
repeat (tile_repeat 0, the wake, the longshore); a farm's chunks give the bytes of one process."""
import itertools

import pytest

from conftest import EXAMPLES, all_files, render, run

pxr = pytest.importorskip("pxr")
from pxr import Gf, Usd, UsdGeom, UsdShade, UsdValidation  # noqa: E402

TILES = "/World/FX/Water/Tiles"
PATCH = TILES + "/Prototypes/Patch"
SURFACE = "/World/FX/Water/Geom/WaterSurface"
FRAMES = [1001, 1002, 1003]
OCEAN = ("--set", "frames.end=1003", "--set", "params.grid=64", "--set", "output.resolution=64",
         "--set", 'output.write=["usd","textures"]')


@pytest.fixture(scope="module")
def ocean(tmp_path_factory):
    """{mode: output folder} of the ocean example (tile_repeat 2, the schema's default)."""
    root = tmp_path_factory.mktemp("tiles")
    return {mode: render(EXAMPLES / "ocean.json", root / mode, "--usd-mode", mode, *OCEAN)
            for mode in ("single", "clips")}


def open_stage(out, name="ocean"):
    stage = Usd.Stage.Open(str(out / f"{name}.usda"))
    assert stage
    return stage


def period(stage, t=FRAMES[0]):
    """(Lx, Lz) as the shot renderer reads it: last minus first vertex of the written mesh."""
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(SURFACE))
    points = mesh.GetPointsAttr().Get(t)
    n = len(points)
    nu = int(round(n ** 0.5))
    assert nu * nu == n
    return points[nu - 1][0] - points[0][0], points[(nu - 1) * nu][2] - points[0][2]


def expected_positions(k, lx, lz):
    return [Gf.Vec3f(a * lx, 0, b * lz) for b, a in itertools.product(range(-k, k + 1), repeat=2)
            if (a, b) != (0, 0)]


@pytest.mark.parametrize("mode", ["single", "clips"])
def test_copies_compose_the_animated_mesh(ocean, mode):
    stage = open_stage(ocean[mode])
    tiles = UsdGeom.PointInstancer(stage.GetPrimAtPath(TILES))
    assert tiles, "no PointInstancer"
    assert tiles.GetPrototypesRel().GetTargets() == [PATCH]
    lx, lz = period(stage)
    assert abs(lx - 200) < 1e-3 and abs(lz - 200) < 1e-3, (lx, lz)  # patch_size
    positions = tiles.GetPositionsAttr().Get()
    assert len(positions) == 5 * 5 - 1
    assert list(positions) == pytest.approx(expected_positions(2, lx, lz), abs=1e-4)
    assert set(tiles.GetProtoIndicesAttr().Get()) == {0}
    # The instance transforms are the offsets alone (no orientation or scale).
    xf = tiles.ComputeInstanceTransformsAtTime(FRAMES[0], FRAMES[0])
    assert [m.ExtractTranslation() for m in xf] == pytest.approx([Gf.Vec3d(p) for p in positions])
    assert all(m.ExtractRotationMatrix() == Gf.Matrix3d(1) for m in xf)

    # The prototype's mesh is the water's, sample for sample: animated, and through the clips.
    original = UsdGeom.Mesh(stage.GetPrimAtPath(SURFACE))
    copy = UsdGeom.Mesh(stage.GetPrimAtPath(PATCH + "/WaterSurface"))
    assert copy, [p.GetPath() for p in stage.GetPrimAtPath(PATCH).GetChildren()]
    assert copy.GetPointsAttr().GetTimeSamples() == FRAMES
    for t in FRAMES:
        assert copy.GetPointsAttr().Get(t) == original.GetPointsAttr().Get(t), t
        assert copy.GetNormalsAttr().Get(t) == original.GetNormalsAttr().Get(t), t
    assert copy.GetPointsAttr().Get(FRAMES[0]) != copy.GetPointsAttr().Get(FRAMES[-1])
    source = copy.GetPointsAttr().GetResolveInfo(Usd.TimeCode(FRAMES[1])).GetSource()
    assert source == (Usd.ResolveInfoSourceValueClips if mode == "clips"
                      else Usd.ResolveInfoSourceTimeSamples), source
    assert copy.GetFaceVertexIndicesAttr().Get() == original.GetFaceVertexIndicesAttr().Get()
    # The same material (an internal reference keeps the binding's target).
    bound, _ = UsdShade.MaterialBindingAPI(copy.GetPrim()).ComputeBoundMaterial()
    assert bound.GetPath() == "/World/FX/Water/Looks/WaterMat"
    # The authored extent holds every copy at every frame.
    lo, hi = tiles.GetExtentAttr().Get()
    for t in FRAMES:
        got = tiles.ComputeExtentAtTime(t, t)
        assert all(lo[i] <= got[0][i] + 1e-3 and got[1][i] <= hi[i] + 1e-3 for i in range(3)), (t, got)


@pytest.mark.parametrize("mode", ["single", "clips"])
def test_model_hierarchy_and_validation(ocean, mode):
    stage = open_stage(ocean[mode])
    water = stage.GetPrimAtPath("/World/FX/Water")
    assert water.IsComponent()
    for prim in Usd.PrimRange(stage.GetPrimAtPath(TILES)):
        assert not Usd.ModelAPI(prim).GetKind(), prim.GetPath()  # no model below the component
        assert not prim.IsModel(), prim.GetPath()
    assert stage.GetPrimAtPath(TILES).IsA(UsdGeom.Boundable)
    assert not stage.GetPrimAtPath(TILES).IsA(UsdGeom.Gprim)
    layer = ocean[mode] / "layers" / "water_tiles.usda"
    assert layer.stat().st_size < 4000  # wiring only: no mesh data copied
    assert Usd.Stage.Open(str(layer)).GetDefaultPrim()  # opens alone
    reg = UsdValidation.ValidationRegistry()
    errors = [e for e in UsdValidation.ValidationContext(reg.GetOrLoadAllValidators()).Validate(stage)
              if e.GetType() == UsdValidation.ValidationErrorType.Error]
    assert not errors, "\n".join(f"{e.GetName()}: {e.GetMessage()}" for e in errors)


def test_tile_repeat_64_is_one_prim_of_16640_copies(tmp_path):
    out = render(EXAMPLES / "ocean.json", tmp_path, "--frames", "1001", "--set", "params.grid=64",
                 "--set", "params.look.tile_repeat=64", "--set", 'output.write=["usd"]')
    stage = open_stage(out)
    tiles = UsdGeom.PointInstancer(stage.GetPrimAtPath(TILES))
    positions = tiles.GetPositionsAttr().Get()
    assert len(positions) == 129 * 129 - 1 == 16640
    lx, lz = period(stage)
    assert list(positions) == pytest.approx(expected_positions(64, lx, lz), abs=1e-2)
    assert len(list(Usd.PrimRange(stage.GetPrimAtPath(TILES)))) < 10  # one instancer, not 16,640 prims


def no_tiles(out, name):
    stage = open_stage(out, name)
    assert not stage.GetPrimAtPath(TILES), name
    assert not (out / "layers" / "water_tiles.usda").exists(), name
    assert "water_tiles" not in (out / f"{name}.usda").read_text()
    assert not [p for p in stage.Traverse() if p.IsA(UsdGeom.PointInstancer)]


def test_no_copies_without_a_repeat(tmp_path):
    no_tiles(render(EXAMPLES / "ocean.json", tmp_path / "ocean", "--usd-mode", "clips", *OCEAN,
                    "--set", "params.look.tile_repeat=0"), "ocean")
    no_tiles(render(EXAMPLES / "wake.json", tmp_path / "wake", "--set", "frames.end=1002",
                    "--set", "params.ocean.grid=64", "--set", "params.mesh.margin=20",
                    "--set", "params.mesh.spacing=4", "--set", 'output.write=["usd"]'), "wake")
    no_tiles(render(EXAMPLES / "longshore.json", tmp_path / "longshore", "--set", "frames.start=125",
                    "--set", "frames.end=126", "--set", "params.water.mesh_spacing=1",
                    "--set", "params.water.sea_extent=10", "--set", 'output.write=["usd"]'),
             "longshore")


def test_farm_chunks_and_a_frame_alone_give_the_bytes_of_one_process(ocean, tmp_path):
    farm = tmp_path / "farm"
    # Chunks in reverse order: the structure comes from another frame than the job's first.
    for frames in ("1003", "1001-1002"):
        render(EXAMPLES / "ocean.json", farm, "--usd-mode", "clips", "--frames", frames, *OCEAN)
    r = run(["farm", EXAMPLES / "ocean.json", "--out", farm, "--finish", *OCEAN])
    assert r.returncode == 0, r.stderr
    one, chunks = all_files(ocean["clips"]), all_files(farm)
    usd = sorted(f for f in one if ".usd" in f)
    assert "layers/water_tiles.usda" in usd
    assert sorted(f for f in chunks if ".usd" in f) == usd
    for f in usd:
        assert chunks[f] == one[f], f


def test_flat_coarse_mesh_keeps_the_period(ocean, tmp_path):
    """output.usd_shader_displacement writes a decimated flat mesh: its last row and column are
    the effect's, so the copies sit where they do on the full mesh."""
    out = render(EXAMPLES / "ocean.json", tmp_path, "--usd-mode", "single", *OCEAN,
                 "--set", "output.usd_shader_displacement=17")
    stage = open_stage(out)
    assert len(UsdGeom.Mesh(stage.GetPrimAtPath(SURFACE)).GetPointsAttr().Get(FRAMES[0])) == 17 * 17
    positions = UsdGeom.PointInstancer(stage.GetPrimAtPath(TILES)).GetPositionsAttr().Get()
    full_stage = open_stage(ocean["single"])
    full = UsdGeom.PointInstancer(full_stage.GetPrimAtPath(TILES)).GetPositionsAttr().Get()
    assert positions == full
    copy = UsdGeom.Mesh(stage.GetPrimAtPath(PATCH + "/WaterSurface"))
    assert len(copy.GetPointsAttr().Get(FRAMES[0])) == 17 * 17
