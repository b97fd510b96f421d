"""The Blender add-on (dcc/blender as a Blender 4.2+ extension) in PyPI bpy 4.4 without usd-core:
register() adds File > Import > "celwater stage (.usda)", the operator imports a stage with its
options and reports it, refuses a stage the helper cannot import leaving the scene as it was,
and unregister() removes it; the zip scripts/build-blender-addon.py makes installs with Blender's
own extension installer and enables the same operator."""
import shutil
import subprocess
import sys

import zipfile

import pytest

from conftest import BLENDER_PYTHON, EXAMPLES, ROOT, clean_env, render, run_python
from test_blender import NEEDS_BPY

pytestmark = NEEDS_BPY


@pytest.fixture(scope="module")
def wake(tmp_path_factory):
    return render(EXAMPLES / "wake.json", tmp_path_factory.mktemp("addon_wake"), "--frames", "1001-1003",
                  "--set", "params.ocean.grid=64", "--set", "output.resolution=64",
                  "--set", "params.mesh.margin=10", "--set", 'output.write=["usd","textures"]')


# The add-on from the source folder (the package `blender` under dcc/): argv stage, refused stage.
REGISTER = """
import sys, json
sys.path.insert(0, {dcc!r})
import bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
import blender as addon
ops = lambda: hasattr(bpy.types, "IMPORT_SCENE_OT_celwater_stage")
out = {{"before": ops()}}
addon.register()
out["registered"] = ops()
out["menu"] = any(getattr(f, "__name__", "") == "menu_import" for f in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize())
out["undo"] = "UNDO" in addon.IMPORT_SCENE_OT_celwater_stage.bl_options
scene = bpy.context.scene
scene.frame_start, scene.frame_end = 1, 250
out["kept range"] = list(bpy.ops.import_scene.celwater_stage(filepath=sys.argv[1], frame_range=False, set_camera=False))
out["range"], out["camera"] = [scene.frame_start, scene.frame_end], scene.camera.name if scene.camera else None
bpy.ops.wm.read_factory_settings(use_empty=True)
out["result"] = list(bpy.ops.import_scene.celwater_stage(filepath=sys.argv[1]))
out["objects"] = len(bpy.data.objects)
scene = bpy.context.scene
out["range set"], out["camera set"] = [scene.frame_start, scene.frame_end], scene.camera.name if scene.camera else None
out["active"] = [n.label for n in bpy.data.materials["WaterMat"].node_tree.nodes if n.type == "OUTPUT_MATERIAL" and n.is_active_output]
bpy.ops.wm.read_factory_settings(use_empty=True)
before = len(bpy.data.objects), len(bpy.data.materials), len(bpy.data.images)
try:  # called from Python, an operator's error report is raised
    out["refused"] = list(bpy.ops.import_scene.celwater_stage(filepath=sys.argv[2]))
except RuntimeError as e:
    out["refused"] = str(e)
out["left"] = [len(bpy.data.objects), len(bpy.data.materials), len(bpy.data.images)] == list(before)
addon.unregister()
out["unregistered"] = not ops()
out["menu after"] = any(getattr(f, "__name__", "") == "menu_import" for f in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize())
emit(out)
"""


def test_register_import_and_unregister(wake, tmp_path):
    refused = tmp_path / "old"
    shutil.copytree(wake, refused)
    (refused / "wake.dcc.json").unlink()
    got = run_python(BLENDER_PYTHON, REGISTER.format(dcc=str(ROOT / "dcc")), wake / "wake.usda",
                     refused / "wake.usda")
    assert not got["before"] and got["registered"] and got["menu"] and got["undo"], got
    assert got["kept range"] == ["FINISHED"] and got["range"] == [1, 250] and got["camera"] is None, got
    assert got["result"] == ["FINISHED"] and got["objects"] > 5, got
    assert got["range set"] == [1001, 1003] and got["camera set"] == "ShotCam", got
    assert got["active"] == ["celwater cel look"], got
    assert "Error: celwater:" in got["refused"] and "wake.dcc.json is missing" in got["refused"], got
    assert got["left"], got
    assert got["unregistered"] and not got["menu after"], got


# Installs the zip (argv 1) into a user folder of its own (argv 2) with Blender's installer, enabled,
# and imports a stage (argv 3) through the operator it registers.
INSTALL = """
import os, sys
os.environ["BLENDER_USER_RESOURCES"] = sys.argv[2]  # before Blender starts: not the user's own
import bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
installed = list(bpy.ops.extensions.package_install_files(filepath=sys.argv[1], repo="user_default",
                                                         enable_on_install=True))
out = {"installed": installed, "enabled": [m for m in bpy.context.preferences.addons.keys() if "celwater" in m],
       "operator": hasattr(bpy.types, "IMPORT_SCENE_OT_celwater_stage")}
out["import"] = list(bpy.ops.import_scene.celwater_stage(filepath=sys.argv[3]))
out["cel"] = [n.label for n in bpy.data.materials["WaterMat"].node_tree.nodes if n.type == "OUTPUT_MATERIAL" and n.is_active_output]
emit(out)
"""


def test_the_extension_zip_installs_and_reports_in_the_info_bar(wake, tmp_path):
    built = subprocess.run([sys.executable, str(ROOT / "scripts" / "build-blender-addon.py"), str(tmp_path)],
                           capture_output=True, text=True, env=clean_env(), timeout=60)
    assert built.returncode == 0, built.stderr
    zip_path = tmp_path / "celwater-0.1.0.zip"
    again = subprocess.run([sys.executable, str(ROOT / "scripts" / "build-blender-addon.py"), str(tmp_path / "again")],
                           capture_output=True, text=True, env=clean_env(), timeout=60)
    assert again.returncode == 0 and (tmp_path / "again" / zip_path.name).read_bytes() == zip_path.read_bytes()
    assert sorted(zipfile.ZipFile(zip_path).namelist()) == ["__init__.py", "blender_manifest.toml",
                                                            "celwater_blender.py"]
    # The operator's report, in the background, is what Blender prints of it.
    got, said = run_python(BLENDER_PYTHON, INSTALL, zip_path, tmp_path / "user", wake / "wake.usda",
                           with_output=True)
    assert got["installed"] == ["FINISHED"] and got["enabled"] == ["bl_ext.user_default.celwater"], got
    assert got["operator"] and got["import"] == ["FINISHED"] and got["cel"] == ["celwater cel look"], got
    assert "Info: celwater: wake.usda:" in said and "cel look: WaterMat (water)" in said, said[-3000:]
    assert (tmp_path / "user" / "extensions" / "user_default" / "celwater" / "blender_manifest.toml").is_file()
