"""No edge of the world in any shot (issue 23): the longshore's beach runs on into a ground that
reaches the horizon and past both ends of the shore, and the sea (the longshore's, the wake's)
reaches it too, in the preview and in the stage. Checked on both longshore examples' frames
(longshore 120, longshore_moving 200: before, the beach was a rectangle with sky under the
horizon beside it) and on the wake: no pixel that lies below the horizon line the camera sees
shows the sky, in celwater's render (its depth AOV: the sky is the header's celwater/skyDepth) and in a Blender 4.4 render
of the stage (its film transparent: the sky is alpha 0)."""
import numpy as np
import OpenEXR
import pytest

from conftest import EXAMPLES, render
from test_blender import NEEDS_BPY, SAME_VIEW, blender

SHOTS = {"longshore": ("longshore.json", 120), "longshore_moving": ("longshore_moving.json", 200),
         "wake": ("wake.json", 1002)}
SMALL = {"longshore": ["--set", "output.resolution=256", "--set", "params.look.map_resolution=512"],
         "wake": ["--set", "output.resolution=256", "--set", "params.ocean.grid=64"]}
BELOW = 1.5  # pixels under the horizon line: the line's own pixels mix sky and ground


@pytest.fixture(scope="module")
def shots(tmp_path_factory):
    root = tmp_path_factory.mktemp("world_edges")
    out = {}
    for name, (job, frame) in SHOTS.items():
        extra = SMALL["wake" if name == "wake" else "longshore"]
        out[name] = render(EXAMPLES / job, root / name, "--frames", str(frame), *extra, *SAME_VIEW,
                           "--set", 'output.write=["usd","textures","render","preview"]')
    return out


def horizon_below(exr_path):
    """(width, height, mask of the pixels more than BELOW pixels under the horizon line) from
    the render EXR's camera (worldToNDC: row vectors; NDC (0, 0) the top-left corner)."""
    f = OpenEXR.File(str(exr_path))
    header = f.header()
    m = np.array(header["worldToNDC"], dtype=np.float64).reshape(4, 4)
    w, h = header["dataWindow"][1][0] + 1, header["dataWindow"][1][1] + 1
    # The vanishing line of the water plane: horizontal directions (w = 0) around the view's.
    view = np.linalg.inv(np.array(header["worldToCamera"], dtype=np.float64).reshape(4, 4))[2, :3]
    heading = np.arctan2(view[0], view[2])
    points = []
    for a in (heading - 0.3, heading + 0.3):
        x, y, _, wh = np.array([np.sin(a), 0.0, np.cos(a), 0.0]) @ m
        points.append((x / wh * w, y / wh * h))
    (x0, y0), (x1, y1) = points
    px, py = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    line_y = y0 + (y1 - y0) * (px - x0) / (x1 - x0)  # the line's row in each column
    return w, h, py - line_y > BELOW


@pytest.mark.parametrize("shot", SHOTS)
def test_no_sky_under_the_horizon_in_the_render(shots, shot):
    name, frame = shot, SHOTS[shot][1]
    exr = shots[name] / "render" / f"{name}.{frame:04d}.exr"
    w, h, below = horizon_below(exr)
    f = OpenEXR.File(str(exr), separate_channels=True)
    z = np.array(f.channels()["Z"].pixels)
    sky = z >= f.header()["celwater/skyDepth"]
    assert sky[~below].any() and below.sum() > w * h // 4, "the shot sees both the sky and the world"
    rows, cols = np.nonzero(sky & below)
    assert not len(rows), f"{name}: sky under the horizon at {list(zip(cols[:10], rows[:10]))} ({len(rows)} pixels)"


# Renders the stage's frame (argv 2) with Cycles, film transparent, to argv 3; emits its alpha.
ALPHA = """
import numpy as np
celwater_blender.import_stage(sys.argv[1])
scene = bpy.context.scene
scene.frame_set(int(sys.argv[2]))
scene.render.engine = "CYCLES"
scene.cycles.device, scene.cycles.samples, scene.cycles.use_denoising = "CPU", 4, False
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 160, 90, 100
scene.render.film_transparent = True
scene.render.image_settings.file_format, scene.render.image_settings.color_mode = "PNG", "RGBA"
scene.render.filepath = sys.argv[3]
bpy.ops.render.render(write_still=True)
img = bpy.data.images.load(sys.argv[3])
alpha = np.array(img.pixels[:]).reshape(img.size[1], img.size[0], 4)[::-1, :, 3]
emit(alpha.round(3).tolist())
"""


@NEEDS_BPY
@pytest.mark.parametrize("shot", SHOTS)
def test_no_sky_under_the_horizon_in_blender(shots, shot, tmp_path):
    name, frame = shot, SHOTS[shot][1]
    _, _, below = horizon_below(shots[name] / "render" / f"{name}.{frame:04d}.exr")
    alpha = np.array(blender(ALPHA, shots[name] / f"{name}.usda", frame, tmp_path / "alpha.png"))
    assert alpha.shape == below.shape
    assert (alpha[~below] < 0.5).any(), "Blender's shot sees the sky"
    rows, cols = np.nonzero((alpha < 0.5) & below)  # mostly sky (the pixel filter spreads the line)
    assert not len(rows), (f"{name}: sky under the horizon in Blender at {list(zip(cols[:10], rows[:10]))} "
                           f"({len(rows)} pixels): {alpha[rows[:10], cols[:10]]}")
