"""The ocean's repeated patches (docs/USD_TILES.md) in Blender with the real client, PyPI `bpy`
4.4.0: the stage's PointInstancer imports as instances of the water's prototype, which follows the
frame (its points from the stage, in both USD modes) and has the water's material (so the image
sequences import_stage makes drive the copies too); rendered through ShotCam with Cycles, the band
just below the horizon is water as in the preview, where without the copies it was the dome."""
import pytest

from conftest import EXAMPLES, render
from test_blender import CYCLES_SHOT, NEEDS_BPY, ROWS_MEAN, blender, compare

pytestmark = NEEDS_BPY

# The example at its own grid (256) and tile_repeat (2); previews in Blender's Standard view.
FRAMES = ("--set", "frames.end=1003", "--set", "output.view=Un-tone-mapped",
          "--set", "output.render_resolution=[160,90]")
# The horizon is 0.356 of the frame from the top (ShotCam 10 m up, pitched 4.76° down, 35 mm
# on 36 mm: vertical half-angle 16.1°); the one patch (±100 m) ends 5.7° below it, near 0.53;
# the 5 × 5 patches (±500 m) 1.1° below it, near 0.39. So this band is sea in the preview and
# was the dome without the copies.
BAND = (0.40, 0.50)


@pytest.fixture(scope="module")
def ocean(tmp_path_factory):
    root = tmp_path_factory.mktemp("blender_tiles")
    return {mode: render(EXAMPLES / "ocean.json", root / mode, "--usd-mode", mode, *FRAMES)
            for mode in ("single", "clips")}


# The copies as Blender has them: the instancer object, its instances in the evaluated scene,
# the prototype mesh's cache path, materials and images, and the prototype's evaluated points
# against the original's at two frames.
IMPORT = """
r = celwater_blender.import_stage(sys.argv[1])
scene = bpy.context.scene
tiles = bpy.data.objects["Tiles"]
original = bpy.data.objects["WaterSurface"]
copy = next(o for o in bpy.data.objects if o.type == "MESH" and o is not original and
            any(m.type == "MESH_SEQUENCE_CACHE" and m.object_path.endswith("/Patch/WaterSurface")
                for m in o.modifiers))
def points(obj):
    ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    vs = ev.data.vertices
    return [tuple(round(c, 4) for c in vs[i].co) for i in range(0, len(vs), 97)]
frames = {}
for f in (1001, 1003):
    scene.frame_set(f)
    frames[f] = {"original": points(original), "copy": points(copy)}
instances = sum(1 for i in bpy.context.evaluated_depsgraph_get().object_instances
                if i.is_instance and i.instance_object.original == copy)
def images(obj):
    return sorted(n.image.name + ":" + n.image.source for s in obj.material_slots for n in s.material.node_tree.nodes
                  if n.type == "TEX_IMAGE" and n.image)
emit({"tiles": tiles.type, "modifiers": [m.type for m in tiles.modifiers],
     "instances": instances, "copy_in_render": not copy.users_collection[0].hide_render,
     "materials": [[s.material.name for s in o.material_slots] for o in (original, copy)],
     "same_material": original.material_slots[0].material == copy.material_slots[0].material,
     "images": images(copy), "frames": frames, "instancers": r["instancers"]})
"""


@pytest.mark.parametrize("mode", ["single", "clips"])
def test_copies_import_as_animated_instances_with_the_water_material(ocean, mode):
    got = blender(IMPORT, ocean[mode] / "ocean.usda")
    assert got["tiles"] == "POINTCLOUD" and "NODES" in got["modifiers"], got
    assert got["instances"] == 5 * 5 - 1, got
    assert got["instancers"] == [{"object": "Tiles", "points": 24}], got
    assert got["same_material"] and got["materials"][1] == ["WaterMat"], got
    assert "foam.1001.exr:SEQUENCE" in got["images"], got  # import_stage's sequence, shared
    first, last = got["frames"]["1001"], got["frames"]["1003"]
    assert first["copy"] == first["original"] and last["copy"] == last["original"]
    assert first["copy"] != last["copy"]  # the copies move with the water


# Renders the band below the horizon without the copies (the instancer hidden: the stage as it
# was) and with them, against the preview.
BAND_RENDER = CYCLES_SHOT.replace("bpy.ops.render.render(write_still=True)", "") + ROWS_MEAN + """
out = {"preview": water(sys.argv[4])}
for name, hidden in (("before", True), ("after", False)):
    bpy.data.objects["Tiles"].hide_render = hidden
    scene.render.filepath = sys.argv[2] + f".{name}.png"
    bpy.ops.render.render(write_still=True)
    out[name] = water(scene.render.filepath)
emit(out)
"""


def test_cycles_band_below_the_horizon_is_sea_like_the_preview(ocean, tmp_path):
    """Measured (160 × 90, 8 samples, frame 1002): without the copies the band was the dome's
    pale horizon, brightness 1.43 of the preview's sea and 0.042 away in chromaticity; with them
    1.04 and 0.016 (480 × 270, 16 samples: 1.44, 0.044 against 1.04, 0.015)."""
    out = ocean["single"]
    got = blender(BAND_RENDER, out / "ocean.usda", tmp_path / "blender", 1002,
                  out / "preview" / "ocean.1002.png", *BAND)
    before = compare({"blender": got["before"], "preview": got["preview"]})
    after = compare({"blender": got["after"], "preview": got["preview"]})
    print(f"band {BAND}: before brightness {before[0]:.3f}, chromaticity distance {before[1]:.4f}; "
          f"after {after[0]:.3f}, {after[1]:.4f}")
    assert before[0] > 1.3, ("the band was not sky without the copies", before, got)
    assert 0.85 < after[0] < 1.15 and after[1] < 0.03, (after, got)
