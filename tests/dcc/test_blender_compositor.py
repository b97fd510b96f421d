"""The render EXR in Blender 4.4's compositor (PyPI bpy), as docs/COMPOSITING.md tells a
compositor to pull it: an Image node on the frame, a Cryptomatte node (source Image) picking an
object by its USD path, and the Vector Blur node on the motion channels. Blender composites in a
child process and writes its result as a float EXR, which the test reads with OpenEXR."""
import numpy as np
import OpenEXR
import pytest

from conftest import EXAMPLES, render
from test_blender import HAVE_BPY, blender

pytestmark = pytest.mark.skipif(not HAVE_BPY, reason="PyPI bpy==4.4.0 (scripts/requirements.txt) "
                                "is not installed in this Python")

# The wake, small (as tests/integration/test_render_aovs.py renders it).
WAKE_SMALL = ["--set", "params.ocean.grid=64", "--set", "output.resolution=128",
              "--set", "params.mesh.max_vertices=129", "--set", "params.mesh.margin=10",
              "--set", "output.render_resolution=[320,180]"]

# argv: the render EXR, its width and height, the output EXR, then what to composite.
# Blender composites without rendering the scene (no Render Layers node) at the scene's
# resolution, which is set to the image's: the result has the EXR's pixels one for one.
COMPOSITE = """
image = bpy.data.images.load(sys.argv[1])
scene = bpy.context.scene
scene.render.resolution_x, scene.render.resolution_y = int(sys.argv[2]), int(sys.argv[3])
scene.render.resolution_percentage = 100
scene.render.image_settings.file_format = "OPEN_EXR"
scene.render.image_settings.color_depth = "32"
scene.render.filepath = sys.argv[4]
scene.use_nodes = True
tree = scene.node_tree
for n in list(tree.nodes):
    tree.nodes.remove(n)
node = tree.nodes.new("CompositorNodeImage")
node.image = image
sockets = sorted(o.name for o in node.outputs)
out = tree.nodes.new("CompositorNodeComposite")
out.use_alpha = True
what = sys.argv[5]
if what == "cryptomatte":
    crypto = tree.nodes.new("CompositorNodeCryptomatteV2")
    crypto.source = "IMAGE"
    crypto.image = image
    crypto.layer_name = "CryptoObject"
    crypto.matte_id = sys.argv[6]
    tree.links.new(node.outputs["Combined"], crypto.inputs["Image"])
    tree.links.new(crypto.outputs["Matte"], out.inputs["Image"])
elif what == "vector_blur":
    # Blender's speed vector (its Vector pass, as Cycles writes it): (x, y) the motion to the
    # previous frame, (z, w) the motion from the next frame to this one, pixels, y up; in
    # docs/COMPOSITING.md's terms (backward.u, backward.v, -forward.u, -forward.v).
    back = tree.nodes.new("CompositorNodeSeparateColor")
    fwd = tree.nodes.new("CompositorNodeSeparateColor")
    tree.links.new(node.outputs["backward"], back.inputs["Image"])
    tree.links.new(node.outputs["forward"], fwd.inputs["Image"])
    speed = tree.nodes.new("CompositorNodeCombineColor")
    tree.links.new(back.outputs["Red"], speed.inputs[0])
    tree.links.new(back.outputs["Green"], speed.inputs[1])
    for k, channel in enumerate(("Red", "Green")):
        negate = tree.nodes.new("CompositorNodeMath")
        negate.operation = "MULTIPLY"
        negate.inputs[1].default_value = -1.0
        tree.links.new(fwd.outputs[channel], negate.inputs[0])
        tree.links.new(negate.outputs[0], speed.inputs[2 + k])
    blur = tree.nodes.new("CompositorNodeVecBlur")
    blur.samples = 32
    blur.factor = 1.0
    tree.links.new(node.outputs["Combined"], blur.inputs["Image"])
    tree.links.new(node.outputs["Depth"], blur.inputs["Z"])
    tree.links.new(speed.outputs["Image"], blur.inputs["Speed"])
    tree.links.new(blur.outputs["Image"], out.inputs["Image"])
else:
    tree.links.new(node.outputs[what], out.inputs["Image"])
bpy.ops.render.render(write_still=True)
emit({"sockets": sockets})
"""


