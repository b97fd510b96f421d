"""The EXR, VDB, PNG and colour writers, checked with readers other than the ones that wrote them.

The unit binary's WritersTest.WritesSamplesForTheIntegrationTest and ColorTest.* leave sample files
in $CELWATER_TEST_OUT; this module runs them (twice, for the same-bytes check) and reads the results
with Debian's exrheader / exrinfo / iinfo / vdb_print / ociocheck and PyPI's OpenEXR and
OpenColorIO (whose built-in ACES CG configs are the colour reference).
"""
import json
import os
import pathlib
import re
import shutil
import subprocess

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("CELWATER_BUILD_DIR", ROOT / "build"))
UNIT = BUILD / "bin" / "celwater_unit_tests"
FILTER = "WritersTest.WritesSamplesForTheIntegrationTest:ColorTest.*"
# PyPI OpenColorIO's config for OCIO 2.1 / ACES 1.3: the one our built-in config is a subset of.
ACES13_CG = "ocio://cg-config-v1.0.0_aces-v1.3_ocio-v2.1"
TOLERANCE = 1e-4

EXR_COLOUR = "textures/caustics.1001.exr"
EXR_DATA = "textures/mask.1001.exr"
VDB = "vdb/height.1001.vdb"
PNG = "preview/preview.1001.png"


def _run_unit(out):
    if not UNIT.exists():
        pytest.skip(f"unit binary not built: {UNIT}")
    env = {k: v for k, v in os.environ.items() if k != "OCIO"}
    env["CELWATER_TEST_OUT"] = str(out)
    result = subprocess.run([str(UNIT), f"--gtest_filter={FILTER}"], capture_output=True,
                            text=True, env=env, timeout=300)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    return pathlib.Path(out)


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    return _run_unit(tmp_path_factory.mktemp("writers_a"))


@pytest.fixture(scope="module")
def samples_again(tmp_path_factory, samples):
    return _run_unit(tmp_path_factory.mktemp("writers_b"))


def _tool(*args, check_exit=True):
    if shutil.which(args[0]) is None:
        pytest.skip(f"{args[0]} not installed")
    result = subprocess.run(list(map(str, args)), capture_output=True, text=True, timeout=120)
    if check_exit:
        assert result.returncode == 0, f"{args}: {result.stdout}\n{result.stderr}"
    return result.stdout + result.stderr


def _pattern(w, h, nch):
    """The image WritersTest writes: 0.013 x - 0.021 y + 0.5 c, plus 3 on row 0 (the top)."""
    y, x, c = np.meshgrid(np.arange(h), np.arange(w), np.arange(nch), indexing="ij")
    return (0.013 * x - 0.021 * y + 0.5 * c + np.where(y == 0, 3.0, 0.0)).astype(np.float32)


# ---------------------------------------------------------------------------------------- EXR

def test_exrheader_colour_layer(samples):
    text = _tool("exrheader", samples / EXR_COLOUR)
    assert 'colorspace (type string): "ACEScg"' in text
    assert "compression (type compression): piz" in text
    assert "lineOrder (type lineOrder): increasing y" in text
    for ch in "RGBA":
        assert f"    {ch}, 16-bit floating-point" in text
    assert "red   (0.713 0.293)" in text and "white (0.32168 0.33767)" in text  # AP1, ACES white
    assert 'celwater/layer (type string): "caustics"' in text
    assert "celwater/frame (type int): 1001" in text
    assert 'celwater/dataChannels (type string): "A"' in text
    # No wall clock in the header (capDate, if present, is empty).
    assert re.search(r'capDate \(type string\): "\d', text) is None


def test_exrheader_data_layer(samples):
    text = _tool("exrheader", samples / EXR_DATA)
    assert 'colorspace (type string): "Raw"' in text
    # The working space's primaries, as the output contract promises; the data is not converted.
    assert "red   (0.713 0.293)" in text
    assert "    mask, 16-bit floating-point" in text
    assert 'celwater/dataChannels (type string): "mask,Y"' in text


def test_exrinfo_verbose(samples):
    # Debian's exrinfo -v (OpenEXR 3.1) exits with an arbitrary status on some valid files: the
    # same file gave 0, 57, 173 and 210 in a row, with the same complete output. Its errors are
    # printed as "ERROR '<file>' (<code>): ...", so the output decides instead.
    for rel in (EXR_COLOUR, EXR_DATA):
        text = _tool("exrinfo", "-v", samples / rel, check_exit=False)
        assert "ERROR" not in text
        assert "compression 'piz'" in text
        assert "half" in text
        assert "dataWindow" in text and "lineOrder" in text, "the whole header was read"


def test_iinfo_verbose(samples):
    text = _tool("iinfo", "-v", samples / EXR_COLOUR)
    assert "64 x   32, 4 channel, half openexr" in text
    assert "channel list: R, G, B, A" in text
    assert 'colorspace: "ACEScg"' in text
    assert 'compression: "piz"' in text


