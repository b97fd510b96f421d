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
3. The scene's frame range follows the stage, and the shot camera (ShotCam) is the scene's
   camera when the scene had none, so that a first render looks through the shot.

Returns a dict: the imported objects' names, and per sequenced image its name, first and last
frame.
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
    scene = bpy.context.scene
    if scene.camera is None and "ShotCam" in bpy.data.objects:
        scene.camera = bpy.data.objects["ShotCam"]
    return {"objects": imported, "sequences": sequences}
