"""The Blender helper works the same in every Blender 4.4 (issue 23): it never opens the stage
itself, but reads what Blender's importer leaves out from the facts beside it (NAME.dcc.json,
src/io/usd/dcc_facts.h) with `json`. Checked on all four kinds of stage in both USD modes in
a Blender Python without usd-core (.venv-blender), against the stage as usd-core reads it here,
and the same import in a Python that also has usd-core; a stage without its facts is refused
before anything is imported, and an import that fails half way leaves nothing behind."""
import json
import sys

import pytest
from pxr import Usd, UsdShade

from conftest import EXAMPLES, render
from test_blender import NEEDS_BPY, blender

pytestmark = NEEDS_BPY

SMALL = {
    "ocean": ("ocean.json", "1001-1003", ["--set", "params.grid=64", "--set", "output.resolution=64"]),
    "wake": ("wake.json", "1001-1003", ["--set", "params.ocean.grid=64", "--set", "output.resolution=64",
                                         "--set", "params.mesh.margin=10"]),
    "longshore": ("longshore.json", "125-127",
                  ["--set", "output.resolution=64", "--set", "params.water.mesh_spacing=1",
                   "--set", "params.water.voxel_size=0.5", "--set", "params.water.sea_extent=10",
                   "--set", "params.look.map_resolution=64"]),
    "caustics": ("caustics.json", "1-3", ["--set", "output.resolution=64"]),
}
NO_IMAGES = ["--set", 'output.write=["usd","textures","vdb"]']


@pytest.fixture(scope="module")
def stages(tmp_path_factory):
    root = tmp_path_factory.mktemp("blender_facts")
    # Jobs of three frames, so that clips mode completes the stage in one run.
    out = {}
    for effect, (job, frames, extra) in SMALL.items():
        start, end = frames.split("-")
        for mode in ("single", "clips"):
            out[(effect, mode)] = render(EXAMPLES / job, root / f"{effect}_{mode}", "--usd-mode", mode,
                                         "--set", f"frames.start={start}", "--set", f"frames.end={end}",
                                         *extra, *NO_IMAGES) / f"{effect}.usda"
    return out


# Imports each stage (argv: a JSON list of paths) into a fresh scene; what the helper did and
# what the scene holds, by stage.
IMPORT_ALL = """
out = {}
for stage in json.loads(sys.argv[1]):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    try:
        import pxr
        have_pxr = True
    except ImportError:
        have_pxr = False
    r = celwater_blender.import_stage(stage)
    scene = bpy.context.scene
    mappings = {}
    for mat in bpy.data.materials:
        for node in (mat.node_tree.nodes if mat.use_nodes else []):
            if node.type == "MAPPING":
                values = []
                for f in (scene.frame_start, scene.frame_end):
                    scene.frame_set(f)
                    values.append([round(v, 5) for v in node.inputs["Location"].default_value[:2]])
                mappings[mat.name + "/" + (node.parent.name if node.parent else "")] = values
    sun = bpy.data.objects.get("Sun")
    out[stage] = {"pxr": have_pxr, "result": r, "range": [scene.frame_start, scene.frame_end],
                  "camera": scene.camera.name if scene.camera else None,
                  "sun": [round(c, 5) for c in sun.data.color] if sun else None,
                  "spaces": sorted({(i.name, i.colorspace_settings.name) for i in bpy.data.images}),
                  "active": {m.name: [n.label for n in m.node_tree.nodes if n.type == "OUTPUT_MATERIAL"
                                      and n.is_active_output] for m in bpy.data.materials if m.use_nodes},
                  "mappings": mappings}
emit(out)
"""


@pytest.fixture(scope="module")
def imported(stages):
    return blender(IMPORT_ALL, json.dumps([str(p) for p in stages.values()]))


def usd_textures(stage_path):
    """The time-sampled texture files usd-core finds in the stage (first frame), by layer stem."""
    stage = Usd.Stage.Open(str(stage_path))
    found = set()
    for prim in stage.Traverse():
        attr = prim.GetAttribute("inputs:file") if prim.IsA(UsdShade.Shader) else \
            prim.GetAttribute("inputs:texture:file")
        if attr and attr.GetNumTimeSamples() > 1:
            found.add(attr.Get().resolvedPath)
    return stage, found


