"""dcc/blender/celwater_blender.py with the real client: PyPI `bpy` 4.4.0 (Blender built with USD).

Each check runs Blender in a child process (bpy is a whole Blender: one per process, and it keeps
its own state), on the ocean and caustics examples rendered once per module at a small size. The
previews use the un-tone-mapped view (the sRGB encoding of the scene-linear frame), which is what
Blender's "Standard" view does, so a render and a preview compare by the look alone."""
import re
import subprocess
import sys

import pytest

from conftest import BLENDER_PYTHON, EXAMPLES, ROOT, render, run_python

HAVE_BPY = BLENDER_PYTHON.is_file()
NEEDS_BPY = pytest.mark.skipif(not HAVE_BPY, reason=f"{BLENDER_PYTHON} (PyPI bpy 4.4 without usd-core) "
                               "is missing: scripts/setup-deps.sh makes it")
pytestmark = NEEDS_BPY

HELPER = ROOT / "dcc" / "blender"
FRAMES = "1001-1003"
# Preview and Blender render through the same display transform (see the module's doc).
SAME_VIEW = ("--set", "output.view=Un-tone-mapped", "--set", "output.render_resolution=[160,90]")


def blender(script, *args, python=BLENDER_PYTHON):
    """Runs `script` in a child Blender Python (a lighter's: bpy without usd-core's `pxr`) with
    the helper importable; returns what it passed to emit() (conftest.run_python)."""
    prologue = (f"import sys, json; sys.path.insert(0, {str(HELPER)!r}); import bpy, celwater_blender; "
                "bpy.ops.wm.read_factory_settings(use_empty=True)\n")
    return run_python(python, prologue + script, *args)


@pytest.fixture(scope="module")
def ocean_small(tmp_path_factory):
    return render(EXAMPLES / "ocean.json", tmp_path_factory.mktemp("blender_ocean"), "--usd-mode", "single",
                  "--frames", FRAMES, "--set", "params.grid=64", "--set", "output.resolution=64",
                  *SAME_VIEW)


@pytest.fixture(scope="module")
def caustics_small(tmp_path_factory):
    return render(EXAMPLES / "caustics.json", tmp_path_factory.mktemp("blender_caustics"), "--usd-mode",
                  "single", "--frames", "1-3", "--set", "output.resolution=256", *SAME_VIEW)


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
    emit(out)
    raise SystemExit(0)
# Blender updates an image user's frame in its editors only; a render works it out itself, so
# the check renders: at the first frame (argv[3]) the sequence shows what the stage's default file
# shows, two frames later (argv[4]) not.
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
first, later = int(sys.argv[3]), int(sys.argv[4])
seq = {f: shot(f, "seq") for f in (first, later)}
for img in bpy.data.images:
    if img.source == "SEQUENCE":
        img.source = "FILE"  # what the importer alone gives: the default (first) file
still = {f: shot(f, "still") for f in (first, later)}
out["same_at_first"] = seq[first] == still[first]
out["differ_later"] = seq[later] != still[later]
emit(out)
"""


# effect: (fixture, stage, the images Blender imports, frame range). The ocean's displacement
# map is not connected (the mesh is displaced), so Blender imports no image for it.
SEQUENCES = {"ocean": ("ocean_small", "ocean.usda", {"foam.1001.exr", "sky.1001.exr"}, [1001, 1003]),
             "caustics": ("caustics_small", "caustics.usda", {"caustics.0001.exr", "sky.0001.exr"}, [1, 3])}


@pytest.mark.parametrize("effect", SEQUENCES)
def test_import_stage_sequences_follow_the_frame(effect, request, tmp_path):
    fixture, usda, images, frames = SEQUENCES[effect]
    got = blender(IMPORT, request.getfixturevalue(fixture) / usda, tmp_path, *frames)
    seqs = {s["image"]: s for s in got["result"]["sequences"]}
    assert set(seqs) == images, got["result"]
    assert all([s["first"], s["last"]] == frames for s in seqs.values())
    assert got["same_at_first"] and got["differ_later"], got
    assert got["range"] == frames
    assert got["camera"] == "ShotCam"
    assert "WaterSurface" in got["result"]["objects"]


def test_no_shader_displacement_on_the_displaced_mesh(ocean_small):
    got = blender(IMPORT, ocean_small / "ocean.usda")
    assert "DISPLACEMENT" not in got["nodes"]["WaterMat"], got["nodes"]["WaterMat"]
    assert "BSDF_PRINCIPLED" in got["nodes"]["WaterMat"]


# Imports the stage (argv 1) and renders frame argv 3 with Cycles to argv 2 (a PNG), 160×90,
# 8 samples, the Standard view: what every Cycles-against-preview test starts with. The stage's
# own look, its UsdPreviewSurface (for every renderer, docs/LOOK.md §2-4); the helper's cel look
# is test_blender_cel.py's.
CYCLES_SHOT = """
r = celwater_blender.import_stage(sys.argv[1], look="preview_surface")
scene = bpy.context.scene
scene.frame_set(int(sys.argv[3]))
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 8
scene.cycles.seed = 0
scene.cycles.use_denoising = False
scene.render.resolution_x, scene.render.resolution_y = 160, 90
scene.render.resolution_percentage = 100
scene.view_settings.view_transform = "Standard"
scene.view_settings.look = "None"
scene.render.image_settings.file_format = "PNG"
scene.render.filepath = sys.argv[2]
bpy.ops.render.render(write_still=True)
"""

# water(path): the mean RGB of an image's rows from argv 5 to argv 6 (fractions from the top).
ROWS_MEAN = """
top, bottom = float(sys.argv[5]), float(sys.argv[6])

