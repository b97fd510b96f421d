"""The longshore's and the caustics' looks in the stage with the real client (PyPI `bpy` 4.4.0), as
tests/dcc/test_blender.py does for the ocean's water: the stage alone, imported with the helper and
rendered with Cycles, against celwater's preview of the same frame (un-tone-mapped = Blender's
Standard view). Regions are boxes of the frame (fractions: top, bottom, left, right); brightness is
the ratio of RGB sums, chromaticity the largest difference of r, g, b over their sum (compare()).
Also: output.usd_shader_displacement imports as a displacement in Blender and lifts the flat mesh."""
import json

import pytest

from conftest import EXAMPLES, render
from test_blender import CYCLES_SHOT, NEEDS_BPY, SAME_VIEW, blender, compare

pytestmark = NEEDS_BPY

LONGSHORE = ("--set", "output.resolution=256", "--set", "params.water.mesh_spacing=0.5",
             "--set", "params.water.voxel_size=0.25", "--set", "params.water.sea_extent=20",
             "--set", "params.look.map_resolution=256")


@pytest.fixture(scope="module")
def longshore_small(tmp_path_factory):
    return render(EXAMPLES / "longshore.json", tmp_path_factory.mktemp("blender_longshore"), "--usd-mode",
                  "single", "--frames", "125-127", *LONGSHORE, *SAME_VIEW)


@pytest.fixture(scope="module")
def ocean_small(tmp_path_factory):
    return render(EXAMPLES / "ocean.json", tmp_path_factory.mktemp("blender_ocean_sky"), "--usd-mode", "single",
                  "--frames", "1001-1003", "--set", "params.grid=64", "--set", "output.resolution=64",
                  *SAME_VIEW)


@pytest.fixture(scope="module")
def caustics_small(tmp_path_factory):
    return render(EXAMPLES / "caustics.json", tmp_path_factory.mktemp("blender_caustics_dome"), "--usd-mode",
                  "single", "--frames", "1-3", "--set", "output.resolution=256", *SAME_VIEW)


RENDER = CYCLES_SHOT + """
boxes = json.loads(sys.argv[5])

def load(path):  # rows from the top, RGB
    img = bpy.data.images.load(path)
    w, h = img.size
    px, c = list(img.pixels), img.channels
    return w, h, [[px[((h - 1 - y) * w + x) * c: ((h - 1 - y) * w + x) * c + 3] for x in range(w)]
                  for y in range(h)]

def mean(image, box):
    w, h, rows = image
    top, bottom, left, right = box
    sel = [rows[y][x] for y in range(h) if top <= (y + 0.5) / h < bottom
           for x in range(w) if left <= (x + 0.5) / w < right]
    return [sum(p[k] for p in sel) / len(sel) for k in range(3)]

def brightest(image, box):  # (x, y) in pixels of the brightest pixel in the box
    w, h, rows = image
    top, bottom, left, right = box
    best = max(((sum(rows[y][x]), x, y) for y in range(h) if top <= (y + 0.5) / h < bottom
                for x in range(w) if left <= (x + 0.5) / w < right))
    return best[1:]

mine, ref = load(sys.argv[2]), load(sys.argv[4])
emit({name: {"blender": mean(mine, box), "preview": mean(ref, box),
            "brightest": [brightest(mine, box), brightest(ref, box)]}
     for name, box in boxes.items()} | {"converted": r["converted"]})
"""

# effect: (fixture, stage, frame, preview, {region: box}). Longshore frame 126: wave 0 washing
# back, wave 1 coming in; the water and foam bands in the lower left, the dry sand upper right,
# the swash sheet on the beach (sand through the water, half and half) and the backwash band
# on it lower right (before the sheet layer: brightness 0.95, chromaticity 0.044, the water's
# colour there instead of the sand's).
# Caustics: the plane's far part with the sun and the near-sun light (upper half), the deep
# background with the beams (lower third). Ocean and longshore "sky": the sky above the horizon
# (the longshore's top 9 %: its ground now reaches the horizon, near 0.12 of the frame),
# the renderer's gradient as the dome's texture (before, the dome's one colour: ocean 0.92, 0.025;
# longshore 0.87, 0.040), held to SKY_BOUNDS.
LOOKS = {
    "longshore": ("longshore_small", "longshore.usda", 126, "longshore.0126.png",
                  {"water": (0.55, 1.0, 0.0, 0.45), "beach": (0.3, 0.5, 0.55, 0.95),
                   "swash": (0.8, 1.0, 0.75, 0.95), "sky": (0.0, 0.09, 0.0, 1.0)}),
    "caustics": ("caustics_small", "caustics.usda", 2, "caustics.0002.png",
                 {"plane": (0.0, 0.5, 0.0, 1.0), "beams": (0.66, 1.0, 0.0, 1.0)}),
    "ocean": ("ocean_small", "ocean.usda", 1002, "ocean.1002.png", {"sky": (0.0, 0.25, 0.0, 1.0)}),
}
BOUNDS = {"brightness": (0.8, 1.25), "chroma": 0.03}
# The sky is the same formula in both (a smooth gradient, no cel bands): much closer.
SKY_BOUNDS = {"brightness": (0.97, 1.03), "chroma": 0.01}