@pytest.mark.parametrize("effect", SMALL)
@pytest.mark.parametrize("mode", ["single", "clips"])
def test_every_stage_imports_whole_without_pxr(stages, imported, effect, mode):
    stage_path = stages[(effect, mode)]
    got = imported[str(stage_path)]
    r = got["result"]
    assert got["pxr"] is False  # a lighter's Blender
    stage, textures = usd_textures(stage_path)
    # Every image Blender imported of a sampled texture follows the frame.
    assert r["sequences"] and {s["file"] for s in r["sequences"]} <= textures, (r["sequences"], textures)
    assert all([s["first"], s["last"]] == got["range"] for s in r["sequences"])
    assert got["range"] == [int(stage.GetStartTimeCode()), int(stage.GetEndTimeCode())]
    assert got["camera"] == "ShotCam"
    # The tagged colours are converted (the sun's ACEScg colour is not Blender's as imported).
    assert "Sun" in r["converted"] and any(c.endswith(".bias") for c in r["converted"]), r["converted"]
    sun = stage.GetPrimAtPath("/World/Lights/Sun").GetAttribute("inputs:color").Get()
    assert got["sun"] != pytest.approx(list(sun), abs=1e-3)
    assert any(space == "ACEScg" for _, space in got["spaces"]), got["spaces"]
    # The cel look is every celwater material's active output.
    models = {"ocean": ["water"], "wake": ["water"], "longshore": ["flat", "flat", "water"], "caustics": ["underwater"]}
    assert sorted(c["model"] for c in r["cel"]) == models[effect], r["cel"]
    for c in r["cel"]:
        assert got["active"][c["material"]] == ["celwater cel look"], got["active"]
    assert r["volumes"] == (["HeightVolume"] if effect != "caustics" else [])


def test_the_wake_map_follows_the_ship_in_both_trees(stages, imported):
    """The importer's Mapping (UsdPreviewSurface) and the cel look's own both hold the stage's
    sampled placement at each frame."""
    for mode in ("single", "clips"):
        stage_path = stages[("wake", mode)]
        got = imported[str(stage_path)]
        stage = Usd.Stage.Open(str(stage_path))
        xf = stage.GetPrimAtPath("/World/FX/Water/Looks/WaterMat/WakePlacement")
        expected = [[round(v, 5) for v in xf.GetAttribute("inputs:translation").Get(f)] for f in (1001, 1003)]
        assert len(got["mappings"]) == 2, got["mappings"]
        for values in got["mappings"].values():
            assert sum(values, []) == pytest.approx(sum(expected, []), abs=1e-5), (values, expected)
        assert expected[0] != expected[1]
        assert got["result"]["placements"] == [{"material": "WaterMat", "node": "Mapping", "frames": 3}]


def test_the_same_with_pxr_importable(stages, imported):
    """A Blender Python that also has usd-core imports the stage the same way."""
    stage_path = stages[("wake", "single")]
    with_pxr = blender(IMPORT_ALL, json.dumps([str(stage_path)]), python=sys.executable)[str(stage_path)]
    without = imported[str(stage_path)]
    assert with_pxr["pxr"] is True
    assert {k: v for k, v in with_pxr.items() if k != "pxr"} == {k: v for k, v in without.items() if k != "pxr"}


REFUSED = """
before = {k: len(getattr(bpy.data, k)) for k in ("objects", "materials", "images", "worlds", "actions")}
try:
    celwater_blender.import_stage(sys.argv[1])
    error = None
except Exception as e:
    error = [type(e).__name__, isinstance(e, ImportError), str(e)]
after = {k: len(getattr(bpy.data, k)) for k in before}
emit({"error": error, "before": before, "after": after})
"""


def test_a_stage_without_its_facts_is_refused_before_anything_is_imported(stages, tmp_path):
    import shutil
    copy = tmp_path / "wake"
    shutil.copytree(stages[("wake", "single")].parent, copy)
    (copy / "wake.dcc.json").unlink()
    got = blender(REFUSED, copy / "wake.usda")
    kind, is_import_error, text = got["error"]
    assert is_import_error and "wake.dcc.json is missing" in text and "render the job again" in text, got
    assert got["after"] == got["before"], got


def test_an_import_that_fails_half_way_leaves_nothing(stages, tmp_path):
    """A facts file whose cel look this helper does not know fails after Blender's importer ran:
    everything the import made is removed again."""
    import shutil
    copy = tmp_path / "ocean"
    shutil.copytree(stages[("ocean", "single")].parent, copy)
    facts = json.loads((copy / "ocean.dcc.json").read_text())
    for cel in facts["cel"].values():
        cel["model"] = "watercolour"
    (copy / "ocean.dcc.json").write_text(json.dumps(facts))
    got = blender(REFUSED, copy / "ocean.usda")
    assert got["error"][1] and "watercolour" in got["error"][2], got
    assert got["after"] == got["before"], got