def channels(path):
    f = OpenEXR.File(str(path), separate_channels=True)
    return {n: np.array(c.pixels) for n, c in f.channels().items()}


def composite(exr, out, *what):
    ours = channels(exr)
    h, w = ours["R"].shape
    got = blender(COMPOSITE, exr, w, h, out, *what)
    return ours, channels(out), got["sockets"]


@pytest.fixture(scope="module")
def wake(tmp_path_factory):
    out = tmp_path_factory.mktemp("compositor_wake") / "wake"
    return render(EXAMPLES / "wake.json", out, "--frames", "1001-1002",
                  "--set", 'output.write=["render"]', "--set", "params.ship.speed=30", *WAKE_SMALL)


def same_matte(ours, blenders):
    """The fraction of pixels where Blender's matte is ours within 1/255."""
    return float((np.abs(ours.astype(np.float64) - blenders.astype(np.float64)) <= 1 / 255).mean())


def test_blenders_cryptomatte_node_picks_the_ship(wake, tmp_path):
    ours, got, sockets = composite(wake / "render" / "wake.1002.exr", tmp_path / "ship.exr",
                                   "cryptomatte", "/World/Ship")
    ship = ours["matte_ship.A"]
    assert ship.sum() > 200, "the ship is in the shot"
    assert got["R"].sum() > 200, "Blender's matte holds the ship"
    assert same_matte(ship, got["R"]) >= 0.99
    # Every matte is a socket of its own on Blender's Image node, as are the other AOVs.
    for s in ("Combined", "Depth", "N", "P", "forward", "backward", "matte_ship", "matte_water",
              "CryptoObject00", "CryptoObject02"):
        assert s in sockets, (s, sockets)


def test_a_matte_socket_of_blenders_image_node_is_the_matte(wake, tmp_path):
    ours, got, _ = composite(wake / "render" / "wake.1002.exr", tmp_path / "foam.exr", "matte_foam")
    assert ours["matte_foam.A"].max() == 1.0
    assert np.array_equal(got["R"], ours["matte_foam.A"].astype(np.float32))


def test_blenders_cryptomatte_node_picks_the_caustics_fish(tmp_path):
    out = render(EXAMPLES / "caustics.json", tmp_path / "c", "--frames", "12",
                 "--set", "output.resolution=256", "--set", "output.render_resolution=[480,270]",
                 "--set", 'output.write=["render"]')
    exr = out / "render" / "caustics.0012.exr"
    for fish in ("Fish_1", "Fish_2"):
        ours, got, _ = composite(exr, tmp_path / f"{fish}.exr", "cryptomatte", f"/World/Props/{fish}")
        matte = ours[f"matte_{fish}.A"]
        assert matte.sum() > 5, f"{fish} is in the shot"
        assert got["R"].sum() > 5, f"Blender's matte holds {fish}"
        assert same_matte(matte, got["R"]) >= 0.99, fish


def test_blenders_vector_blur_runs_on_the_motion_channels(wake, tmp_path):
    ours, got, _ = composite(wake / "render" / "wake.1002.exr", tmp_path / "blur.exr", "vector_blur")
    speed = np.hypot(ours["forward.u"].astype(np.float64), ours["forward.v"].astype(np.float64))
    moving, still = speed > 2.0, speed < 0.05
    assert moving.sum() > 100 and still.sum() > 100, (moving.sum(), still.sum())
    diff = sum(np.abs(got[c].astype(np.float64) - ours[c]) for c in "RGB")
    assert not np.isnan(diff).any(), "the sky's depth is one Blender's nodes handle"
    # Blurred where things move (the fast ship), hardly where nothing does (the ship's blur
    # reaching past its edges aside). Measured: 0.046 against 0.005.
    assert diff[moving].mean() > 0.02, diff[moving].mean()
    assert diff[moving].mean() > 4 * diff[still].mean(), (diff[moving].mean(), diff[still].mean())
