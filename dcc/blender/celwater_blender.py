"""celwater stages in Blender: Blender's own USD importer, then the fix-ups Blender needs.

    import celwater_blender
    celwater_blender.import_stage("out/ocean/ocean.usda")

Runs in Blender (the Python console, `blender -b -P`, or PyPI's `bpy` 4.4 module). What it does:

1. `bpy.ops.wm.usd_import` on the stage (Blender's importer, untouched): meshes with their
   animated points, the camera, the sun, the UsdPreviewSurface materials.
2. Time-sampled textures: celwater writes one EXR per frame and samples `inputs:file` per frame
   (USD has no frame token), but Blender's importer reads `inputs:file` at its default time only,
   so every texture would show the first frame. Each image whose file is a frame of a
   `<layer>.<frame>.exr` sequence that the stage samples becomes an image sequence that follows
   the scene frame (file number = scene frame), refreshed on frame change.
3. Placements sampled over time (the wake's map follows its ship through a UsdTransform2d whose
   inputs change every frame): the Mapping node Blender makes of it is keyed at every frame.
4. The scene's frame range follows the stage, and the shot camera (ShotCam) is the scene's
   camera when the scene had none, so that a first render looks through the shot.

Returns a dict: the imported objects' names, per sequenced image its name, first and last
frame, and the keyed placement nodes.
"""
from __future__ import annotations

import os
import re

import bpy

_FRAME = re.compile(r"^(?P<stem>.*?)\.(?P<frame>\d+)\.(?P<ext>exr|png|tif|tiff|jpg)$", re.IGNORECASE)


def _sampled_textures(path):
    """Texture files the stage samples over time, from the USD itself when the `pxr` module is
    at hand: {absolute first file: sorted frame numbers}. None when it is not (then the files on
    disk decide)."""
    try:
        from pxr import Usd, UsdShade  # usd-core; Blender's own USD is not exposed to Python
    except ImportError:
        return None
    stage = Usd.Stage.Open(path)
    found = {}
    for prim in stage.Traverse():
        if not prim.IsA(UsdShade.Shader):
            continue
        attr = prim.GetAttribute("inputs:file")
        if not attr or attr.GetNumTimeSamples() < 2:
            continue
        frames = []
        default = attr.Get()
        for t in attr.GetTimeSamples():
            frames.append(int(round(t)))
        if default is not None and default.resolvedPath:
            found[os.path.normpath(default.resolvedPath)] = sorted(frames)
    return found


def _sequence_frames(filepath):
    """Frame numbers of the files of `filepath`'s sequence on disk (same stem, same padding)."""
    m = _FRAME.match(os.path.basename(filepath))
    if not m:
        return []
    folder = os.path.dirname(filepath)
    pad = len(m.group("frame"))
    frames = []
    for name in os.listdir(folder):
        n = _FRAME.match(name)
        if n and n.group("stem") == m.group("stem") and n.group("ext") == m.group("ext") \
                and len(n.group("frame")) == pad:
            frames.append(int(n.group("frame")))
    return sorted(frames)


def _image_users(image):
    """(material, node) for every Image Texture node showing `image`."""
    for mat in bpy.data.materials:
        if not mat.use_nodes:
            continue
        for node in mat.node_tree.nodes:
            if node.type == "TEX_IMAGE" and node.image == image:
                yield mat, node


