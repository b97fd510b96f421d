"""The look in the stage (docs/LOOK.md), read back with usd-core: the ocean's and the caustics'
material networks and the DomeLight are what the doc says, in both USD modes, and valid."""
import json

import pytest

from conftest import EXAMPLES, ROOT, render

pxr = pytest.importorskip("pxr")
from pxr import Usd, UsdLux, UsdShade, UsdValidation  # noqa: E402

MAT = "/World/FX/Water/Looks/WaterMat"
# Whole (short) jobs: a clips-mode run writes the stage when it completes the job.
SMALL = {"ocean": ("--set", "frames.end=1002", "--set", "params.grid=64", "--set", "output.resolution=64",
                   "--set", 'output.write=["usd","textures"]'),
         "caustics": ("--set", "frames.end=2", "--set", "output.resolution=64",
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


def shader(stage, name):
    return UsdShade.Shader(stage.GetPrimAtPath(f"{MAT}/{name}"))


def source(shader_input):
    src = shader_input.GetConnectedSources()[0]
    return (src[0].source.GetPrim().GetName(), src[0].sourceName) if src else None


def schema_default(effect, *keys):
    node = json.loads((ROOT / "schemas" / "effects" / f"{effect}.schema.json").read_text())
    for k in keys:
        node = node["properties"][k]
    return node["default"]


def emitted_overlay(stage, tex_name):
    """The Surface and the overlay texture, checked for what every emissive look has."""
    surface = shader(stage, "Surface")
    tex = shader(stage, tex_name)
    emissive = surface.GetInput("emissiveColor")
    assert source(emissive) == (tex_name, "rgb")
    assert tuple(surface.GetInput("diffuseColor").Get()) == (0, 0, 0)  # flat: lights add nothing
    for a in (emissive.GetAttr(), surface.GetInput("diffuseColor").GetAttr(),
              tex.GetInput("bias").GetAttr()):
        assert a.GetColorSpace() == "ACEScg", a.GetPath()
    bias = tex.GetInput("bias").Get()
    assert tuple(bias)[:3] == pytest.approx(tuple(emissive.Get()))  # base colour, also the default
    assert bias[3] == 0 and tex.GetInput("scale").Get()[3] == 1
    assert surface.GetInput("ior").Get() == pytest.approx(1.333)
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
    dome = UsdLux.DomeLight(stage.GetPrimAtPath("/World/Lights/Sky"))
    sky = dome.GetColorAttr().Get()
    assert dome.GetIntensityAttr().Get() == 1 and sky[2] > sky[1] > sky[0]
    assert dome.GetColorAttr().GetColorSpace() == "ACEScg"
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
