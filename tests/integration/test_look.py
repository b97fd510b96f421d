"""The look in the stage (docs/LOOK.md), read back with usd-core: the ocean's, the caustics' and the
longshore's material networks and the DomeLight are what the doc says, in both USD modes, and valid;
the caustics' dome texture faces the sun; output.usd_shader_displacement writes a flat coarse mesh
with the displacement map on its material."""
import json
import math

import pytest

from conftest import EXAMPLES, ROOT, render

pxr = pytest.importorskip("pxr")
from pxr import Gf, Usd, UsdGeom, UsdLux, UsdShade, UsdValidation  # noqa: E402

MAT = "/World/FX/Water/Looks/WaterMat"
# Whole (short) jobs: a clips-mode run writes the stage when it completes the job.
SMALL = {"ocean": ("--set", "frames.end=1002", "--set", "params.grid=64", "--set", "output.resolution=64",
                   "--set", 'output.write=["usd","textures"]'),
         "caustics": ("--set", "frames.end=2", "--set", "output.resolution=64",
                      "--set", 'output.write=["usd","textures"]'),
         "longshore": ("--set", "frames.start=125", "--set", "frames.end=126", "--set", "output.resolution=64",
                       "--set", "params.water.mesh_spacing=1", "--set", "params.water.voxel_size=0.5",
                       "--set", "params.water.sea_extent=10", "--set", "params.look.map_resolution=64",
                       "--set", 'output.write=["usd","textures"]')}


@pytest.fixture(scope="module")
def stages(tmp_path_factory):
    """{(effect, mode): output folder}."""
    root = tmp_path_factory.mktemp("look")
    return {(effect, mode): render(EXAMPLES / f"{effect}.json", root / f"{effect}_{mode}",
                                   "--usd-mode", mode, *args)
            for effect, args in SMALL.items() for mode in ("single", "clips")}


def open_stage(stages, effect, mode):
    return Usd.Stage.Open(str(stages[effect, mode] / f"{effect}.usda"))


def shader(stage, name, mat=MAT):
    return UsdShade.Shader(stage.GetPrimAtPath(f"{mat}/{name}"))


def source(shader_input):
    src = shader_input.GetConnectedSources()[0]
    return (src[0].source.GetPrim().GetName(), src[0].sourceName) if src else None


def schema_default(effect, *keys):
    node = json.loads((ROOT / "schemas" / "effects" / f"{effect}.schema.json").read_text())
    for k in keys:
        node = node["properties"][k]
    return node["default"]


def emitted_overlay(stage, tex_name, mat=MAT, ior=1.333):
    """The Surface and the overlay texture, checked for what every emissive look has."""
    surface = shader(stage, "Surface", mat)
    tex = shader(stage, tex_name, mat)
    emissive = surface.GetInput("emissiveColor")
    assert source(emissive) == (tex_name, "rgb")
    assert tuple(surface.GetInput("diffuseColor").Get()) == (0, 0, 0)  # flat: lights add nothing
    for a in (emissive.GetAttr(), surface.GetInput("diffuseColor").GetAttr(),
              tex.GetInput("bias").GetAttr()):
        assert a.GetColorSpace() == "ACEScg", a.GetPath()
    bias = tex.GetInput("bias").Get()
    assert tuple(bias)[:3] == pytest.approx(tuple(emissive.Get()))  # base colour, also the default
    assert bias[3] == 0 and tex.GetInput("scale").Get()[3] == 1
    assert surface.GetInput("ior").Get() == pytest.approx(ior)
    assert not surface.GetInput("displacement")
    return surface, tex


@pytest.mark.parametrize("mode", ["single", "clips"])
def test_ocean_look(stages, mode):
    stage = open_stage(stages, "ocean", mode)
    surface, foam = emitted_overlay(stage, "FoamTex")
    base = foam.GetInput("bias").Get()
    foam_colour = [s + b for s, b in zip(foam.GetInput("scale").Get(), base)][:3]
    # The mask mixes a near-white foam over a blue-green sea.
    assert min(foam_colour) > 0.6 and base[2] > base[0] and max(base[:3]) < 0.5, (base, foam_colour)
    assert foam.GetInput("scale").GetAttr().GetColorSpace() == "ACEScg"  # a difference of colours
    assert 0 < surface.GetInput("roughness").Get() < 0.5
    assert surface.GetInput("opacity").Get() == 1
    # The displacement map stays, unconnected.
    assert shader(stage, "DisplacementTex")
    check_sea_dome(stage, "ocean", [1001, 1002])
    assert stage.GetPrimAtPath("/World/Lights/Sun").GetAttribute("inputs:color").GetColorSpace() == "ACEScg"


