"""celwater.render writes what `celwater render` writes, byte for byte (every file), and
celwater.evaluate gives, value for value, what those files hold for that frame: the EXR maps
(OpenEXR), the height VDB (OpenVDB's own reader) and the USD mesh (usd-core)."""
import json
import subprocess
import sys

import numpy as np
import OpenEXR
import pytest
from pxr import Usd, UsdGeom

import celwater
from conftest import EXAMPLES, all_files, clean_env, render, run_python
from python_helpers import package_command, small_ocean


def small_job(tmp_path, example, **changes):
    job = json.loads((EXAMPLES / example).read_text())
    job["frames"] = dict(job["frames"], end=job["frames"]["start"] + 2)
    job["output"] = dict(job.get("output", {}), resolution=64, render_resolution=[160, 90])
    for key, value in changes.items():  # dotted paths below params
        *parents, last = key.split(".")
        node = job["params"]
        for k in parents:
            node = node.setdefault(k, {})
        node[last] = value
    path = tmp_path / example
    path.write_text(json.dumps(job))
    if not (tmp_path / "assets").exists():
        (tmp_path / "assets").symlink_to(EXAMPLES / "assets")  # the ship and the fish, drawn in the shot
    return path


@pytest.mark.parametrize("example,mode,changes", [
    ("ocean.json", "single", {"grid": 64}),
    ("ocean.json", "clips", {"grid": 64}),
    ("wake.json", "clips", {"ocean.grid": 64}),
    ("caustics.json", "single", {}),
])
def test_render_writes_the_commands_bytes(tmp_path, example, mode, changes):
    path = small_job(tmp_path, example, **changes)
    cli = all_files(render(path, tmp_path / "cli", "--usd-mode", mode))
    calls = []
    summary = celwater.render(celwater.Job.load(path), tmp_path / "py", usd_mode=mode,
                              progress=lambda *a: calls.append(a))
    py = all_files(tmp_path / "py")
    assert py.keys() == cli.keys()
    assert [k for k in cli if py[k] != cli[k]] == []
    frames = json.loads(path.read_text())["frames"]
    expected = list(range(frames["start"], frames["end"] + 1))
    assert sorted(c[0] for c in calls) == expected
    assert [c[1] for c in calls] == [1, 2, 3] and {c[2] for c in calls} == {3}
    assert summary.status == "complete" and summary.frames == expected and summary.rendered == 3
    assert summary.files == len(json.loads(py["manifest.json"])["files"])
    assert summary.bytes == sum(len(v) for k, v in py.items() if k != "manifest.json")
    assert summary.stage_seconds["evaluate"] > 0 and summary.seconds > 0
    # And the package's own command writes them too.
    if example == "ocean.json":
        r = subprocess.run([str(package_command()), "render", str(path), "--out", str(tmp_path / "pkg"),
                            "--usd-mode", mode, "-q"], capture_output=True, text=True, env=clean_env())
        assert r.returncode == 0, r.stderr
        pkg = all_files(tmp_path / "pkg")
        assert pkg.keys() == cli.keys() and [k for k in cli if pkg[k] != cli[k]] == []


def test_frames_threads_and_resume(tmp_path):
    path = small_ocean(tmp_path, frames=6)
    job = celwater.Job.load(path)
    reference = all_files(render(path, tmp_path / "cli", "--usd-mode", "clips", "--frames", "1002-1004"))
    s = celwater.render(job, tmp_path / "py", frames=[1002, 1003, 1004], threads=1, usd_mode="clips")
    assert s.status == "pending" and "3 of the job's 6 frames" in s.pending_note
    assert all_files(tmp_path / "py") == reference
    s = celwater.render(job, tmp_path / "py", usd_mode="clips", resume=True)
    assert (s.rendered, s.skipped, s.status) == (3, 3, "complete")
    assert all_files(tmp_path / "py") == all_files(render(path, tmp_path / "all", "--usd-mode", "clips"))


def exr_channels(path):
    with OpenEXR.File(str(path), separate_channels=True) as f:
        return {name: c.pixels for name, c in f.channels().items()}