def test_openexr_module_channels_header_pixels(samples):
    OpenEXR = pytest.importorskip("OpenEXR")
    with OpenEXR.File(str(samples / EXR_COLOUR), separate_channels=True) as f:
        header = f.header()
        assert header["colorspace"] == "ACEScg"
        assert header["compression"] == OpenEXR.PIZ_COMPRESSION
        assert header["celwater/frame"] == 1001
        assert np.allclose(header["chromaticities"],
                           (0.713, 0.293, 0.165, 0.830, 0.128, 0.044, 0.32168, 0.33767))
        channels = f.channels()
        assert sorted(channels) == ["A", "B", "G", "R"]
        expected = _pattern(64, 32, 4)
        for c, name in enumerate("RGBA"):
            pixels = channels[name].pixels
            assert pixels.dtype == np.float16 and pixels.shape == (32, 64)
            # Within half precision (one half ulp is 2^-11 relative).
            assert np.allclose(pixels.astype(np.float32), expected[:, :, c],
                               rtol=2.0 ** -10, atol=1e-6), name
        assert abs(float(channels["R"].pixels[0, 0]) - 3.0) < 1e-3  # row 0 is the top scanline
    with OpenEXR.File(str(samples / EXR_DATA), separate_channels=True) as f:
        assert f.header()["colorspace"] == "Raw"
        assert np.allclose(f.header()["chromaticities"],
                           (0.713, 0.293, 0.165, 0.830, 0.128, 0.044, 0.32168, 0.33767))
        assert list(f.channels()) == ["Y", "mask"]  # the mask, and the same as Y (Blender reads it)
        assert (f.channels()["Y"].pixels == f.channels()["mask"].pixels).all()


# ---------------------------------------------------------------------------------------- VDB

def test_vdb_print_lists_grids(samples):
    short = _tool("vdb_print", samples / VDB)
    assert re.search(r"^height\s", short, re.M) and re.search(r"^mask\s", short, re.M)
    text = _tool("vdb_print", "-l", samples / VDB)
    assert "Name: height" in text and "Name: mask" in text
    assert text.count("voxel size: 0.25") == 2
    assert text.count("Number of active voxels:       960") == 2  # 40 x 24 samples
    assert text.count("Dimensions of active voxels:   40 x 1 x 24") == 2  # slab in X/Z
    assert text.count("[-3, 0, 2, 1]") == 2  # voxel (0,0,0) centre at world (origin.x, 0, origin.y)
    assert "file_compression: blosc + active values" in text
    assert "is_saved_as_half_float: false" in text
    assert "celwater:frame: 1001" in text


# ---------------------------------------------------------------------------------------- PNG

def test_png_preview(samples):
    text = _tool("iinfo", "-v", samples / PNG)
    assert "64 x   32, 3 channel, uint8 png" in text
    assert "DateTime" not in text


# ------------------------------------------------------------------------------- determinism

def test_same_bytes_twice(samples, samples_again):
    for rel in (EXR_COLOUR, EXR_DATA, VDB, PNG, "celwater_builtin.ocio", "color_conversions.json"):
        assert (samples / rel).read_bytes() == (samples_again / rel).read_bytes(), rel


# ----------------------------------------------------------------------------------- colour

def _reference(uri):
    OCIO = pytest.importorskip("PyOpenColorIO")
    return OCIO, OCIO.Config.CreateFromFile(uri)


def _max_error(processor, pairs):
    return max(abs(a - b) for p in pairs for a, b in zip(processor.applyRGB(p["in"]), p["out"]))


@pytest.mark.parametrize("uri", [ACES13_CG, "ocio://cg-config-latest"])
def test_srgb_texture_to_acescg_matches_pypi_ocio(samples, uri):
    OCIO, config = _reference(uri)
    conv = json.loads((samples / "color_conversions.json").read_text())
    assert conv["config"] == "built-in" and conv["working"] == "ACEScg"
    cpu = config.getProcessor("sRGB - Texture", "ACEScg").getDefaultCPUProcessor()
    assert _max_error(cpu, conv["srgb_to_working"]) < TOLERANCE
    cpu = config.getProcessor("sRGB - Texture", "Linear Rec.709 (sRGB)").getDefaultCPUProcessor()
    assert _max_error(cpu, conv["srgb_to_lin709"]) < TOLERANCE


def test_display_view_matches_aces13_cg_config(samples):
    OCIO, config = _reference(ACES13_CG)
    conv = json.loads((samples / "color_conversions.json").read_text())
    assert (conv["display"], conv["view"]) == ("sRGB - Display", "ACES 1.0 - SDR Video")
    cpu = config.getProcessor("ACEScg", conv["display"], conv["view"],
                              OCIO.TRANSFORM_DIR_FORWARD).getDefaultCPUProcessor()
    assert _max_error(cpu, conv["working_to_display"]) < TOLERANCE


def test_builtin_config_reads_in_pypi_ocio_and_ociocheck(samples):
    OCIO = pytest.importorskip("PyOpenColorIO")
    path = samples / "celwater_builtin.ocio"
    ours = OCIO.Config.CreateFromFile(str(path))
    ours.validate()
    assert ours.getColorSpace("scene_linear").getName() == "ACEScg"
    assert ours.getColorSpace("color_picking").getName() == "sRGB - Texture"
    assert ours.getColorSpace("data").getName() == "Raw" and ours.getColorSpace("Raw").isData()
    assert ours.getDefaultDisplay() == "sRGB - Display"
    assert ours.getDefaultView("sRGB - Display") == "ACES 1.0 - SDR Video"
    _, ref = _reference(ACES13_CG)
    probe = [0.2, 0.45, 0.7]
    a = ours.getProcessor("sRGB - Texture", "ACEScg").getDefaultCPUProcessor().applyRGB(probe)
    b = ref.getProcessor("sRGB - Texture", "ACEScg").getDefaultCPUProcessor().applyRGB(probe)
    assert max(abs(x - y) for x, y in zip(a, b)) < TOLERANCE
    text = _tool("ociocheck", "--iconfig", path)
    assert "ERROR" not in text