@pytest.mark.parametrize("mode", ["single", "clips"])
def test_caustics_look(stages, mode):
    stage = open_stage(stages, "caustics", mode)
    surface, lines = emitted_overlay(stage, "CausticsTex")
    opacity = schema_default("caustics", "water", "opacity")
    gain = schema_default("caustics", "water", "line_opacity") / opacity
    assert surface.GetInput("opacity").Get() == pytest.approx(opacity)
    # A colour layer: its premultiplied lines added, with a gain that is no colour.
    assert tuple(lines.GetInput("scale").Get())[:3] == pytest.approx((gain,) * 3)
    assert not lines.GetInput("scale").GetAttr().HasColorSpace()
    assert lines.GetInput("file").GetAttr().GetColorSpace() == "ACEScg"
    assert surface.GetInput("roughness").Get() == 1
    assert UsdLux.DomeLight(stage.GetPrimAtPath("/World/Lights/Sky")).GetIntensityAttr().Get() == 1


@pytest.mark.parametrize("effect", SMALL)
def test_look_layers_the_same_in_both_modes_and_valid(stages, effect):
    single, clips = stages[effect, "single"], stages[effect, "clips"]
    for layer in ("water_look.usda", "lights.usda"):
        assert (single / "layers" / layer).read_bytes() == (clips / "layers" / layer).read_bytes(), layer
    reg = UsdValidation.ValidationRegistry()
    for mode in ("single", "clips"):
        errors = [f"{e.GetName()}: {e.GetMessage()}" for e in
                  UsdValidation.ValidationContext(reg.GetOrLoadAllValidators())
                  .Validate(open_stage(stages, effect, mode))
                  if e.GetType() == UsdValidation.ValidationErrorType.Error]
        assert errors == [], (mode, errors)


def srgb_to_acescg(c):
    """sRGB texture values to ACEScg (the built-in config's conversion: Rec.709 to AP1, Bradford)."""
    lin = [x / 12.92 if x <= 0.04045 else ((x + 0.055) / 1.055) ** 2.4 for x in c]
    m = ((0.61310, 0.33952, 0.04737), (0.07019, 0.91636, 0.01345), (0.02062, 0.10958, 0.86980))
    return [sum(m[i][k] * lin[k] for k in range(3)) for i in range(3)]


@pytest.mark.parametrize("mode", ["single", "clips"])
def test_longshore_look(stages, mode):
    stage = open_stage(stages, "longshore", mode)
    job = json.loads((EXAMPLES / "longshore.json").read_text())
    # The water: the calm cel colour with the premultiplied foam mixed over it, mix(water, foam, A):
    # a texel foam · A gives water + A · (foam - water) through the per-channel gain.
    surface, foam = emitted_overlay(stage, "FoamTex")
    water = foam.GetInput("bias").Get()
    gain = foam.GetInput("scale").Get()
    foam_colour = srgb_to_acescg(job["params"]["look"]["foam"])
    for k in range(3):
        assert foam_colour[k] * gain[k] + water[k] == pytest.approx(foam_colour[k], abs=2e-3), k
    assert water[2] > water[0] and max(water[:3]) < 0.6, water
    assert not foam.GetInput("scale").GetAttr().HasColorSpace()  # a gain, no colour
    # Placed on the water (a map over the swash zone): black outside it, so the water stays.
    assert foam.GetInput("wrapS").Get() == "black"
    # The swash sheet: the opacity is 1 - the sheet layer's see-through, so the beach mesh shows
    # through it as in the shot; outside the map (black) the water is opaque.
    sheet = shader(stage, "SheetTex")
    assert source(surface.GetInput("opacity")) == ("SheetTex", "r")
    assert tuple(sheet.GetInput("scale").Get()) == (-1, -1, -1, 1)
    assert tuple(sheet.GetInput("bias").Get()) == (1, 1, 1, 0)
    assert sheet.GetInput("wrapS").Get() == sheet.GetInput("wrapT").Get() == "black"
    file = sheet.GetInput("file").GetAttr()
    assert not file.HasColorSpace() and not sheet.GetInput("scale").GetAttr().HasColorSpace()  # data
    assert file.GetTimeSamples() == [125, 126]
    for f in (125, 126):
        assert file.Get(f).path.endswith(f"textures/sheet.{f:04d}.exr") and file.Get(f).resolvedPath
    # On the foam's map: the same placement.
    place = {n: source(shader(stage, n).GetInput("st")) for n in ("FoamTex", "SheetTex")}
    assert place["SheetTex"][0] == "SheetPlacement" and place["FoamTex"][0] == "FoamPlacement"
    for key in ("scale", "rotation", "translation"):
        assert shader(stage, "SheetPlacement").GetInput(key).Get(125) == \
            shader(stage, "FoamPlacement").GetInput(key).Get(125), key
    # The beach: its layer (sand, wetness, backwash foam) as it is, matte, no specular.
    beach_mat = "/World/FX/Beach/Looks/BeachMat"
    bsurface, beach = emitted_overlay(stage, "BeachTex", beach_mat, ior=1.0)
    assert tuple(beach.GetInput("scale").Get()) == (1, 1, 1, 1)
    assert tuple(beach.GetInput("bias").Get()) == (0, 0, 0, 0)
    assert bsurface.GetInput("roughness").Get() == 1 and bsurface.GetInput("opacity").Get() == 1
    mesh = stage.GetPrimAtPath("/World/FX/Beach/Geom/BeachSurface")
    assert UsdShade.MaterialBindingAPI(mesh).ComputeBoundMaterial()[0].GetPath() == beach_mat
    check_sea_dome(stage, "longshore", [125, 126])


