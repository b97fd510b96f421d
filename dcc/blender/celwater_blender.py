"""celwater stages in Blender: Blender's own USD importer, then what Blender needs besides.

    import celwater_blender
    celwater_blender.import_stage("out/ocean/ocean.usda")

Runs in any Blender 4.4 (the Python console, `blender -b -P`, PyPI's `bpy` module, the add-on in
this folder: File > Import > celwater stage), with or without usd-core's `pxr` importable: it
never opens the stage itself. What the importer leaves out it reads from the facts celwater
writes beside the stage, `NAME.dcc.json` (src/io/usd/dcc_facts.h has the format), with `json`.
A stage without them (older than the facts, or copied without them) is refused before anything
is imported: ImportError naming the fix. So is one whose colours it cannot convert. Whatever
fails after the import started is undone (every datablock the import made is removed), so an
import either happens whole or not at all.

1. `bpy.ops.wm.usd_import` on the stage (Blender's importer, untouched): meshes with their
   animated points, the camera, the sun, the UsdPreviewSurface materials.
2. Time-sampled textures: celwater writes one EXR per frame and samples `inputs:file` per frame
   (USD has no frame token), but Blender's importer reads `inputs:file` at its default time only,
   so every texture would show the first frame. Each image of a texture the facts list becomes
   an image sequence that follows the scene frame (file number = scene frame).
3. Placements sampled over time (the wake's map follows its ship through a UsdTransform2d whose
   inputs change every frame): the Mapping node Blender makes of it is keyed at every frame,
   holding each frame's value.
4. The sky: Blender's importer turns the stage's DomeLight into the world's background only
   when the scene has a world, so one is made first when there is none. The dome's environment
   image gets its colour space and follows the frame like the materials' textures.
5. Colours: celwater's colours are scene-linear in its working space (ACEScg with the built-in
   config), tagged with `colorSpace`; Blender's importer takes every value as Linear Rec.709.
   Every tagged colour (the facts list them: materials, the overlays' scale and bias, lights,
   the world) is converted by the matrix the export wrote, and colour textures get their space.
6. Shader displacement (a job's `output.usd_shader_displacement`: a flat coarse mesh, the
   displacement map on its material): the material gets Cycles' true displacement and its
   meshes a simple subdivision (4 levels) to carry it.
7. The cel look: for each material the facts describe, a node tree of Blender's own nodes that
   shades as celwater's preview does (Cycles and EEVEE alike): the bands of the sun's elevation
   (the sun is the imported Sun light, read by drivers: turn it and the bands follow), the
   Fresnel sky cut into bands, the glint, flat foam from the stage's maps, the haze; the
   caustics' plane fading with distance. It becomes the material's active output; the
   imported UsdPreviewSurface stays in the same material, on an inactive output (`look=
   "preview_surface"` keeps that one active instead).
8. The scene's frame range follows the stage, and ShotCam becomes the scene camera.
9. The height fields (`/World/FX/WaterHeight`) import as a Volume of VDB sequences: data, not a
   density, so they are kept out of renders (EEVEE would draw the slab as fog over the shot).
10. The ocean's repeated patches (`/World/FX/Water/Tiles`, a PointInstancer) need nothing:
   Blender 4.4 makes a point cloud instancing the prototype, whose mesh follows the frame and
   has the water's material, so 2. and 7. drive the copies too. Reported under "instancers".

Returns a dict: the imported objects' names, per sequenced image its name, file, first and last
frame, the keyed placement nodes, the converted colours, the cel looks built, the volumes kept
out of renders and the point instancers.
"""
from __future__ import annotations

import json
import math
import os
import re

import bpy

FACTS_FORMAT = "celwater-dcc"
FACTS_VERSION = 1

# The datablocks an import may make: removed again when it fails half way.
_KINDS = ("objects", "meshes", "materials", "images", "worlds", "node_groups", "cameras", "lights",
          "collections", "actions", "volumes", "pointclouds", "curves")
_UNIQUE = re.compile(r"\.\d{3,}$")  # Blender's suffix for a name already taken


