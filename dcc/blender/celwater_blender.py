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
4. The sky: Blender's importer turns the stage's DomeLight into the world's background only
   when the scene has a world, so one is made first when there is none. A dome with an
   environment texture (the caustics' sun, glow and beams) gets its colour space, and its
   file sequence follows the frame like the materials' textures.
5. Colours: celwater's colours are scene-linear in its working space (ACEScg with the built-in
   config), tagged with `colorSpace` metadata; Blender's importer takes every value as its own
   scene-linear space (Linear Rec.709). Every tagged colour the importer copied (the
   materials' colours, the overlay's scale and bias on its Multiply Add node, the world's and
   the lights' colours) is converted, and colour textures get their colour space.
6. Shader displacement (a job's `output.usd_shader_displacement`: a flat coarse mesh, the
   displacement map on its material): Blender's default bump mapping would leave the sea flat,
   so the material gets Cycles' true displacement and its meshes a simple subdivision (4 levels)
   to carry it.
7. The scene's frame range follows the stage, and the shot camera (ShotCam) is the scene's
   camera when the scene had none, so that a first render looks through the shot.
8. The ocean's repeated patches (`/World/FX/Water/Tiles`, a PointInstancer whose prototype
   references the water's Geom: docs/USD_TILES.md) need nothing: Blender 4.4's importer makes
   a point cloud with a Geometry Nodes "Instance on Points" of a hidden prototype collection,
   whose mesh reads its animated points from the stage (a Mesh Sequence Cache on the
   prototype's path, through the clips in clips mode) and has the water's material, so the
   image sequences of 2. drive the copies too. Reported under "instancers".

Returns a dict: the imported objects' names, per sequenced image its name, first and last
frame, the keyed placement nodes, the converted colours and the point instancers (object name,
number of points).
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
    from pxr import UsdLux
    stage = Usd.Stage.Open(path)
    found = {}
    for prim in stage.Traverse():
        if prim.IsA(UsdLux.DomeLight):  # the environment, one file per frame like the textures
            attr = prim.GetAttribute("inputs:texture:file")
        elif prim.IsA(UsdShade.Shader):
            attr = prim.GetAttribute("inputs:file")
        else:
            continue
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
    """(material or world, node) for every Image or Environment Texture node showing `image`."""
    for owner in list(bpy.data.materials) + list(bpy.data.worlds):
        if not owner.use_nodes:
            continue
        for node in owner.node_tree.nodes:
            if node.type in ("TEX_IMAGE", "TEX_ENVIRONMENT") and node.image == image:
                yield owner, node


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


# Working spaces to Blender's scene-linear Linear Rec.709 (D65): ACEScg (AP1, D60) through the
# Bradford adaptation, as celwater's built-in config's reference transforms do.
_TO_REC709 = {
    "ACEScg": ((1.70505, -0.62179, -0.08326),
               (-0.13026, 1.14080, -0.01055),
               (-0.02400, -0.12897, 1.15297)),
}
_REC709 = ("Linear Rec.709", "lin_rec709", "Linear Rec.709 (sRGB)", "scene_linear")


def _convert(value, space):
    """`value` (3 or more floats: the first three a colour in `space`) in Linear Rec.709; None
    for a space Blender's side has no matrix for (left alone)."""
    if space in _REC709:
        return list(value)
    m = _TO_REC709.get(space)
    if m is None:
        return None
    rgb = [sum(m[i][k] * value[k] for k in range(3)) for i in range(3)]
    return rgb + list(value[3:])


def _tagged_colours(path):
    """What the stage tags with a colour space, from the USD itself (usd-core's `pxr`): per
    material name {Surface input name: (value, space)}, per texture file {"scale"/"bias":
    (value, space)} and "colour texture": space, per light name (value, space). Empty without
    `pxr`."""
    try:
        from pxr import Usd, UsdLux, UsdShade
    except ImportError:
        return {}, {}, {}
    stage = Usd.Stage.Open(path)
    materials, textures, lights = {}, {}, {}
    for prim in stage.Traverse():
        tagged = {a.GetName().split(":", 1)[-1]: (a.Get(), a.GetColorSpace())
                  for a in prim.GetAttributes()
                  if a.HasColorSpace() and a.GetName().startswith("inputs:")}
        if prim.IsA(UsdLux.DomeLight) or prim.IsA(UsdLux.DistantLight):
            if "color" in tagged:
                lights[prim.GetName()] = tagged["color"]
            env = tagged.get("texture:file")  # the dome's environment: a colour texture
            if env and env[0] and env[0].resolvedPath:
                textures[os.path.normpath(env[0].resolvedPath)] = {"colour texture": env[1]}
        elif prim.IsA(UsdShade.Shader) and prim.GetAttribute("info:id").Get() == "UsdUVTexture":
            file = tagged.pop("file", None)
            default = prim.GetAttribute("inputs:file").Get()
            if default and default.resolvedPath:
                if file:
                    tagged["colour texture"] = file[1]
                textures[os.path.normpath(default.resolvedPath)] = tagged
        elif prim.IsA(UsdShade.Shader):
            materials.setdefault(prim.GetParent().GetName(), {}).update(tagged)
    return materials, textures, lights


_SOCKETS = {"diffuseColor": "Base Color", "emissiveColor": "Emission Color"}


def _set_converted(socket, value, space, done, what):
    rgb = _convert(value, space)
    if rgb is not None:
        socket.default_value = (rgb + [1.0])[:len(socket.default_value)]
        done.append(what)


def _convert_materials(materials, textures, done):
    for mat in bpy.data.materials:
        if not mat.use_nodes or mat.name not in materials:
            continue
        for node in mat.node_tree.nodes:
            if node.type == "BSDF_PRINCIPLED":
                for name, (value, space) in materials[mat.name].items():
                    socket = node.inputs.get(_SOCKETS.get(name, ""))
                    if socket is not None and not socket.is_linked:
                        _set_converted(socket, value, space, done, f"{mat.name}.{name}")
            if node.type != "TEX_IMAGE" or not node.image:
                continue
            tagged = textures.get(os.path.normpath(bpy.path.abspath(node.image.filepath)), {})
            if "colour texture" in tagged:
                _set_image_space(node.image, tagged["colour texture"], done)
            # The importer's Multiply Add of UsdUVTexture's scale and bias: inputs 1 and 2.
            for link in node.outputs["Color"].links:
                math = link.to_node
                if math.type == "VECT_MATH" and math.operation == "MULTIPLY_ADD":
                    for index, name in ((1, "scale"), (2, "bias")):
                        if name in tagged:
                            _set_converted(math.inputs[index], tagged[name][0], tagged[name][1],
                                           done, f"{mat.name}.{node.image.name}.{name}")


def _set_image_space(image, space, done):
    names = [c.name for c in bpy.types.ColorManagedInputColorspaceSettings.bl_rna
             .properties["name"].enum_items]
    if space in names and image.colorspace_settings.name != space:
        image.colorspace_settings.name = space
        done.append(f"{image.name} as {space}")


def _convert_world_texture(textures, done):
    """The dome's environment image gets the colour space its file is tagged with."""
    world = bpy.context.scene.world
    if not world or not world.use_nodes:
        return
    for node in world.node_tree.nodes:
        if node.type == "TEX_ENVIRONMENT" and node.image:
            tagged = textures.get(os.path.normpath(bpy.path.abspath(node.image.filepath)), {})
            if "colour texture" in tagged:
                _set_image_space(node.image, tagged["colour texture"], done)


def _displace_coarse_meshes(done):
    """A material whose Surface has a displacement (celwater's coarse-mesh option: the mesh is
    flat, the map lifts it) gets Cycles' true displacement, and the meshes using it a simple
    subdivision to carry it: Blender's default is bump mapping only, which leaves the sea flat."""
    for mat in bpy.data.materials:
        if not mat.use_nodes or not any(n.type == "DISPLACEMENT" for n in mat.node_tree.nodes):
            continue
        mat.displacement_method = "DISPLACEMENT"
        for obj in bpy.data.objects:
            if obj.type == "MESH" and mat.name in [s.material.name for s in obj.material_slots
                                                    if s.material]:
                if not any(m.type == "SUBSURF" for m in obj.modifiers):
                    sub = obj.modifiers.new("celwater displacement", "SUBSURF")
                    sub.subdivision_type = "SIMPLE"
                    sub.levels = sub.render_levels = 4
                done.append(f"{obj.name} displaced by {mat.name}")


def _convert_lights(lights, done):
    for obj in bpy.data.objects:
        if obj.type == "LIGHT" and obj.name in lights:
            value, space = lights[obj.name]
            rgb = _convert(value, space)
            if rgb is not None:
                obj.data.color = rgb[:3]
                done.append(obj.name)
    world = bpy.context.scene.world
    sky = next((v for k, v in lights.items() if k not in bpy.data.objects), None)
    if world and world.use_nodes and sky:
        for node in world.node_tree.nodes:
            if node.type == "BACKGROUND" and not node.inputs["Color"].is_linked:
                _set_converted(node.inputs["Color"], sky[0], sky[1], done, "world")


def import_stage(path, *, scale=1.0):
    """Imports the celwater stage at `path` with Blender's own USD importer and turns every
    time-sampled texture into an image sequence that follows the frame. Returns what it did."""
    path = os.path.abspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(path)
    before = set(bpy.data.objects.keys())
    scene = bpy.context.scene
    if scene.world is None:  # the importer puts the DomeLight into an existing world only
        scene.world = bpy.data.worlds.new("World")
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
    materials, textures, lights = _tagged_colours(path)
    converted = []
    _convert_materials(materials, textures, converted)
    _convert_world_texture(textures, converted)
    _convert_lights(lights, converted)
    _displace_coarse_meshes(converted)
    if scene.camera is None and "ShotCam" in bpy.data.objects:
        scene.camera = bpy.data.objects["ShotCam"]
    instancers = [{"object": name, "points": len(bpy.data.objects[name].data.points)}
                  for name in imported if bpy.data.objects[name].type == "POINTCLOUD"
                  and any(m.type == "NODES" for m in bpy.data.objects[name].modifiers)]
    return {"objects": imported, "sequences": sequences, "placements": placements,
            "converted": converted, "instancers": instancers}