def test_evaluate_equals_the_written_frame(tmp_path):
    path = small_ocean(tmp_path, frames=3)
    out = render(path, tmp_path / "out", "--usd-mode", "single")
    job = celwater.Job.load(path)
    frame = celwater.evaluate(job, 1002, shot=True)
    assert frame.frame == 1002
    # Textures: the EXR holds half floats of the same values, channel by channel.
    for name, layer in frame.layers.items():
        file = out / "textures" / f"{name}.1002.exr"
        if not file.exists():
            continue  # kept for the shot only
        written = exr_channels(file)
        assert sorted(written) == sorted(layer.channels)
        for i, channel in enumerate(layer.channels):
            value = layer.pixels[:, :, i]
            expected = value if channel in layer.float_channels else value.astype(np.float16)
            assert np.array_equal(written[channel], expected), (name, channel)
    # The shot with its AOVs: every channel of the render EXR, as stored (half or float).
    render_exr = exr_channels(out / "render" / "ocean.1002.exr")
    shot = frame.render
    assert shot.shape == (90, 160, len(frame.render_channels))
    assert sorted(render_exr) == sorted(frame.render_channels)
    for i, c in enumerate(frame.render_channels):
        assert np.array_equal(render_exr[c], shot[:, :, i].astype(render_exr[c].dtype), equal_nan=True), c
    # USD: the water mesh's points and normals at time 1002, exactly.
    stage = Usd.Stage.Open(str(out / "ocean.usda"))
    water = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh) and p.GetName() == "WaterSurface"
                 and "Prototypes" not in str(p.GetPath()))
    mesh = UsdGeom.Mesh(water)
    assert np.array_equal(np.array(mesh.GetPointsAttr().Get(1002), dtype=np.float32), frame.surface.points)
    assert np.array_equal(np.array(mesh.GetNormalsAttr().Get(1002), dtype=np.float32), frame.surface.normals)
    assert np.array_equal(np.array(mesh.GetFaceVertexIndicesAttr().Get()), frame.surface.face_vertex_indices)
    assert np.array_equal(np.array(mesh.GetFaceVertexCountsAttr().Get()), frame.surface.face_vertex_counts)
    cam = UsdGeom.Camera(stage.GetPrimAtPath("/World/Cameras/ShotCam") or
                         next(p for p in stage.Traverse() if p.IsA(UsdGeom.Camera)))
    # (USD's lens and film back are in tenths of a scene unit: compare the field of view)
    assert cam.GetFocalLengthAttr().Get(1002) / cam.GetHorizontalApertureAttr().Get(1002) == \
        pytest.approx(frame.camera.focal_length / frame.camera.horizontal_aperture)
    # VDB: every voxel of each grid, read by OpenVDB's Python module (Debian's, /usr/bin/python3).
    script = ("import sys, pyopenvdb as vdb\n"
              "grids, meta = vdb.readAll(sys.argv[1])\n"
              "emit({g.name: {'origin': list(g.transform.indexToWorld((0, 0, 0))),\n"
              "               'voxel': list(g.transform.voxelSize()),\n"
              "               'voxels': [[list(it.min), it.value] for it in g.citerOnValues()]} for g in grids})")
    grids = run_python("/usr/bin/python3", script, out / "vdb" / "height.1002.vdb")
    assert sorted(grids) == sorted(frame.fields)
    for name, grid in grids.items():
        field = frame.fields[name]
        assert grid["origin"] == [field.origin[0], 0.0, field.origin[1]]
        assert grid["voxel"] == [field.voxel_size] * 3
        assert len(grid["voxels"]) == field.values.size
        for (i, j, k), value in grid["voxels"]:
            assert j == 0 and value == field.values[k, i], (name, i, k)


def test_evaluate_shares_the_frames_memory(tmp_path):
    job = celwater.Job.load(small_ocean(tmp_path))
    a = celwater.evaluate(job, 1001)
    kept = {name: layer.pixels.copy() for name, layer in a.layers.items()}
    points = a.surface.points.copy()
    owner = a.surface.points.base
    arrays = [a.surface.points, a.surface.normals, a.surface.st, a.fields["height"].values, a.camera.translate,
              *(layer.pixels for layer in a.layers.values())]
    for array in arrays:
        assert not array.flags.owndata and not array.flags.writeable and array.base is owner
    assert a.surface.points.dtype == np.float32 and a.surface.points.shape == (65 * 65, 3)
    assert a.layers["displacement"].pixels.shape == (64, 64, 3)
    # Later frames reuse buffers only once nothing holds them: `a` is untouched by them.
    for f in (1002, 1003, 1004, 1002):
        b = celwater.evaluate(job, f)
        del b
    assert np.array_equal(a.surface.points, points)
    assert all(np.array_equal(a.layers[n].pixels, kept[n]) for n in kept)
    again = celwater.evaluate(job, 1001)
    assert np.array_equal(again.surface.points, points)
    assert all(np.array_equal(again.layers[n].pixels, kept[n]) for n in kept)


def test_render_imports_no_usd_python_and_prints_nothing(tmp_path):
    """Inside Python, celwater's USD libraries load no Python bindings (Tf would import the
    `pxr` of another installation, usd-core here), and a quiet render says nothing on stderr."""
    script = ("import sys, celwater\n"
              "s = celwater.render(celwater.Job.load(sys.argv[1]), sys.argv[2], usd_mode='clips')\n"
              "print(s.status, 'pxr' in sys.modules, sorted(m for m in sys.modules if m.startswith('pxr')))\n")
    r = subprocess.run([sys.executable, "-c", script, str(small_ocean(tmp_path, frames=2)), str(tmp_path / "o")],
                       capture_output=True, text=True, env=clean_env())
    assert r.returncode == 0, r.stderr
    assert r.stdout.split()[:2] == ["complete", "False"], r.stdout
    assert r.stderr == ""