def _sampled_placements(path):
    """UsdTransform2d shaders whose inputs are sampled over time (a map that follows a ship):
    [(material name, texture file at default time, {frame: (scale, rotation, translation)})].
    Empty without the `pxr` module."""
    try:
        from pxr import Usd, UsdShade
    except ImportError:
        return []
    stage = Usd.Stage.Open(path)
    found = []
    for prim in stage.Traverse():
        if not prim.IsA(UsdShade.Shader) or prim.GetAttribute("info:id").Get() != "UsdTransform2d":
            continue
        attrs = [prim.GetAttribute(f"inputs:{n}") for n in ("scale", "rotation", "translation")]
        times = sorted({t for a in attrs if a for t in a.GetTimeSamples()})
        if not times:
            continue
        # The texture this placement feeds (its st input connects to the placement).
        texture = None
        for other in prim.GetParent().GetChildren():
            st = UsdShade.Shader(other).GetInput("st") if other.IsA(UsdShade.Shader) else None
            if st and any(s.source.GetPrim() == prim for s in st.GetConnectedSources()[0]):
                file = other.GetAttribute("inputs:file").Get()
                texture = os.path.normpath(file.resolvedPath) if file else None
        samples = {int(round(t)): tuple(a.Get(t) for a in attrs) for t in times}
        found.append((prim.GetParent().GetName(), texture, samples))
    return found


def _animate_placements(path):
    """Blender's importer turns a UsdTransform2d into a Mapping node with its default values
    only: key the node's scale, rotation and location at every sampled frame instead (the
    Mapping node's point type applies them in UsdTransform2d's order). Returns the keyed nodes."""
    import math
    keyed = []
    for material, texture, samples in _sampled_placements(path):
        mat = bpy.data.materials.get(material)
        if not mat or not mat.use_nodes:
            continue
        for link in mat.node_tree.links:
            node, target = link.from_node, link.to_node
            if node.type != "MAPPING" or target.type != "TEX_IMAGE" or not target.image:
                continue
            file = os.path.normpath(bpy.path.abspath(target.image.filepath))
            if texture and file != texture:
                continue
            for frame, (scale, rotation, translation) in sorted(samples.items()):
                node.inputs["Scale"].default_value = (scale[0], scale[1], 1.0)
                node.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(rotation))
                node.inputs["Location"].default_value = (translation[0], translation[1], 0.0)
                for name in ("Scale", "Rotation", "Location"):
                    node.inputs[name].keyframe_insert("default_value", frame=frame)
            # Hold each frame's value (no easing between frames).
            for curve in (mat.node_tree.animation_data.action.fcurves
                          if mat.node_tree.animation_data and mat.node_tree.animation_data.action
                          else []):
                for point in curve.keyframe_points:
                    point.interpolation = "CONSTANT"
            keyed.append({"material": material, "node": node.name, "frames": len(samples)})
    return keyed


def import_stage(path, *, scale=1.0):
    """Imports the celwater stage at `path` with Blender's own USD importer and turns every
    time-sampled texture into an image sequence that follows the frame. Returns what it did."""
    path = os.path.abspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(path)
    before = set(bpy.data.objects.keys())
    result = bpy.ops.wm.usd_import(filepath=path, scale=scale, set_frame_range=True,
                                   import_usd_preview=True, set_material_blend=True)
    if "FINISHED" not in result:
        raise RuntimeError(f"Blender's USD importer failed on {path}: {result}")
    imported = sorted(set(bpy.data.objects.keys()) - before)

    sampled = _sampled_textures(path)
    sequences = []
    for image in bpy.data.images:
        if image.source != "FILE" or not image.filepath:
            continue
        file = os.path.normpath(bpy.path.abspath(image.filepath))
        if sampled is not None:
            frames = sampled.get(file)
            if not frames:
                continue
        else:
            frames = _sequence_frames(file)
            if len(frames) < 2:
                continue
        image.source = "SEQUENCE"
        for _, node in _image_users(image):
            user = node.image_user
            # File number = scene frame: Blender shows file (frame - start + 1 + offset).
            user.frame_start = 1
            user.frame_offset = 0
            user.frame_duration = frames[-1]
            user.use_cyclic = False
            user.use_auto_refresh = True
        sequences.append({"image": image.name, "file": file, "first": frames[0],
                          "last": frames[-1]})
    placements = _animate_placements(path)
    scene = bpy.context.scene
    if scene.camera is None and "ShotCam" in bpy.data.objects:
        scene.camera = bpy.data.objects["ShotCam"]
    return {"objects": imported, "sequences": sequences, "placements": placements}
