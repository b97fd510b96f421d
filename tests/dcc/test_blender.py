"""dcc/blender/celwater_blender.py with the real client: PyPI `bpy` 4.4.0 (Blender built with USD).

Each check runs Blender in a child process (bpy is a whole Blender: one per process, and it keeps
its own state), on the ocean example rendered once per session at a small size."""
import json
import subprocess
import sys

import pytest

from conftest import EXAMPLES, ROOT, render

try:
    import importlib.util
    HAVE_BPY = importlib.util.find_spec("bpy") is not None
except ValueError:
    HAVE_BPY = False
pytestmark = pytest.mark.skipif(not HAVE_BPY, reason="PyPI bpy==4.4.0 (scripts/requirements.txt) "
                                "is not installed in this Python")

HELPER = ROOT / "dcc" / "blender"
FRAMES = "1001-1003"


def blender(script, *args):
    """Runs `script` in a child Python with bpy and the helper importable; returns its last
    stdout line as JSON."""
    prologue = (f"import sys, json; sys.path.insert(0, {str(HELPER)!r}); import bpy, celwater_blender; "
                "bpy.ops.wm.read_factory_settings(use_empty=True)\n")
    result = subprocess.run([sys.executable, "-c", prologue + script, *map(str, args)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-4000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def ocean_small(tmp_path_factory):
    return render(EXAMPLES / "ocean.json", tmp_path_factory.mktemp("blender_ocean"), "--usd-mode", "single",
                  "--frames", FRAMES, "--set", "params.grid=64", "--set", "output.resolution=64",
                  "--set", "output.render_resolution=[160,90]")


IMPORT = """
r = celwater_blender.import_stage(sys.argv[1])
out = {"result": r, "nodes": {}, "files": {}}
for m in bpy.data.materials:
    if m.use_nodes:
        out["nodes"][m.name] = sorted(n.type for n in m.node_tree.nodes)
scene = bpy.context.scene
out["range"] = [scene.frame_start, scene.frame_end]
out["camera"] = scene.camera.name if scene.camera else None
for f in (1001, 1003):
    scene.frame_set(f)
    for m in bpy.data.materials:
        if not m.use_nodes: continue
        for n in m.node_tree.nodes:
            if n.type == "TEX_IMAGE" and n.image:
                out["files"].setdefault(n.image.name, {})[str(f)] = bpy.path.basename(
                    n.image.filepath_from_user(image_user=n.image_user))
print(json.dumps(out))
"""


def test_import_stage_sequences_follow_the_frame(ocean_small):
    got = blender(IMPORT, ocean_small / "ocean.usda")
    seqs = {s["image"]: s for s in got["result"]["sequences"]}
    assert {"foam.1001.exr", "displacement.1001.exr"} <= set(seqs), got["result"]
    assert all((s["first"], s["last"]) == (1001, 1003) for s in seqs.values())
    assert got["files"]["foam.1001.exr"] == {"1001": "foam.1001.exr", "1003": "foam.1003.exr"}
    assert got["range"] == [1001, 1003]
    assert got["camera"] == "ShotCam"
    assert "WaterSurface" in got["result"]["objects"]


def test_no_shader_displacement_on_the_displaced_mesh(ocean_small):
    got = blender(IMPORT, ocean_small / "ocean.usda")
    assert "DISPLACEMENT" not in got["nodes"]["WaterMat"], got["nodes"]["WaterMat"]
    assert "BSDF_PRINCIPLED" in got["nodes"]["WaterMat"]
