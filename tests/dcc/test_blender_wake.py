"""The wake's ship-following map in Blender 4.4 (PyPI bpy): Blender's importer makes a Mapping
node of the map's UsdTransform2d with its default values only; celwater_blender keys it so the
map follows the ship frame by frame, with the stage's own sampled values."""
import pytest
from pxr import Usd

from conftest import EXAMPLES, render
from test_blender import HAVE_BPY, blender

pytestmark = pytest.mark.skipif(not HAVE_BPY, reason="PyPI bpy==4.4.0 (scripts/requirements.txt) "
                                "is not installed in this Python")

CHECK = """
r = celwater_blender.import_stage(sys.argv[1])
node = [n for n in bpy.data.materials["WaterMat"].node_tree.nodes if n.type == "MAPPING"][0]
out = {"placements": r["placements"], "frames": {}}
for f in (1001, 1003):
    bpy.context.scene.frame_set(f)
    out["frames"][f] = [list(node.inputs["Location"].default_value)[:2],
                        node.inputs["Rotation"].default_value[2]]
print(json.dumps(out))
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