@pytest.mark.parametrize("effect", LOOKS)
def test_cycles_render_resembles_the_preview(effect, request, tmp_path):
    fixture, usda, frame, preview, boxes = LOOKS[effect]
    out = request.getfixturevalue(fixture)
    got = blender(RENDER, out / usda, tmp_path / "blender.png", frame, out / "preview" / preview,
                  json.dumps(boxes))
    for region in boxes:
        brightness, chroma = compare(got[region])
        print(f"{effect} {region}: brightness {brightness:.3f}, chromaticity distance {chroma:.4f}")
        bounds = SKY_BOUNDS if region == "sky" else BOUNDS
        low, high = bounds["brightness"]
        assert low < brightness < high and chroma < bounds["chroma"], (effect, region, brightness, chroma, got)


def test_caustics_sun_and_beams_are_where_the_preview_has_them(caustics_small, tmp_path):
    """The dome carries the sun disc (the brightest spot of the upper half) and ScatI's beams, so
    they lie where the preview draws them (before, the stage had neither: the brightest spot was a
    caustic line anywhere)."""
    boxes = {"sun": (0.0, 0.5, 0.0, 1.0)}
    # Beam columns: 8 bands across the beam rows, each band's brightness against the preview's.
    for k in range(8):
        boxes[f"band{k}"] = (0.8, 1.0, k / 8, (k + 1) / 8)
    got = blender(RENDER, caustics_small / "caustics.usda", tmp_path / "blender.png", 2,
                  caustics_small / "preview" / "caustics.0002.png", json.dumps(boxes))
    (bx, by), (px, py) = got["sun"]["brightest"]
    assert abs(bx - px) <= 4 and abs(by - py) <= 4, got["sun"]
    mine = [sum(got[f"band{k}"]["blender"]) for k in range(8)]
    ref = [sum(got[f"band{k}"]["preview"]) for k in range(8)]
    # The beams make the bands uneven in the same way: brighter bands are brighter in both.
    order = sorted(range(8), key=lambda k: ref[k])
    assert sorted(range(8), key=lambda k: mine[k])[-3:] == order[-3:] or \
        all(abs(m / r - 1) < 0.1 for m, r in zip(mine, ref)), (mine, ref)


DISPLACED = """
r = celwater_blender.import_stage(sys.argv[1])
scene = bpy.context.scene
scene.frame_set(int(sys.argv[2]))
obj = bpy.data.objects["WaterSurface"]
mat = obj.material_slots[0].material
nodes = {n.type for n in mat.node_tree.nodes}
out = next(n for n in mat.node_tree.nodes if n.type == "OUTPUT_MATERIAL")
emit({"nodes": sorted(nodes), "method": mat.displacement_method,
     "linked": out.inputs["Displacement"].is_linked,
     "modifiers": [m.type for m in obj.modifiers],
     "heights": sorted({round((obj.matrix_world @ v.co).z, 6) for v in obj.data.vertices}),
     "converted": r["converted"]})
"""


def test_shader_displacement_imports_as_displacement(tmp_path):
    out = render(EXAMPLES / "ocean.json", tmp_path / "ocean", "--usd-mode", "single", "--frames", "1001-1002",
                 "--set", "params.grid=64", "--set", "output.resolution=64",
                 "--set", "output.usd_shader_displacement=9")
    got = blender(DISPLACED, out / "ocean.usda", 1002)
    assert "DISPLACEMENT" in got["nodes"] and got["linked"], got
    assert got["method"] == "DISPLACEMENT" and "SUBSURF" in got["modifiers"], got
    # The mesh itself is flat (world Z: Blender is Z up; the Y-up rotation leaves 1e-5 m of noise).
    assert max(abs(z) for z in got["heights"]) < 1e-4, got["heights"]