def facts_path(stage):
    """The facts file beside `stage` (`OUT/NAME.usda` -> `OUT/NAME.dcc.json`)."""
    return os.path.splitext(os.path.abspath(stage))[0] + ".dcc.json"


def read_facts(stage):
    """The facts celwater wrote beside `stage`; ImportError naming the fix when there are none
    or they are of another version."""
    path = facts_path(stage)
    if not os.path.isfile(path):
        raise ImportError(
            f"{path} is missing: celwater writes it beside the stage with the USD output, and "
            "this helper needs it (what Blender's importer leaves out: texture sequences, "
            "placements, colour spaces, the cel look). Copy the whole output folder, or render "
            "the job again with this celwater (celwater render JOB --out OUT)")
    with open(path, encoding="utf-8") as f:
        try:
            facts = json.load(f)
        except ValueError as e:
            raise ImportError(f"{path} is not JSON ({e}): render the job again") from e
    if facts.get("format") != FACTS_FORMAT or facts.get("version") != FACTS_VERSION:
        raise ImportError(
            f"{path} is {facts.get('format')!r} version {facts.get('version')!r}; this helper reads "
            f"{FACTS_FORMAT!r} version {FACTS_VERSION}: use the dcc/blender of the celwater that "
            "wrote the stage")
    return facts


class _Facts:
    """The facts of one stage, with its folder, its colour conversion and lookups by prim."""

    def __init__(self, stage, facts):
        self.dir = os.path.dirname(os.path.abspath(stage))
        self.raw = facts
        self.frames = facts["frames"]
        space, m = facts["working_space"], facts["to_linear_rec709"]
        if space and m is None:
            raise ImportError(
                f"the stage's colours are in {space}, which its colour config cannot turn into "
                "linear Rec.709 (Blender's scene-linear space): render it with a config that has "
                "one (celwater's built-in has)")
        if space:
            names = [c.name for c in bpy.types.ColorManagedInputColorspaceSettings.bl_rna
                     .properties["name"].enum_items]
            if space not in names:
                raise ImportError(
                    f"the stage's colour textures are in {space}, which Blender's colour "
                    f"configuration does not have ({', '.join(names)}): render it with "
                    "output.colorspace set to one of those (e.g. ACEScg)")
        self.space, self.matrix = space, m

    def rec709(self, value):
        """`value` (3 or more floats: a colour in the working space) in Linear Rec.709."""
        v = list(value)
        if not self.space:
            return v
        m = self.matrix
        return [sum(m[i][k] * v[k] for k in range(3)) for i in range(3)] + v[3:]

    def file(self, relative):
        return os.path.normpath(os.path.join(self.dir, relative))


def _ids():
    return {kind: {i.as_pointer() for i in getattr(bpy.data, kind)} for kind in _KINDS}


def _new_ids(before, kind):
    return [i for i in getattr(bpy.data, kind) if i.as_pointer() not in before[kind]]


def _rollback(before, scene, settings):
    """Removes every datablock made since `before` and restores the scene's settings."""
    doomed = [i for kind in _KINDS for i in _new_ids(before, kind)]
    bpy.data.batch_remove(doomed)
    for name, value in settings.items():
        setattr(scene, name, value)


def _by_prim_name(ids):
    """{USD prim name: datablock} for what the importer made (names may carry '.001')."""
    out = {}
    for i in ids:
        out.setdefault(_UNIQUE.sub("", i.name), i)
    return out


def _prim_material(prim):
    """The material prim's name of a shader prim path `/.../Looks/<Mat>/<Shader>`."""
    return prim.rsplit("/", 2)[-2]


# ---- 2. sequences and 3. placements -------------------------------------------------------

def _image_users(image):
    """Image and Environment Texture nodes showing `image`, in materials and worlds."""
    for owner in list(bpy.data.materials) + list(bpy.data.worlds):
        if owner.use_nodes:
            for node in owner.node_tree.nodes:
                if node.type in ("TEX_IMAGE", "TEX_ENVIRONMENT") and node.image == image:
                    yield node