def water(path):  # mean RGB of the rows from `top` to `bottom` (fractions from the top)
    img = bpy.data.images.load(path)
    w, h = img.size
    px, c = list(img.pixels), img.channels
    rows = [y for y in range(h) if top <= 1 - (y + 0.5) / h < bottom]  # Blender's rows run bottom-up
    n = w * len(rows)
    return [sum(px[(y * w + x) * c + k] for y in rows for x in range(w)) / n for k in range(3)]
"""

RENDER = CYCLES_SHOT + ROWS_MEAN + """
background = scene.world.node_tree.nodes["Background"].inputs["Color"] \
    if scene.world and scene.world.use_nodes else None
emit({"blender": water(sys.argv[2]), "preview": water(sys.argv[4]),
     "world": None if background is None else
     "texture" if background.is_linked else list(background.default_value),
     "converted": r["converted"]})
"""

# effect: (fixture, stage, frame, preview, water rows from the top as fractions): the ocean's
# near water (the lower third), the caustics' water plane seen from below (the upper half).
LOOKS = {"ocean": ("ocean_small", "ocean.usda", 1002, "ocean.1002.png", (2 / 3, 1.0)),
         "caustics": ("caustics_small", "caustics.usda", 2, "caustics.0002.png", (0.0, 0.5))}


def compare(got):
    """Brightness ratio (sum of RGB) and chromaticity distance (largest difference of r, g, b
    over their sum) of the Blender render's water against the preview's."""
    mine, ref = got["blender"], got["preview"]
    brightness = sum(mine) / sum(ref)
    chroma = max(abs(m / sum(mine) - r / sum(ref)) for m, r in zip(mine, ref))
    return brightness, chroma


@pytest.mark.parametrize("effect", LOOKS)
def test_cycles_render_resembles_the_preview(effect, request, tmp_path):
    """The stage alone, imported and rendered with Cycles, gives the preview's water colour.
    Before the look was in the stage (issue 8) the ocean measured 0.11x the brightness and 0.18
    away in chromaticity; measured now: ocean about 1.1x, 0.01; caustics about 1.07x, 0.003 (the
    dome's sun and glow seen through the plane)."""
    fixture, usda, frame, preview, (top, bottom) = LOOKS[effect]
    out = request.getfixturevalue(fixture)
    png = tmp_path / "blender.png"
    got = blender(RENDER, out / usda, png, frame, out / "preview" / preview, top, bottom)
    brightness, chroma = compare(got)
    print(f"{effect}: brightness {brightness:.3f}, chromaticity distance {chroma:.4f}")
    assert 0.8 < brightness < 1.25 and chroma < 0.03, (effect, brightness, chroma, got)
    # The sky is the world (not Blender's grey default): the render is not black around the water.
    # Both domes are textures (the caustics' underwater view, the ocean's sky: test_blender_looks.py).
    assert got["world"] == "texture", got


@pytest.mark.parametrize("python", [sys.executable, BLENDER_PYTHON], ids=["venv", "venv-blender"])
def test_import_bpy_prints_no_error(python):
    """bpy 4.4 is built against NumPy 1.x: with NumPy 2 in the environment `import bpy` prints
    "A module that was compiled using NumPy 1.x cannot be run in NumPy 2 ..." (issue 26)."""
    result = subprocess.run([str(python), "-c", "import bpy, numpy; print('numpy=' + numpy.__version__)"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-4000:]
    said = result.stdout + result.stderr
    assert "NumPy" not in said and "failed to import" not in said, said[-4000:]
    assert re.search(r"^numpy=1\.", result.stdout, re.M), said
