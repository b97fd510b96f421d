"""`cmake --install` gives a working celwater, and a studio's effect built outside the tree against
it (find_package(celwater), examples/external_effect) renders a job whose stage validates."""
import os
import pathlib
import shutil
import subprocess

import pytest

from conftest import BUILD, ROOT, all_files, clean_env

EXTERNAL = ROOT / "examples" / "external_effect"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    prefix = tmp_path_factory.mktemp("prefix")
    subprocess.run(["cmake", "--install", str(BUILD), "--prefix", str(prefix)], check=True,
                   capture_output=True, text=True)
    return prefix


@pytest.fixture(scope="module")
def external_plugin_dir(installed, tmp_path_factory):
    build = tmp_path_factory.mktemp("ripple_build")
    gen = ["-G", "Ninja"] if shutil.which("ninja") else []
    subprocess.run(["cmake", "-S", str(EXTERNAL), "-B", str(build), *gen, f"-DCMAKE_PREFIX_PATH={installed}"],
                   check=True, capture_output=True, text=True)
    r = subprocess.run(["cmake", "--build", str(build)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    plugins = build / "lib" / "celwater" / "plugins"
    assert (plugins / "ripple.so").is_file()
    return plugins


def test_installed_layout(installed):
    assert (installed / "bin" / "celwater").is_file()
    assert (installed / "include" / "celwater" / "effect.h").is_file()
    assert (installed / "lib" / "cmake" / "celwater" / "celwaterConfig.cmake").is_file()
    for effect in ("ocean", "caustics"):
        assert (installed / "lib" / "celwater" / "plugins" / f"{effect}.so").is_file()
    r = subprocess.run([str(installed / "bin" / "celwater"), "effects"], capture_output=True, text=True,
                       env=clean_env())
    assert r.returncode == 0 and "ocean" in r.stdout and "caustics" in r.stdout
    assert (installed / "lib" / "celwater" / "celwater_image_input.so").is_file()


def test_installed_binary_reads_images_through_its_module(installed, tmp_path):
    """OIIO sits in a module loaded on the first image read: the installed binary finds it."""
    celwater = installed / "bin" / "celwater"
    texture = tmp_path / "sand.png"
    subprocess.run(["oiiotool", "--pattern", "constant:color=0.6,0.5,0.3", "8x8", "3", "-d", "uint8",
                    "-o", str(texture)], check=True, capture_output=True)
    (tmp_path / "notes.png").write_text("not a PNG")
    job = ROOT / "examples" / "longshore.json"
    ok = subprocess.run([str(celwater), "validate", str(job), "--set", f"params.beach.texture={texture}"],
                        capture_output=True, text=True, env=clean_env())
    assert ok.returncode == 0, ok.stderr
    bad = subprocess.run([str(celwater), "validate", str(job), "--set",
                          f"params.beach.texture={tmp_path / 'notes.png'}"],
                         capture_output=True, text=True, env=clean_env())
    assert bad.returncode == 2 and "expected an image OpenImageIO reads" in bad.stderr, bad.stderr


def test_external_effect_renders_with_the_installed_binary(installed, external_plugin_dir, tmp_path):
    celwater = installed / "bin" / "celwater"
    env = clean_env(CELWATER_PLUGIN_PATH=str(external_plugin_dir))
    listed = subprocess.run([str(celwater), "effects", "ripple"], capture_output=True, text=True, env=env)
    assert listed.returncode == 0 and "params.wavelength" in listed.stdout
    out = tmp_path / "ripple"
    r = subprocess.run([str(celwater), "render", str(EXTERNAL / "ripple.json"), "--out", str(out), "-q"],
                       capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    files = all_files(out)
    assert "ripple.usda" in files and "vdb/height.0001.vdb" in files and "textures/crest.0004.exr" in files

    from pxr import Usd, UsdGeom, UsdValidation
    stage = Usd.Stage.Open(str(out / "ripple.usda"))
    mesh = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)][0]
    assert len(UsdGeom.Mesh(mesh).GetPointsAttr().GetTimeSamples()) == 4
    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    errors = [e.GetMessage() for e in ctx.Validate(stage) if e.GetType() == UsdValidation.ValidationErrorType.Error]
    assert errors == []

    # Bad params of an external effect are checked against its own schema, like any other.
    bad = subprocess.run([str(celwater), "render", str(EXTERNAL / "ripple.json"), "--out", str(tmp_path / "bad"),
                          "--set", "params.wavelenght=3"], capture_output=True, text=True, env=env)
    assert bad.returncode == 2 and "did you mean 'wavelength'" in bad.stderr
    assert not (tmp_path / "bad").exists()
