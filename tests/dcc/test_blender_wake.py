"""The wake in Blender 4.4 (PyPI bpy). Its ship-following map: Blender's importer makes a Mapping
node of the map's UsdTransform2d with its default values only; celwater_blender keys it so the
map follows the ship frame by frame, with the stage's own sampled values. Its look: a Cycles
render of the stage alone has the preview's colour (docs/LOOK.md)."""
import pytest
from pxr import Usd

from conftest import EXAMPLES, render
from test_blender import NEEDS_BPY, RENDER, SAME_VIEW, blender, compare

pytestmark = NEEDS_BPY

CHECK = """
r = celwater_blender.import_stage(sys.argv[1])
node = [n for n in bpy.data.materials["WaterMat"].node_tree.nodes if n.type == "MAPPING"][0]
out = {"placements": r["placements"], "frames": {}}
for f in (1001, 1003):
    bpy.context.scene.frame_set(f)
    out["frames"][f] = [list(node.inputs["Location"].default_value)[:2],
                        node.inputs["Rotation"].default_value[2]]
emit(out)
"""


def test_the_wake_map_follows_the_ship_in_blender(tmp_path):
    out = render(EXAMPLES / "wake.json", tmp_path / "wake", "--frames", "1001-1003",
                 "--set", "output.resolution=128", "--set", "params.ocean.grid=64",
                 "--set", "params.mesh.margin=10", "--set", 'output.write=["usd","textures"]')
    got = blender(CHECK, out / "wake.usda")
    assert got["placements"] and got["placements"][0]["frames"] == 3
    stage = Usd.Stage.Open(str(out / "wake.usda"))
    xf = stage.GetPrimAtPath("/World/FX/Water/Looks/WaterMat/WakePlacement")
    for f in (1001, 1003):
        t = xf.GetAttribute("inputs:translation").Get(f)
        location, _ = got["frames"][str(f)]
        assert location == pytest.approx([t[0], t[1]], abs=1e-6), f"frame {f}"
    assert got["frames"]["1001"][0] != got["frames"]["1003"][0], "the map moves with the ship"


@pytest.fixture(scope="module")
def wake_small(tmp_path_factory):
    """The wake with the previews' view, at a small size (the ship's asset is imported too)."""
    return render(EXAMPLES / "wake.json", tmp_path_factory.mktemp("blender_wake"), "--usd-mode", "single",
                  "--frames", "1001-1003", "--set", "output.resolution=512", "--set", "params.ocean.grid=64",
                  "--set", "params.mesh.margin=10", *SAME_VIEW)


def test_cycles_render_of_the_wake_resembles_the_preview(wake_small, tmp_path):
    """The wake's stage alone, rendered with Cycles, gives the preview's colour where the water
    and the wake's foam are (the lowest 15 % of rows: the water near the camera and the trail on
    it), as tests/dcc/test_blender.py checks for the ocean. The ship is the asset's own material
    in Blender and flat in the preview: the rows are below it. Measured: brightness 1.08,
    chromaticity distance 0.005."""
    png = tmp_path / "blender.png"
    got = blender(RENDER, wake_small / "wake.usda", png, 1002, wake_small / "preview" / "wake.1002.png",
                  0.85, 1.0)
    brightness, chroma = compare(got)
    print(f"wake: brightness {brightness:.3f}, chromaticity distance {chroma:.4f}")
    assert 0.8 < brightness < 1.25 and chroma < 0.03, (brightness, chroma, got)
    assert got["world"] == "texture", got  # the renderer's sky as the dome (docs/LOOK.md §3)


SHIP_POSE = """
import bpy_extras.object_utils
from mathutils import Vector
r = celwater_blender.import_stage(sys.argv[1])
scene = bpy.context.scene
scene.render.resolution_x, scene.render.resolution_y = int(sys.argv[3]), int(sys.argv[4])
scene.render.resolution_percentage = 100
scene.frame_set(int(sys.argv[2]))
deps = bpy.context.evaluated_depsgraph_get()
ship = [o for o in scene.objects if o.type == "MESH" and "Ship" in o.name or
        (o.parent and "Ship" in o.parent.name and o.type == "MESH")]
points = []
for o in ship:
    ev = o.evaluated_get(deps)
    points += [ev.matrix_world @ v.co for v in ev.data.vertices]
# Pixels (x right, y down) of the ship's points through the scene camera.
px = []
for p in points:
    c = bpy_extras.object_utils.world_to_camera_view(scene, scene.camera, p)
    px.append([c.x * scene.render.resolution_x, (1.0 - c.y) * scene.render.resolution_y, p.z])
# A render of the import, to look at beside the preview.
if len(sys.argv) > 5:
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = sys.argv[5]
    bpy.ops.render.render(write_still=True)
emit({"objects": [o.name for o in ship], "pixels": px})
"""


def test_the_ship_stands_in_blender_where_the_preview_draws_it(tmp_path):
    """Blender's import of the wake stage puts the ship (the asset the stage references, at the
    stage's sampled pose) through ShotCam on the pixels where the render's matte_ship is: the
    left, top and right bounds of its projected points and of the matte agree within 2 pixels
    (the bottom is the waterline, where the water cuts the hull in the render)."""
    import numpy as np
    import OpenEXR
    out = render(EXAMPLES / "wake.json", tmp_path / "wake", "--usd-mode", "single", "--frames", "1001-1012",
                 "--set", "output.resolution=128", "--set", "params.ocean.grid=64", "--set", "params.mesh.margin=10",
                 "--set", "output.render_resolution=[320,180]", "--set", 'output.write=["usd","render"]')
    exr = out / "render" / "wake.1012.exr"
    ship = np.array(OpenEXR.File(str(exr), separate_channels=True).channels()["matte_ship.A"].pixels)
    got = blender(SHIP_POSE, out / "wake.usda", 1012, 320, 180)
    assert got["objects"], "Blender imported the ship"
    p = np.array(got["pixels"])
    p = p[p[:, 2] > 0.5]  # above the water (Blender's Z up)
    ys, xs = np.nonzero(ship > 0.5)
    ours = np.array([xs.min(), ys.min(), xs.max() + 1], dtype=np.float64)
    theirs = np.array([p[:, 0].min(), p[:, 1].min(), p[:, 0].max()])
    print("matte bounds", ours, "Blender's projected ship", theirs)
    assert np.abs(ours - theirs).max() <= 2.0, (ours, theirs)