def _follow_frame(image, frames):
    """`image` (a frame of a celwater texture) as a sequence whose file number is the frame."""
    image.source = "SEQUENCE"
    for node in _image_users(image):
        user = node.image_user
        # Blender shows file (frame - start + 1 + offset): start 1, offset 0 give the frame.
        user.frame_start = 1
        user.frame_offset = 0
        user.frame_duration = frames[-1]
        user.use_cyclic = False
        user.use_auto_refresh = True


def _images_by_file(images):
    return {os.path.normpath(bpy.path.abspath(i.filepath)): i for i in images
            if i.source in ("FILE", "SEQUENCE") and i.filepath}


def _key_mapping(tree, node, placement):
    """A Mapping node set to a UsdTransform2d's value, keyed at each sampled frame (held: no
    easing between frames). Point mapping applies scale, rotation, translation in that order,
    as UsdTransform2d does."""
    def put(sx, sy, rotation, tx, ty):
        node.inputs["Scale"].default_value = (sx, sy, 1.0)
        node.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(rotation))
        node.inputs["Location"].default_value = (tx, ty, 0.0)
    put(*placement["scale"], placement["rotation"], *placement["translation"])
    for frame, sx, sy, rotation, tx, ty in placement["samples"]:
        put(sx, sy, rotation, tx, ty)
        for name in ("Scale", "Rotation", "Location"):
            node.inputs[name].keyframe_insert("default_value", frame=frame)
    action = tree.animation_data.action if tree.animation_data else None
    prefix = f'nodes["{node.name}"]'
    for curve in (action.fcurves if action else []):
        if curve.data_path.startswith(prefix):
            for point in curve.keyframe_points:
                point.interpolation = "CONSTANT"
    return len(placement["samples"])


def _importer_mappings(facts, materials, images):
    """The importer's Mapping nodes of sampled placements, keyed (the map follows its ship)."""
    keyed = []
    for prim, placement in facts.raw["placements"].items():
        if not placement["samples"]:
            continue  # the importer set the one value already
        mat = materials.get(_prim_material(prim))
        image = images.get(facts.file(facts.raw["textures"][placement["texture"]]["file"]))
        if not mat or not image:
            continue
        for link in mat.node_tree.links:
            if link.from_node.type == "MAPPING" and link.to_node.type == "TEX_IMAGE" \
                    and link.to_node.image == image:
                frames = _key_mapping(mat.node_tree, link.from_node, placement)
                keyed.append({"material": mat.name, "node": link.from_node.name, "frames": frames})
    return keyed


# ---- 4. and 5. colours --------------------------------------------------------------------

_SOCKETS = {"diffuseColor": "Base Color", "emissiveColor": "Emission Color"}


def _set(socket, rgb):
    socket.default_value = (list(rgb) + [1.0])[:len(socket.default_value)]


def _convert_colours(facts, materials, images, lights, world):
    """Every colour the stage tags, converted into Blender's scene-linear space where the
    importer put it; colour textures get the working space. Returns what was converted."""
    done = []
    tex_images = {prim: images.get(facts.file(t["file"])) for prim, t in facts.raw["textures"].items()}
    for prim, t in facts.raw["textures"].items():
        if t["colour"] and tex_images[prim] is not None:
            tex_images[prim].colorspace_settings.name = facts.space
            done.append(f"{tex_images[prim].name} as {facts.space}")
    for key, value in sorted(facts.raw["colours"].items()):
        prim, attribute = key.split(".", 1)
        name = attribute.split(":", 1)[-1]
        rgb = facts.rec709(value)
        if prim.startswith("/World/Lights/"):
            light = lights.get(prim.rsplit("/", 1)[-1])
            if light is not None:
                light.data.color = rgb[:3]
                done.append(light.name)
            elif world is not None:  # the dome: the world's background
                for node in world.node_tree.nodes:
                    if node.type == "BACKGROUND" and not node.inputs["Color"].is_linked:
                        _set(node.inputs["Color"], rgb)
                        done.append("world")
            continue
        mat = materials.get(_prim_material(prim))
        if mat is None:
            continue
        if name in _SOCKETS:
            for node in mat.node_tree.nodes:
                if node.type == "BSDF_PRINCIPLED" and not node.inputs[_SOCKETS[name]].is_linked:
                    _set(node.inputs[_SOCKETS[name]], rgb)
                    done.append(f"{mat.name}.{name}")
        elif name in ("scale", "bias") and tex_images.get(prim) is not None:
            # The importer's Multiply Add of UsdUVTexture's scale and bias: inputs 1 and 2.
            for node in mat.node_tree.nodes:
                if node.type == "TEX_IMAGE" and node.image == tex_images[prim]:
                    for link in node.outputs["Color"].links:
                        m = link.to_node
                        if m.type == "VECT_MATH" and m.operation == "MULTIPLY_ADD":
                            _set(m.inputs[1 if name == "scale" else 2], rgb[:3])
                            done.append(f"{mat.name}.{node.image.name}.{name}")
    return done


