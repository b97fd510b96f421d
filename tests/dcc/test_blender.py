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
out = {"result": r, "nodes": {}}
for m in bpy.data.materials:
    if m.use_nodes:
        out["nodes"][m.name] = sorted(n.type for n in m.node_tree.nodes)
scene = bpy.context.scene
out["range"] = [scene.frame_start, scene.frame_end]
out["camera"] = scene.camera.name if scene.camera else None
if len(sys.argv) < 3:
    print(json.dumps(out))
    raise SystemExit(0)
# Blender updates an image user's frame in its editors only; a render works it out itself, so
# the check renders: at 1001 the sequence shows what the stage's default file shows, at 1003 not.
scene.render.engine = "CYCLES"
scene.cycles.samples = 1
scene.cycles.use_denoising = False
scene.render.resolution_x, scene.render.resolution_y = 48, 27
scene.render.image_settings.file_format = "OPEN_EXR"
def shot(f, tag):
    scene.frame_set(f)
    scene.render.filepath = sys.argv[2] + f"/{tag}.{f}.exr"
    bpy.ops.render.render(write_still=True)
    return list(bpy.data.images.load(scene.render.filepath).pixels)
seq = {f: shot(f, "seq") for f in (1001, 1003)}
for img in bpy.data.images:
    if img.source == "SEQUENCE":
        img.source = "FILE"  # what the importer alone gives: the default (first) file
still = {f: shot(f, "still") for f in (1001, 1003)}
out["same_at_first"] = seq[1001] == still[1001]
out["differ_later"] = seq[1003] != still[1003]
print(json.dumps(out))
"""


def test_import_stage_sequences_follow_the_frame(ocean_small, tmp_path):
    got = blender(IMPORT, ocean_small / "ocean.usda", tmp_path)
    seqs = {s["image"]: s for s in got["result"]["sequences"]}
    # The foam map drives the colour; the displacement map is not connected (the mesh is
    # displaced), so Blender imports no image for it.
    assert set(seqs) == {"foam.1001.exr"}, got["result"]
    assert all((s["first"], s["last"]) == (1001, 1003) for s in seqs.values())
    assert got["same_at_first"] and got["differ_later"], got
    assert got["range"] == [1001, 1003]
    assert got["camera"] == "ShotCam"
    assert "WaterSurface" in got["result"]["objects"]


def test_no_shader_displacement_on_the_displaced_mesh(ocean_small):
    got = blender(IMPORT, ocean_small / "ocean.usda")
    assert "DISPLACEMENT" not in got["nodes"]["WaterMat"], got["nodes"]["WaterMat"]
    assert "BSDF_PRINCIPLED" in got["nodes"]["WaterMat"]


RENDER = """
r = celwater_blender.import_stage(sys.argv[1])
scene = bpy.context.scene
scene.frame_set(int(sys.argv[3]))
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 4
scene.cycles.use_denoising = False
scene.render.resolution_x, scene.render.resolution_y = 160, 90
scene.render.resolution_percentage = 100
scene.view_settings.view_transform = "Standard"
scene.render.image_settings.file_format = "PNG"
scene.render.filepath = sys.argv[2]
bpy.ops.render.render(write_still=True)

def water(path):  # mean of the lower third of the frame (Blender's rows run bottom-up)
    img = bpy.data.images.load(path)
    w, h = img.size
    px = list(img.pixels)
    rows = h // 3
    n = w * rows
    return [sum(px[4 * i + c] for i in range(n)) / n for c in range(3)]

print(json.dumps({"blender": water(sys.argv[2]), "preview": water(sys.argv[4])}))
"""


@pytest.mark.xfail(strict=True, reason="issue 8, the look in USD: the material's diffuse colour is "
                   "still the foam mask alone (white foam on black), not the water colour")
def test_cycles_render_resembles_the_preview(ocean_small, tmp_path):
    png = tmp_path / "blender.png"
    got = blender(RENDER, ocean_small / "ocean.usda", png, 1002, ocean_small / "preview" / "ocean.1002.png")
    mine, ref = got["blender"], got["preview"]
    brightness = sum(mine) / sum(ref)
    chroma = max(abs(m / sum(mine) - r / sum(ref)) for m, r in zip(mine, ref))
    assert 0.7 < brightness < 1.4 and chroma < 0.05, (mine, ref)
