"""celwater inside Blender's Python: PyPI bpy 4.4 (CPython 3.11, carrying its own USD, TBB,
OpenEXR, OpenVDB and OCIO) and celwater in one process, imported in both orders, then
celwater.render and the Blender helper's import_stage on its result. Each in a child process
(bpy is a whole Blender, one per process). The child reports the libraries mapped, so the test
also checks that celwater's stay its own: OpenUSD's libPxr* (its versioned namespace) beside
Blender's libusd_ms, one TBB runtime for celwater's libraries (pxr-tbb's; Debian's libtbb.so.12
never loaded), and Blender's own libraries loaded once each."""
import importlib.util
import sys

import pytest

from conftest import EXAMPLES, ROOT, run_python

HAVE = all(importlib.util.find_spec(m) is not None for m in ("bpy", "celwater"))
pytestmark = pytest.mark.skipif(not HAVE, reason="PyPI bpy==4.4.0 and the celwater package (scripts/test.sh "
                                "installs both) are needed")

SCRIPT = r"""
import sys
if sys.argv[1] == "bpy":
    import bpy
    import celwater
else:
    import celwater
    import bpy
sys.path.insert(0, sys.argv[3])
import celwater_blender
bpy.ops.wm.read_factory_settings(use_empty=True)
job = celwater.Job.load(sys.argv[4])
for key, value in (("params.grid", 64), ("output.resolution", 64), ("output.render_resolution", [160, 90]),
                   ("frames.end", 1003)):
    job.set(key, value)
summary = celwater.render(job, sys.argv[2], usd_mode="clips")
frame = celwater.evaluate(job, 1002)
result = celwater_blender.import_stage(str(summary.out / "ocean.usda"))
scene = bpy.context.scene
water = [o for o in bpy.data.objects if o.type == "MESH" and "Water" in o.name]
maps = sorted({line.split()[-1] for line in open("/proc/self/maps") if ".so" in line})
emit({"status": summary.status, "rendered": summary.rendered, "points": int(frame.surface.points.shape[0]),
      "objects": result["objects"], "camera": scene.camera.name if scene.camera else None,
      "range": [scene.frame_start, scene.frame_end], "water": [o.name for o in water],
      "vertices": [len(o.data.vertices) for o in water], "maps": maps})
"""


@pytest.mark.parametrize("first", ["bpy", "celwater"])
def test_bpy_and_celwater_in_one_process(tmp_path, first):
    out = tmp_path / "out"
    r = run_python(sys.executable, SCRIPT, first, out, ROOT / "dcc" / "blender", EXAMPLES / "ocean.json")
    assert r["status"] == "complete" and r["rendered"] == 3 and r["points"] == 65 * 65
    assert r["objects"] and r["camera"] == "ShotCam" and r["range"] == [1001, 1003]
    assert 65 * 65 in r["vertices"], r["water"]
    maps = r["maps"]
    tbb = [m for m in maps if "/libtbb" in m and "malloc" not in m and "usd_core" not in m]
    pxr_tbb = [m for m in tbb if m.endswith("/TBB/lib/libtbb.so")]
    assert len(pxr_tbb) == 1, tbb
    assert not [m for m in tbb if m.startswith(("/usr/lib", "/lib"))], "Debian's TBB would be a second runtime"
    if first == "celwater":
        # Blender asked for libtbb.so.12 after celwater: it got celwater's forward to pxr-tbb.
        assert [m for m in tbb if "/bpy/" in m] == [], tbb
    else:
        # Blender's own TBB, and celwater's libraries bound to pxr-tbb (README: the module's libraries).
        assert [m for m in tbb if "/bpy/" in m], tbb
    assert any(m.endswith("/libPxrSdf.so") for m in maps) and any(m.endswith("/bpy/lib/libusd_ms.so") for m in maps)
    names = [m.rsplit("/", 1)[-1] for m in maps]
    assert sorted({n for n in names if names.count(n) > 1}) == [], "a library loaded twice"
    # celwater's and Blender's different versions sit side by side, each once.
    for lib in ("libopenvdb.so.10.0", "libopenvdb.so.12.0", "libOpenColorIO.so.2.1", "libOpenColorIO.so.2.4"):
        assert sum(m.endswith(lib) or m.rsplit("/", 1)[-1].startswith(lib + ".") for m in maps) == 1, lib