# ---- 6. shader displacement ---------------------------------------------------------------

def _displace_coarse_meshes(materials, objects, done):
    """A material whose Surface has a displacement (celwater's coarse-mesh option: the mesh is
    flat, the map lifts it) gets Cycles' true displacement, and the meshes using it a simple
    subdivision to carry it: Blender's default is bump mapping only, which leaves the sea flat."""
    for mat in materials:
        if not mat.use_nodes or not any(n.type == "DISPLACEMENT" for n in mat.node_tree.nodes):
            continue
        mat.displacement_method = "DISPLACEMENT"
        for obj in objects:
            if obj.type == "MESH" and mat in [s.material for s in obj.material_slots]:
                if not any(m.type == "SUBSURF" for m in obj.modifiers):
                    sub = obj.modifiers.new("celwater displacement", "SUBSURF")
                    sub.subdivision_type = "SIMPLE"
                    sub.levels = sub.render_levels = 4
                done.append(f"{obj.name} displaced by {mat.name}")


# ---- 7. the cel look ----------------------------------------------------------------------

class _Nodes:
    """Builds shader nodes into one material, inside a frame labelled as the cel look."""

    def __init__(self, mat):
        self.tree = mat.node_tree
        self.frame = self.tree.nodes.new("NodeFrame")
        self.frame.label = self.frame.name = "celwater cel look"
        self.count = 0

    def new(self, kind, **props):
        node = self.tree.nodes.new(kind)
        node.parent = self.frame
        node.location = (200 * (self.count % 12), -160 * (self.count // 12))
        self.count += 1
        for key, value in props.items():
            setattr(node, key, value)
        return node

    def feed(self, socket, value):
        """A socket's input: another socket (linked), a number or a colour / vector."""
        if isinstance(value, bpy.types.NodeSocket):
            self.tree.links.new(value, socket)
        elif not hasattr(socket.default_value, "__len__"):
            socket.default_value = value
        elif isinstance(value, (int, float)):
            socket.default_value = [value] * len(socket.default_value)
        else:
            socket.default_value = (list(value) + [1.0])[:len(socket.default_value)]

    def math(self, op, a, b=None, clamp=False):
        node = self.new("ShaderNodeMath", operation=op, use_clamp=clamp)
        self.feed(node.inputs[0], a)
        if b is not None:
            self.feed(node.inputs[1], b)
        return node.outputs[0]

    def vec(self, op, a, b=None, scale=None):
        node = self.new("ShaderNodeVectorMath", operation=op)
        self.feed(node.inputs[0], a)
        if b is not None:
            self.feed(node.inputs[1], b)
        if scale is not None:
            self.feed(node.inputs["Scale"], scale)
        return node.outputs["Value" if op in ("DOT_PRODUCT", "LENGTH") else "Vector"]

    def mix(self, factor, a, b):
        """a + (b − a) · factor, colours (a, b sockets or RGB triples)."""
        node = self.new("ShaderNodeMix", data_type="RGBA", clamp_factor=False)
        self.feed(node.inputs[0], factor)
        self.feed(node.inputs[6], a)
        self.feed(node.inputs[7], b)
        return node.outputs[2]

    def scaled(self, colour, factor):
        return self.vec("SCALE", colour, scale=factor)

    def separate(self, vector, axis):
        node = self.new("ShaderNodeSeparateXYZ")
        self.feed(node.inputs[0], vector)
        return node.outputs["XYZ".index(axis)]


def _texture(nodes, facts, images, prim, placements, uv):
    """An Image Texture node of the stage's texture `prim` (its image a sequence), placed as the
    stage places it: (Color, Alpha) sockets."""
    t = facts.raw["textures"][prim]
    path = facts.file(t["file"])
    image = images.get(path)
    if image is None:
        image = images[path] = bpy.data.images.load(path, check_existing=True)
        image.colorspace_settings.name = facts.space if t["colour"] else "Non-Color"
    node = nodes.new("ShaderNodeTexImage", image=image, interpolation="Linear",
                     extension="CLIP" if t["wrap"] == "black" else "REPEAT")
    node.image.alpha_mode = "CHANNEL_PACKED"  # premultiplied colour and A stay as written
    _follow_frame(image, facts.frames)
    vector = uv
    placement = next((p for p in placements.values() if p["texture"] == prim), None)
    if placement is not None:
        mapping = nodes.new("ShaderNodeMapping", vector_type="POINT")
        nodes.feed(mapping.inputs["Vector"], uv)
        _key_mapping(nodes.tree, mapping, placement)
        vector = mapping.outputs["Vector"]
    nodes.feed(node.inputs["Vector"], vector)
    return node.outputs["Color"], node.outputs["Alpha"]


def _sun_direction(nodes, cel, lights):
    """Towards the sun in Blender's space: the imported Sun light's +Z axis, through drivers
    (a lighter turning the sun turns the bands), else the export's direction."""
    node = nodes.new("ShaderNodeCombineXYZ")
    light = lights.get((cel.get("sun") or "").rsplit("/", 1)[-1])
    if light is None:
        x, y, z = cel.get("sun_towards") or (0.0, 1.0, 0.0)
        node.inputs[0].default_value, node.inputs[1].default_value, node.inputs[2].default_value = x, -z, y
        return node.outputs[0]
    for i in range(3):
        driver = node.inputs[i].driver_add("default_value").driver
        driver.type = "SCRIPTED"
        driver.expression = "axis"  # a simple expression: evaluated without Python scripts
        var = driver.variables.new()
        var.name, var.type = "axis", "SINGLE_PROP"
        var.targets[0].id_type = "OBJECT"
        var.targets[0].id = light
        var.targets[0].data_path = f"matrix_world[2][{i}]"  # column 2: the light's +Z
    return node.outputs[0]


def _bands(nodes, value, bands):
    """quantize(): `bands` flat levels of a value in [0, 1] (0 = smooth, 1 = all lit)."""
    if bands <= 0:
        return value
    if bands == 1:
        return 1.0
    level = nodes.math("MINIMUM", nodes.math("FLOOR", nodes.math("MULTIPLY", value, float(bands))),
                       float(bands - 1))
    return nodes.math("DIVIDE", level, float(bands - 1))


def _haze(nodes, colour, cel, horizon, scale):
    if cel["haze_distance"] <= 0:
        return colour
    distance = nodes.new("ShaderNodeCameraData").outputs["View Distance"]
    fade = nodes.math("EXPONENT", nodes.math("DIVIDE", distance, -cel["haze_distance"] * scale))
    return nodes.mix(nodes.math("SUBTRACT", 1.0, fade), colour, horizon)


def _water(nodes, facts, cel, textures, lights, scale):
    """The core shot renderer's water seen from above (src/core/render/shot.cpp, surface()),
    term by term; constants are worked out in the working space, then converted."""
    c = lambda v: facts.rec709(v)  # noqa: E731
    tint = cel["sun_tint"] if cel.get("sun_tint") else [1.0, 1.0, 1.0]
    geometry = nodes.new("ShaderNodeNewGeometry")
    normal, incoming = geometry.outputs["Normal"], geometry.outputs["Incoming"]
    sun = _sun_direction(nodes, cel, lights)
    bands = cel["bands"]
    band = _bands(nodes, nodes.math("MAXIMUM", nodes.vec("DOT_PRODUCT", normal, sun), 0.0), bands)
    out = nodes.mix(band, c(cel["deep"]), c([s * t for s, t in zip(cel["shallow"], tint)]))
    # The sky's reflection by Fresnel (Schlick, water), cut into as many bands.
    facing = nodes.math("MAXIMUM", nodes.vec("DOT_PRODUCT", normal, incoming), 0.0)
    grazing = nodes.math("SUBTRACT", 1.0, nodes.math("MINIMUM", facing, 1.0))
    fresnel = nodes.math("MULTIPLY_ADD", nodes.math("POWER", grazing, 5.0), 0.98)
    nodes.feed(fresnel.node.inputs[2], 0.02)
    if bands > 0:
        fresnel = nodes.math("DIVIDE", nodes.math("FLOOR", nodes.math("MULTIPLY", fresnel, float(bands))),
                             float(bands))
    mirror = nodes.vec("REFLECT", nodes.vec("SCALE", incoming, scale=-1.0), normal)
    up = nodes.math("SQRT", nodes.math("MAXIMUM", nodes.separate(mirror, "Z"), 0.0))
    out = nodes.mix(fresnel, out, nodes.mix(up, c(cel["sky_horizon"]), c(cel["sky_zenith"])))
    if cel["glint_strength"] > 0:
        near = nodes.math("GREATER_THAN", nodes.vec("DOT_PRODUCT", mirror, sun),
                          math.cos(math.radians(max(0.0, cel["glint_size"]))))
        glint = c([t * cel["glint_strength"] for t in tint])
        out = nodes.vec("ADD", out, nodes.scaled(glint, near))
    # Foam: the largest of the masks, lit by the same band.
    foam = None
    for mask in cel["foam_masks"]:
        colour, alpha = textures(mask["texture"])
        value = alpha if mask["channel"] == "A" else nodes.separate(colour, "X")
        foam = value if foam is None else nodes.math("MAXIMUM", foam, value)
    if foam is not None:
        shadow = cel["foam_shadow"]
        lit = nodes.mix(band, c([f * shadow for f in cel["foam"]]),
                        c([f * t for f, t in zip(cel["foam"], tint)]))
        out = nodes.mix(nodes.math("MINIMUM", foam, 1.0), out, lit)
    out, _ = _over(nodes, out, cel, textures, 1.0)
    return _haze(nodes, out, cel, c(cel["sky_horizon"]), scale)


def _over(nodes, out, cel, textures, fade):
    """The colour layers over `out`, premultiplied: out · (1 − A · o) + rgb · o, o their opacity
    × fade. Returns the colour and what the layers leave of what lies under them (None: no
    layer)."""
    keeps = None
    for prim in cel["over"]:
        rgb, alpha = textures(prim)
        o = nodes.math("MULTIPLY", fade, cel["over_opacity"]) if isinstance(fade, bpy.types.NodeSocket) \
            else cel["over_opacity"] * fade
        keep = nodes.math("SUBTRACT", 1.0, nodes.math("MULTIPLY", alpha, o))
        out = nodes.vec("ADD", nodes.scaled(out, keep), nodes.scaled(rgb, o))
        keeps = keep if keeps is None else nodes.math("MULTIPLY", keeps, keep)
    return out, keeps


def _flat(nodes, mat, facts, cel, scale):
    """The material's own emitted colour (the imported look) in the haze. Its map covers its
    mesh exactly (the beach's): clamped at its edges rather than black beyond them, so that
    EEVEE's mip-maps do not blend the black into the mesh's border (a dark outline)."""
    bsdf = next((n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
    for node in mat.node_tree.nodes:
        if node.type == "TEX_IMAGE" and node.extension == "CLIP":
            node.extension = "EXTEND"
    emission = bsdf.inputs["Emission Color"] if bsdf else None
    colour = emission.links[0].from_socket if emission is not None and emission.is_linked else \
        (list(emission.default_value) if emission is not None else facts.rec709(cel["color"]))
    return _haze(nodes, colour, cel, facts.rec709(cel["sky_horizon"]), scale)


def _underwater(nodes, facts, cel, textures, scale):
    """The caustics' plane seen from below (src/core/caustics/underwater.cpp): its colour at the
    look's opacity and the lines over it, fading with distance and over the plane's outer
    quarter, over what lies behind. Returns (emitted colour, transmission)."""
    distance = nodes.new("ShaderNodeCameraData").outputs["View Distance"]
    fog = nodes.math("EXPONENT", nodes.math("DIVIDE", distance, -cel["fog_distance"] * scale))
    local = nodes.new("ShaderNodeTexCoord").outputs["Object"]  # the plane's own x, z
    half = cel["fade_half_size"]
    reach = nodes.math("MAXIMUM", nodes.math("ABSOLUTE", nodes.separate(local, "X")),
                       nodes.math("ABSOLUTE", nodes.separate(local, "Z")))
    edge = nodes.math("DIVIDE", nodes.math("SUBTRACT", half, reach), 0.25 * half, clamp=True)
    fade = nodes.math("MULTIPLY", fog, edge)
    opacity = nodes.math("MULTIPLY", fade, cel["opacity"])
    out, keeps = _over(nodes, nodes.scaled(facts.rec709(cel["color"]), opacity), cel, textures, fade)
    behind = nodes.math("SUBTRACT", 1.0, opacity)
    if keeps is not None:
        behind = nodes.math("MULTIPLY", behind, keeps)
    return out, behind


def _build_cel(mat, prim, cel, facts, images, lights, scale, active):
    """The cel look of one material (cel: its facts), on a Material Output of its own."""
    nodes = _Nodes(mat)
    uv = nodes.new("ShaderNodeUVMap", uv_map="st").outputs["UV"]
    made = {}

    def textures(texture_prim):
        if texture_prim not in made:
            made[texture_prim] = _texture(nodes, facts, images, texture_prim, facts.raw["placements"], uv)
        return made[texture_prim]

    behind = None
    if cel["model"] == "water":
        colour = _water(nodes, facts, cel, textures, lights, scale)
    elif cel["model"] == "flat":
        colour = _flat(nodes, mat, facts, cel, scale)
    elif cel["model"] == "underwater":
        colour, behind = _underwater(nodes, facts, cel, textures, scale)
    else:
        raise ImportError(f"the stage's material {prim} has a cel look '{cel['model']}' this helper "
                          "does not know: use the dcc/blender of the celwater that wrote the stage")
    emission = nodes.new("ShaderNodeEmission")
    nodes.feed(emission.inputs["Color"], colour)
    shader = emission.outputs[0]
    if behind is not None:  # emitted light plus what shows through
        clear = nodes.new("ShaderNodeBsdfTransparent")
        grey = nodes.new("ShaderNodeCombineXYZ")
        for i in range(3):
            nodes.feed(grey.inputs[i], behind)
        nodes.feed(clear.inputs["Color"], grey.outputs[0])
        add = nodes.new("ShaderNodeAddShader")
        nodes.feed(add.inputs[0], shader)
        nodes.feed(add.inputs[1], clear.outputs[0])
        shader = add.outputs[0]
    else:
        opacity = cel["opacity"]
        if cel.get("see_through"):  # the look's opacity · (1 − the see-through map)
            colour_, _ = textures(cel["see_through"])
            opacity = nodes.math("MULTIPLY", nodes.math("SUBTRACT", 1.0, nodes.separate(colour_, "X")),
                                 cel["opacity"])
        if isinstance(opacity, bpy.types.NodeSocket) or opacity < 1.0:
            clear = nodes.new("ShaderNodeBsdfTransparent")
            mix = nodes.new("ShaderNodeMixShader")
            nodes.feed(mix.inputs[0], opacity)
            nodes.feed(mix.inputs[1], clear.outputs[0])
            nodes.feed(mix.inputs[2], shader)
            shader = mix.outputs[0]
    output = nodes.new("ShaderNodeOutputMaterial", target="ALL")
    output.label = "celwater cel look"
    nodes.feed(output.inputs["Surface"], shader)
    if active:
        output.is_active_output = True
    return {"material": mat.name, "model": cel["model"]}


# ---- the import ---------------------------------------------------------------------------

def import_stage(path, *, scale=1.0, frame_range=True, set_camera=True, look="cel"):
    """Imports the celwater stage at `path` with Blender's own USD importer and everything
    Blender needs besides (see the module's doc). `frame_range`: the scene's range becomes the
    stage's; `set_camera`: ShotCam becomes the scene camera; `look`: "cel" (the preview's cel
    look, celwater's own shading) or "preview_surface" (the stage's UsdPreviewSurface as
    Blender imports it) is the materials' active output. Returns what it did."""
    if look not in ("cel", "preview_surface"):
        raise ValueError(f"look: expected 'cel' or 'preview_surface', found {look!r}")
    path = os.path.abspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(path)
    facts = _Facts(path, read_facts(path))  # refused here, before anything changes
    missing = [t["file"] for t in facts.raw["textures"].values() if not os.path.isfile(facts.file(t["file"]))]
    if missing:
        raise FileNotFoundError(f"the stage's textures are missing in {facts.dir}: {', '.join(missing)}")
    scene = bpy.context.scene
    settings = {name: getattr(scene, name) for name in ("camera", "world", "frame_start", "frame_end")}
    before = _ids()
    try:
        return _import(path, facts, scene, before, scale, frame_range, set_camera, look)
    except BaseException:
        _rollback(before, scene, settings)
        raise


def _import(path, facts, scene, before, scale, frame_range, set_camera, look):
    if scene.world is None:  # the importer puts the DomeLight into an existing world only
        scene.world = bpy.data.worlds.new("World")
    result = bpy.ops.wm.usd_import(filepath=path, scale=scale, set_frame_range=frame_range,
                                   import_usd_preview=True, set_material_blend=True)
    if "FINISHED" not in result:
        raise RuntimeError(f"Blender's USD importer failed on {path}: {result}")
    objects = _new_ids(before, "objects")
    materials = _by_prim_name(_new_ids(before, "materials"))
    lights = _by_prim_name([o for o in objects if o.type == "LIGHT"])
    images = _images_by_file(_new_ids(before, "images"))

    files = {facts.file(t["file"]) for t in facts.raw["textures"].values()}
    sequences = []
    for file, image in sorted(images.items()):
        if file in files:
            _follow_frame(image, facts.frames)
            sequences.append({"image": image.name, "file": file, "first": facts.frames[0],
                              "last": facts.frames[-1]})
    placements = _importer_mappings(facts, materials, images)
    converted = _convert_colours(facts, materials, images, lights, scene.world)
    _displace_coarse_meshes(materials.values(), objects, converted)
    cel = [_build_cel(materials[prim.rsplit("/", 1)[-1]], prim, c, facts, images, lights, scale,
                      look == "cel")
           for prim, c in sorted(facts.raw["cel"].items()) if prim.rsplit("/", 1)[-1] in materials]
    # The height fields are data, not a density: EEVEE would render the slab as fog over the
    # shot. They stay in the scene (a VDB sequence), out of renders.
    volumes = [o for o in objects if o.type == "VOLUME"]
    for volume in volumes:
        volume.hide_render = True
    camera = _by_prim_name([o for o in objects if o.type == "CAMERA"]).get("ShotCam")
    if set_camera and camera is not None:
        scene.camera = camera
    instancers = [{"object": o.name, "points": len(o.data.points)} for o in objects
                  if o.type == "POINTCLOUD" and any(m.type == "NODES" for m in o.modifiers)]
    return {"objects": sorted(o.name for o in objects), "sequences": sequences,
            "placements": placements, "converted": converted, "cel": cel,
            "volumes": sorted(o.name for o in volumes),
            "instancers": sorted(instancers, key=lambda i: i["object"])}
