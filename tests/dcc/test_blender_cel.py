"""The cel look in Blender 4.4 (PyPI bpy without usd-core, as a lighter has it): the helper's node
trees (docs/LOOK.md §7) render each example's stage through ShotCam as celwater's preview draws
it, in Cycles and in EEVEE.

The measure (issue 23): the preview's own flat colours are its most frequent colours (8-bit)
that together cover 80 % of its water; at least 60 % of the Blender render's water pixels must lie
within 0.04 (Euclidean, RGB in 0..1, the displayed values) of one of them, and the water's mean
chromaticity within 0.05 of the preview's (compare()). The water's pixels are those the stage's
WaterMat covers: a second render of the same shot with the water white and everything else held
out, one pixel eroded from its edges (on the preview too, whose camera is the same). Before the
cel look (the stage's UsdPreviewSurface as Blender imports it) frame 1011 of the ocean measured
21 % and the wake 2 % (issue 23)."""
import json

import pytest

from conftest import EXAMPLES, render
from test_blender import NEEDS_BPY, SAME_VIEW, blender, compare

pytestmark = NEEDS_BPY

# Preview and Blender: 160 × 90, the un-tone-mapped view (= Blender's Standard); small maps.
STAGES = {
    "ocean": ("ocean.json", "1001-1003", 1002, ["--set", "params.grid=64", "--set", "output.resolution=64"]),
    "wake": ("wake.json", "1001-1003", 1002, ["--set", "params.ocean.grid=64", "--set", "output.resolution=256",
                                               "--set", "params.mesh.margin=10"]),
    "longshore": ("longshore.json", "125-127", 126,
                  ["--set", "output.resolution=256", "--set", "params.water.mesh_spacing=0.5",
                   "--set", "params.water.voxel_size=0.25", "--set", "params.water.sea_extent=20",
                   "--set", "params.look.map_resolution=256"]),
    "caustics": ("caustics.json", "1-3", 2, ["--set", "output.resolution=256"]),
}


@pytest.fixture(scope="module")
def stages(tmp_path_factory):
    root = tmp_path_factory.mktemp("blender_cel")
    out = {}
    for effect, (job, frames, _, extra) in STAGES.items():
        out[effect] = render(EXAMPLES / job, root / effect, "--usd-mode", "single", "--frames", frames,
                             *extra, *SAME_VIEW)
    return out


# argv: stage, frame, preview, render prefix, engine, samples, look. Renders the shot, then the
# water mask (with Cycles: it is geometry), and measures the render against the preview (see the
# module's doc).
MEASURE = """
import numpy as np
stage, frame, preview, prefix, engine, samples = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5], int(sys.argv[6])
r = celwater_blender.import_stage(stage, look=sys.argv[7])
scene = bpy.context.scene
scene.frame_set(frame)
scene.render.engine = engine
if engine == "CYCLES":
    scene.cycles.device, scene.cycles.samples, scene.cycles.seed = "CPU", samples, 0
    scene.cycles.use_denoising = False
else:
    # The cel look is emitted: the sun's shadows change nothing on the water, and software
    # OpenGL (no GPU here) takes minutes over EEVEE's shadow maps.
    scene.eevee.taa_render_samples, scene.eevee.use_shadows = samples, False
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 160, 90, 100
scene.view_settings.view_transform, scene.view_settings.look = "Standard", "None"
scene.render.image_settings.file_format, scene.render.image_settings.color_mode = "PNG", "RGBA"

def shoot(path):
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path, check_existing=False)
    w, h = img.size
    return np.array(img.pixels[:], dtype=np.float64).reshape(h, w, img.channels)[::-1]

shot = shoot(prefix + ".png")[..., :3]
# The water mask: the water materials white, everything else held out, no world.
scene.render.film_transparent = True
scene.render.engine = "CYCLES"
scene.cycles.device, scene.cycles.samples, scene.cycles.use_denoising = "CPU", 8, False
for mat in bpy.data.materials:
    if not mat.use_nodes:
        continue
    tree = mat.node_tree
    for out in [n for n in tree.nodes if n.type == "OUTPUT_MATERIAL"]:
        for link in list(out.inputs["Surface"].links):
            tree.links.remove(link)
        if mat.name.startswith("WaterMat"):
            node = tree.nodes.new("ShaderNodeEmission")
            node.inputs["Color"].default_value = (1, 1, 1, 1)
        else:
            node = tree.nodes.new("ShaderNodeHoldout")
        tree.links.new(node.outputs[0], out.inputs["Surface"])
m = shoot(prefix + ".mask.png")
mask = (m[..., 3] > 0.99) & (m[..., 0] > 0.99)
eroded = mask.copy()
eroded[1:] &= mask[:-1]; eroded[:-1] &= mask[1:]; eroded[:, 1:] &= mask[:, :-1]; eroded[:, :-1] &= mask[:, 1:]
ref = bpy.data.images.load(preview)
w, h = ref.size
ref = np.array(ref.pixels[:], dtype=np.float64).reshape(h, w, ref.channels)[::-1][..., :3]
mine, theirs = shot[eroded], ref[eroded]
codes = np.round(theirs * 255).astype(int)
colours, counts = np.unique(codes, axis=0, return_counts=True)
order = np.argsort(-counts, kind="stable")
needed = int(np.searchsorted(np.cumsum(counts[order]) / counts.sum(), 0.8)) + 1
palette = colours[order[:needed]] / 255.0
near = np.sqrt(((mine[:, None, :] - palette[None]) ** 2).sum(-1)).min(1) <= 0.04
emit({"water": int(eroded.sum()), "palette": needed, "within": float(near.mean()),
      "blender": mine.mean(0).tolist(), "preview": theirs.mean(0).tolist(), "cel": r["cel"]})
"""


def measure(stages, effect, tmp_path, engine="CYCLES", samples=8, look="cel"):
    _, _, frame, _ = STAGES[effect]
    out = stages[effect]
    preview = out / "preview" / f"{effect}.{frame:04d}.png"  # the examples' job names
    got = blender(MEASURE, out / f"{effect}.usda", frame, preview, tmp_path / effect, engine, samples, look)
    brightness, chroma = compare(got)
    print(f"{effect} {engine} {look}: {got['within']:.1%} of {got['water']} water pixels within 0.04 of the "
          f"preview's {got['palette']} colours; chromaticity distance {chroma:.4f}, brightness {brightness:.3f}")
    return got, chroma


@pytest.mark.parametrize("effect", STAGES)
def test_cycles_renders_the_cel_look_of_the_preview(stages, effect, tmp_path):
    got, chroma = measure(stages, effect, tmp_path)
    assert got["cel"] and all(c["material"].startswith(("WaterMat", "BeachMat", "GroundMat")) for c in got["cel"]), got["cel"]
    assert got["water"] > 2000, got  # the shot sees the water
    assert got["within"] >= 0.6 and chroma <= 0.05, (effect, got["within"], chroma)


@pytest.mark.parametrize("effect", STAGES)
def test_eevee_renders_the_cel_look_of_the_preview(stages, effect, tmp_path):
    """The same node trees in EEVEE (4 samples)."""
    got, chroma = measure(stages, effect, tmp_path, "BLENDER_EEVEE_NEXT", 4)
    assert got["within"] >= 0.6 and chroma <= 0.05, (effect, got["within"], chroma)