def direction_of_texel(x, y, w, h):
    """OpenEXR's latitude-longitude layout (the DomeLight's): the world direction of texel (x, y)."""
    lon = math.pi - 2 * math.pi * (x + 0.5) / w
    lat = math.pi / 2 - math.pi * (y + 0.5) / h
    return Gf.Vec3d(math.cos(lat) * math.sin(lon), math.sin(lat), math.cos(lat) * math.cos(lon))


def check_sea_dome(stage, effect, frames):
    """The dome of an effect drawn by the shot renderer (ocean, longshore): the renderer's sky as a
    latitude-longitude texture, one file per frame: the zenith colour at the top, the horizon
    colour just below the horizon (away from the sun), the sun's glow brightest where the stage's
    Sun comes from."""
    OpenEXR = pytest.importorskip("OpenEXR")
    import numpy
    dome = UsdLux.DomeLight(stage.GetPrimAtPath("/World/Lights/Sky"))
    assert dome.GetIntensityAttr().Get() == 1 and tuple(dome.GetColorAttr().Get()) == (1, 1, 1)
    assert dome.GetColorAttr().GetColorSpace() == "ACEScg"
    assert dome.GetTextureFormatAttr().Get() == "latlong"
    file = dome.GetTextureFileAttr()
    assert file.GetColorSpace() == "ACEScg" and file.GetTimeSamples() == frames
    assert file.Get(frames[-1]).path.endswith(f"textures/sky.{frames[-1]:04d}.exr")
    assert not stage.GetPrimAtPath(f"{MAT}/SkyTex"), "the dome's layer is on no material"
    with OpenEXR.File(file.Get(frames[0]).resolvedPath, separate_channels=True) as f:
        ch = {k: v.pixels.astype(float) for k, v in f.channels().items()}
    assert set(ch) == {"R", "G", "B"}
    h, w = ch["R"].shape
    assert w == 2 * h == 128  # twice the texture's width (64)
    look = json.loads((EXAMPLES / f"{effect}.json").read_text())["params"].get("look", {})
    shared = json.loads((ROOT / "schemas" / "shared" / "water_colors.json").read_text())["properties"]
    colour = {k: srgb_to_acescg(look.get(k) or shared[k]["default"]) for k in ("sky_zenith", "sky_horizon")}
    assert [ch[c][0].mean() for c in "RGB"] == pytest.approx(colour["sky_zenith"], abs=2e-2)
    below = [sorted(ch[c][h // 2])[w // 2] for c in "RGB"]  # the row's median: not the glow
    assert below == pytest.approx(colour["sky_horizon"], abs=2e-3)
    # The glow over the gradient (each row's median: the gradient is the same along a row).
    lum = ch["R"] + ch["G"] + ch["B"]
    glow = lum - numpy.median(lum, axis=1, keepdims=True)
    y, x = divmod(int(glow.argmax()), w)
    assert glow[y, x] > 0.1, "the sun's glow"
    sun = UsdGeom.Xformable(stage.GetPrimAtPath("/World/Lights/Sun")).ComputeLocalToWorldTransform(frames[0])
    towards = sun.TransformDir(Gf.Vec3d(0, 0, 1)).GetNormalized()
    angle = math.degrees(math.acos(min(1.0, Gf.Dot(direction_of_texel(x, y, w, h), towards))))
    assert angle < 360 / w * 2, (x, y, angle)


@pytest.mark.parametrize("mode", ["single", "clips"])
def test_caustics_dome_is_the_view_around_the_camera(stages, mode):
    """The dome shows the `sky` layer, one file per frame, in the latitude-longitude layout, and its
    brightest texel (the sun disc) lies where the stage's Sun light comes from."""
    OpenEXR = pytest.importorskip("OpenEXR")
    stage = open_stage(stages, "caustics", mode)
    dome = UsdLux.DomeLight(stage.GetPrimAtPath("/World/Lights/Sky"))
    assert dome.GetTextureFormatAttr().Get() == "latlong"
    file = dome.GetTextureFileAttr()
    assert file.GetColorSpace() == "ACEScg"
    assert file.GetTimeSamples() == [1, 2]
    assert file.Get(2).path.endswith("textures/sky.0002.exr")
    assert tuple(dome.GetColorAttr().Get()) == (1, 1, 1)  # the texture is the colour
    assert not stage.GetPrimAtPath(f"{MAT}/SkyTex"), "the dome's layer is on no material"
    with OpenEXR.File(file.Get(1).resolvedPath, separate_channels=True) as f:
        ch = {k: v.pixels.astype(float) for k, v in f.channels().items()}
    assert set(ch) == {"R", "G", "B"}
    h, w = ch["R"].shape
    assert w == 2 * h == 128  # twice the texture's width
    lum = ch["R"] + ch["G"] + ch["B"]
    y, x = divmod(int(lum.argmax()), w)
    sun = UsdGeom.Xformable(stage.GetPrimAtPath("/World/Lights/Sun")).ComputeLocalToWorldTransform(1)
    towards = sun.TransformDir(Gf.Vec3d(0, 0, 1)).GetNormalized()  # it shines along its -Z
    angle = math.degrees(math.acos(min(1.0, Gf.Dot(direction_of_texel(x, y, w, h), towards))))
    assert angle < 360 / w * 2, (x, y, angle)
    # Straight below the camera (behind the view, which looks up) the dome is the deep colour.
    deep = srgb_to_acescg(schema_default("caustics", "sky", "bottom_color"))
    assert [ch[c][h - 1, 0] for c in "RGB"] == pytest.approx(deep, abs=2e-3)


def test_shader_displacement_writes_a_flat_coarse_mesh(tmp_path):
    out = render(EXAMPLES / "ocean.json", tmp_path / "ocean", *SMALL["ocean"],
                 "--set", "output.usd_shader_displacement=9")
    stage = Usd.Stage.Open(str(out / "ocean.usda"))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/FX/Water/Geom/WaterSurface"))
    points = mesh.GetPointsAttr().Get(1002)
    # Grid 64: every 8th of 65 lines (0, 8, ..., 64): 9 a side.
    assert len(points) == 81 and len(mesh.GetFaceVertexCountsAttr().Get()) == 64
    assert {p[1] for p in points} == {0.0}, "flat"
    assert {tuple(n) for n in mesh.GetNormalsAttr().Get(1002)} == {(0, 1, 0)}
    assert len(UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st").Get()) == 81
    surface = shader(stage, "Surface")
    assert source(surface.GetInput("displacement")) == ("DisplacementTex", "g")
    material = UsdShade.Material(stage.GetPrimAtPath(MAT))
    assert material.GetDisplacementOutput().GetConnectedSources()[0][0].source.GetPath() == surface.GetPath()
    # The default (examples as they are): the mesh is displaced and no displacement is connected.
    default = Usd.Stage.Open(str(render(EXAMPLES / "ocean.json", tmp_path / "default", *SMALL["ocean"])
                                 / "ocean.usda"))
    assert not shader(default, "Surface").GetInput("displacement")
    assert not UsdShade.Material(default.GetPrimAtPath(MAT)).GetDisplacementOutput().HasConnectedSource()
    assert {p[1] for p in UsdGeom.Mesh(default.GetPrimAtPath("/World/FX/Water/Geom/WaterSurface"))
            .GetPointsAttr().Get(1002)} != {0.0}
