"""Colour management as a studio meets it: $OCIO is honoured, --ocio-config wins over it, the
working space follows the config's scene_linear role, and data layers are never converted."""
import json

import pytest

from conftest import EXAMPLES, clean_env, render

OpenEXR = pytest.importorskip("OpenEXR")
OCIO = pytest.importorskip("PyOpenColorIO")

SMALL = ["--frames", "1001", "--set", "output.resolution=64", "--set", "output.render_resolution=[160,90]"]


@pytest.fixture(scope="module")
def studio_config(tmp_path_factory):
    """The ACES CG config (OCIO 2.1 profile) with scene_linear moved to Linear Rec.709."""
    config = OCIO.Config.CreateFromFile("ocio://cg-config-v1.0.0_aces-v1.3_ocio-v2.1")
    config.setRole("scene_linear", "Linear Rec.709 (sRGB)")
    path = tmp_path_factory.mktemp("ocio") / "studio.ocio"
    path.write_text(config.serialize())
    return path


def header(path):
    with OpenEXR.File(str(path)) as f:
        return {k: v for k, v in f.header().items()}


def test_ocio_env_sets_the_working_space(tmp_path, studio_config):
    out = render(EXAMPLES / "ocean.json", tmp_path / "env", *SMALL, env=clean_env(OCIO=str(studio_config)))
    assert header(out / "render" / "ocean.1001.exr")["colorspace"] == "Linear Rec.709 (sRGB)"
    assert header(out / "textures" / "foam.1001.exr")["colorspace"] == "Raw"  # data stays data


def test_ocio_config_flag_wins_over_env(tmp_path, studio_config):
    bad = tmp_path / "bad.ocio"
    bad.write_text("not a config")
    out = render(EXAMPLES / "ocean.json", tmp_path / "flag", *SMALL, "--ocio-config", studio_config,
                 env=clean_env(OCIO=str(bad)))
    assert header(out / "render" / "ocean.1001.exr")["colorspace"] == "Linear Rec.709 (sRGB)"


def test_job_colorspace_overrides_the_role(tmp_path, studio_config):
    out = render(EXAMPLES / "ocean.json", tmp_path / "job", *SMALL, "--set", "output.colorspace=ACEScg",
                 env=clean_env(OCIO=str(studio_config)))
    assert header(out / "render" / "ocean.1001.exr")["colorspace"] == "ACEScg"


def test_data_layers_are_identical_whatever_the_config(tmp_path, studio_config):
    a = render(EXAMPLES / "ocean.json", tmp_path / "a", *SMALL)
    b = render(EXAMPLES / "ocean.json", tmp_path / "b", *SMALL, env=clean_env(OCIO=str(studio_config)))
    for layer in ("foam", "displacement"):
        with OpenEXR.File(str(a / "textures" / f"{layer}.1001.exr")) as fa, \
                OpenEXR.File(str(b / "textures" / f"{layer}.1001.exr")) as fb:
            for name, ch in fa.channels().items():
                assert (ch.pixels == fb.channels()[name].pixels).all(), f"{layer}.{name} was converted"
