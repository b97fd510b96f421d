"""Farm scale: `celwater farm` prints an Open Job Description template that openjd-cli runs
locally (chunks of frames as separate tasks into one folder, then the Finish step); the same bytes
as one process. A task writes and computes only its own frames; the stage and manifest.json are
written from the frames' records by the run that completes the job. Speed is measured in
bench/farm_bench.py, not here."""
import json
import os
import re
import pathlib
import signal
import subprocess
import sys
import time

import yaml

from conftest import CELWATER, EXAMPLES, ROOT, all_files, clean_env, render, run, small_job

TEMPLATE = EXAMPLES / "farm" / "celwater-job.template.yaml"
OPENJD = pathlib.Path(sys.executable).parent / "openjd"


def farm_template(tmp_path, job, out, *args):
    r = run(["farm", job, "--out", out, *args])
    assert r.returncode == 0, r.stderr
    path = tmp_path / "job.template.yaml"
    path.write_text(r.stdout)
    return path, r


def records(out):
    return sorted(p.name for p in (out / ".frames").iterdir()) if (out / ".frames").exists() else []


def test_template_passes_openjd_checks(tmp_path):
    for template in (TEMPLATE, farm_template(tmp_path, small_job(tmp_path), tmp_path / "o", "--chunk", "4",
                                             "--set", "params.wind_speed=9")[0]):
        r = subprocess.run([str(OPENJD), "check", str(template)], capture_output=True, text=True)
        assert r.returncode == 0, r.stdout + r.stderr


def test_template_has_the_values_given_and_the_overrides_in_every_step(tmp_path):
    job = small_job(tmp_path, frames=10)
    path, r = farm_template(tmp_path, job, tmp_path / "o", "--chunk", "3", "--frames", "1001-1007",
                            "--set", "params.wind_speed=9", "--celwater", "/opt/celwater/bin/celwater")
    t = yaml.safe_load(path.read_text())
    defaults = {p["name"]: p.get("default") for p in t["parameterDefinitions"]}
    assert defaults == {"Celwater": "/opt/celwater/bin/celwater", "JobFile": str(job), "OutDir": str(tmp_path / "o"),
                        "Frames": "1001-1007", "ChunkSize": 3}
    assert [s["name"] for s in t["steps"]] == ["Frames", "Finish"]
    for step in t["steps"]:
        args = step["script"]["actions"]["onRun"]["args"]
        assert args[args.index("--set") + 1] == "params.wind_speed=9", step["name"]
    assert "--finish" in t["steps"][1]["script"]["actions"]["onRun"]["args"]
    assert "7 frames in 3 tasks" in r.stderr


def test_example_template_is_the_commands_output():
    """examples/farm is `celwater farm` of examples/ocean.json, machine paths made relative."""
    r = subprocess.run([str(CELWATER), "farm", "examples/ocean.json", "--chunk", "6", "--out", "out/ocean-farm",
                        "--celwater", "celwater", "-q"], capture_output=True, text=True, cwd=ROOT, env=clean_env())
    assert r.returncode == 0, r.stderr
    assert r.stdout.replace(str(ROOT) + "/", "") == TEMPLATE.read_text()


def test_ten_thousand_frames_template(tmp_path):
    job = small_job(tmp_path, frames=10000)
    _, r = farm_template(tmp_path, job, tmp_path / "o", "--chunk", "4")
    assert "10000 frames in 2500 tasks" in r.stderr
    assert "'1001-11000'" in r.stdout


def test_openjd_run_of_three_chunks_equals_one_process(tmp_path):
    job = small_job(tmp_path)
    reference = all_files(render(job, tmp_path / "one", "--usd-mode", "clips"))
    out = tmp_path / "farm"
    template, _ = farm_template(tmp_path, job, out, "--chunk", "2", "--celwater", str(CELWATER))
    r = subprocess.run([str(OPENJD), "run", str(template), "--step", "Finish", "--run-dependencies"],
                       capture_output=True, text=True, timeout=600, env=clean_env())
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert "Chunks run: 4" in r.stdout  # three chunks of Frames (2, 2, 1 frames), then Finish
    assert r.stdout.count("2 frames rendered, 0 skipped") == 2 and r.stdout.count("1 frames rendered") == 1
    farm = all_files(out)
    assert farm.keys() == reference.keys()
    assert [k for k in reference if farm[k] != reference[k]] == []
    assert ".frames" not in {pathlib.Path(k).parts[0] for k in farm}, "records are merged, then removed"


def test_a_chunk_writes_only_its_frames(tmp_path):
    """A 2-frame chunk of a 480-frame job: its frames' files and records, nothing that spans the job."""
    job = small_job(tmp_path, frames=480)
    out = render(job, tmp_path / "o", "--usd-mode", "clips", "--frames", "1011-1012")
    assert records(out) == ["1011.json", "1012.json"]
    assert not (out / "job.usda").exists() and not (out / "manifest.json").exists()
    assert sorted(p.name for p in (out / "layers" / "clips").iterdir()) == ["water_mesh.1011.usdc", "water_mesh.1012.usdc"]
    assert sorted(p.name for p in (out / "vdb").iterdir()) == ["height.1011.vdb", "height.1012.vdb"]
    rec = json.loads((out / ".frames" / "1011.json").read_text())
    assert sorted(rec["files"]) == ["layers/clips/water_mesh.1011.usdc", "preview/ocean.1011.png",
                                    "render/ocean.1011.exr", "textures/displacement.1011.exr",
                                    "textures/foam.1011.exr", "textures/sky.1011.exr",
                                    "vdb/height.1011.vdb"]
    assert "camera" in rec["usd"] and "structure" not in rec["usd"]


def test_single_mode_with_a_subset_writes_the_samples_of_its_frames_and_says_so(tmp_path):
    from pxr import Sdf, Usd
    job = small_job(tmp_path, frames=24)
    r = run(["render", job, "--out", tmp_path / "o", "--frames", "1003-1004"])
    assert r.returncode == 0, r.stderr
    assert "single USD mode: the stage holds the 2 frames rendered" in r.stderr
    mesh = Sdf.Layer.FindOrOpen(str(tmp_path / "o" / "layers" / "water_mesh.usdc"))
    assert mesh.ListTimeSamplesForPath("/World/FX/Water/Geom/WaterSurface.points") == [1003.0, 1004.0]
    stage = Usd.Stage.Open(str(tmp_path / "o" / "ocean.usda"))
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (1003.0, 1004.0)


def test_task_killed_mid_frame_then_run_again(tmp_path):
    """SIGKILL while a frame is being written: no partial file under a final name, and the task
    run again gives the same bytes; run once more, it is a no-op."""
    job = small_job(tmp_path, frames=8, resolution=512, render_resolution=[960, 540])
    reference = all_files(render(job, tmp_path / "one", "--usd-mode", "clips"))
    out = tmp_path / "farm"
    render(job, out, "--usd-mode", "clips", "--frames", "1005-1008")
    task = [str(CELWATER), "render", str(job), "--out", str(out), "--usd-mode", "clips", "--frames", "1001-1004",
            "--threads", "1", "--resume", "-q"]
    proc = subprocess.Popen(task, env=clean_env())
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and len(records(out)) < 5:
        time.sleep(0.005)
    time.sleep(0.05)  # into the next frame
    assert proc.poll() is None, "the task ended before it could be killed: make the frames bigger"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed = all_files(out)
    assert "job.usda" not in killed and "ocean.usda" not in killed and "manifest.json" not in killed
    for name, data in killed.items():
        if ".tmp-" not in name and not name.startswith(".frames/") and name != ".manifest.lock":
            assert data == reference[name], f"{name}: a partial file under its final name"

    again = subprocess.run(task[:-1] + ["-v"], capture_output=True, text=True, env=clean_env(), timeout=600)
    assert again.returncode == 0, again.stderr
    resumed = all_files(out)
    assert not [k for k in resumed if ".tmp-" in k], "temporaries of the killed task must be cleaned"
    assert resumed.keys() == reference.keys()
    assert [k for k in reference if resumed[k] != reference[k]] == []

    noop = subprocess.run(task[:-1] + ["-v"], capture_output=True, text=True, env=clean_env(), timeout=600)
    assert noop.returncode == 0, noop.stderr
    assert "0 frames rendered, 4 skipped" in noop.stderr
    assert "effect set-up 0 ms" in noop.stderr, "a finished task evaluates nothing"
    assert all_files(out) == resumed


def test_finish_fails_naming_missing_and_damaged_frames(tmp_path):
    job = small_job(tmp_path, frames=6)
    out = tmp_path / "farm"
    render(job, out, "--usd-mode", "clips", "--frames", "1001-1002")
    render(job, out, "--usd-mode", "clips", "--frames", "1005-1006")
    r = run(["farm", job, "--out", out, "--finish"])
    assert r.returncode == 1
    assert "2 of the job's 6 frames missing: 1003-1004" in r.stderr
    assert not (out / "manifest.json").exists() and not (out / "ocean.usda").exists()

    render(job, out, "--usd-mode", "clips", "--frames", "1003-1004")  # completes the job
    assert (out / "ocean.usda").exists() and records(out) == []
    ok = run(["farm", job, "--out", out, "--finish"])
    assert ok.returncode == 0 and "complete, nothing to write" in ok.stderr, ok.stderr

    (out / "textures" / "foam.1004.exr").unlink()
    with open(out / "vdb" / "height.1002.vdb", "r+b") as f:
        f.seek(100)
        f.write(b"\0\1\2\3")  # same size, other bytes
    bad = run(["farm", job, "--out", out, "--finish"])
    assert bad.returncode == 1
    assert "textures/foam.1004.exr (frame 1004)" in bad.stderr and "vdb/height.1002.vdb (frame 1002)" in bad.stderr

    fixed = run(["render", job, "--out", out, "--usd-mode", "clips", "--frames", "1001-1006", "--resume", "-v"])
    assert fixed.returncode == 0, fixed.stderr
    assert "2 frames rendered, 4 skipped" in fixed.stderr
    assert run(["farm", job, "--out", out, "--finish"]).returncode == 0


def test_32_concurrent_tasks_lose_no_manifest_entry(tmp_path):
    job = small_job(tmp_path, frames=64, resolution=16, render_resolution=[16, 16])
    reference = all_files(render(job, tmp_path / "one", "--usd-mode", "clips"))
    out = tmp_path / "farm"
    procs = [subprocess.Popen([str(CELWATER), "render", str(job), "--out", str(out), "--usd-mode", "clips",
                               "--frames", f"{1001 + 2 * k}-{1002 + 2 * k}", "--threads", "1", "-q"], env=clean_env())
             for k in range(32)]
    assert [p.wait(timeout=600) for p in procs] == [0] * 32
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["frames"] == list(range(1001, 1065))
    assert len(manifest["files"]) == len(reference) - 2  # all but manifest.json and .manifest.lock
    farm = all_files(out)
    assert farm.keys() == reference.keys()
    assert [k for k in reference if farm[k] != reference[k]] == []
    r = run(["farm", job, "--out", out, "--finish"])
    assert r.returncode == 0 and "complete" in r.stderr, r.stderr


def test_clip_extent_default_bounds_every_frame_and_a_fixed_camera_is_one_value(tmp_path):
    """USD_LAYOUT §4: the extent default is conservative, the union of every frame's, though the task
    of the first frame writes the topology knowing only its own frames (the last step writes it from
    the records). The ocean's fixed camera and sun are one default value each, not a sample a frame."""
    from pxr import Gf, Usd
    job = small_job(tmp_path, frames=6, write=["usd"])
    out = tmp_path / "o"
    render(job, out, "--usd-mode", "clips", "--frames", "1004-1006")
    render(job, out, "--usd-mode", "clips", "--frames", "1001-1003")
    stage = Usd.Stage.Open(str(out / "ocean.usda"))
    extent = stage.GetPrimAtPath("/World/FX/Water/Geom/WaterSurface").GetAttribute("extent")
    boxes = [Gf.Range3f(*extent.Get(f)) for f in range(1001, 1007)]
    union = Gf.Range3f()
    for box in boxes:
        union.UnionWith(box)
    assert boxes[0] != union, "the waves must change the extent for this test to mean anything"
    assert Gf.Range3f(*extent.Get(Usd.TimeCode.Default())) == union
    for path in ("/World/Cameras/ShotCam", "/World/Lights/Sun"):
        for name in ("xformOp:translate", "xformOp:rotateXYZ"):
            attr = stage.GetPrimAtPath(path).GetAttribute(name)
            assert attr.GetTimeSamples() == [] and attr.Get() is not None, (path, name)


def estimate(job, *args):
    r = run(["validate", job, "--estimate", *args])
    assert r.returncode == 0, r.stderr
    return r.stdout


def estimate_field(text, name):
    """The exact bytes (or the count) on an estimate line: 'name  12.3 MB (12345 bytes)'."""
    m = re.search(rf"^\s*{name}\s+(?:.*?\((\d+) bytes|(\d+))", text, re.M)
    assert m, f"no '{name}' in:\n{text}"
    return int(m.group(1) or m.group(2))


def test_estimate_matches_a_real_render_of_the_frame(tmp_path):
    """validate --estimate renders one frame into a temporary folder of its own: its bytes per frame
    are those of that frame rendered by `celwater render` (a farm task), kind by kind, and the
    job's total is within a few % of the real job's; nothing is left behind."""
    job = small_job(tmp_path, frames=6)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    r = run(["validate", job, "--estimate", "--chunk", "4"], env=clean_env(TMPDIR=str(tmp)))
    assert r.returncode == 0, r.stderr
    text = r.stdout
    assert list(tmp.iterdir()) == [], "the temporary folder is removed"
    assert sorted(tmp_path.iterdir()) == sorted([job, tmp]), "nothing written beside the job"
    assert estimate_field(text, "frames") == 6 and estimate_field(text, "tasks") == 2
    out = render(job, tmp_path / "o", "--usd-mode", "clips")
    actual = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    assert abs(estimate_field(text, "job total") - actual) < 0.05 * actual
    # A task's first frame that is not the job's: the bytes of that frame exactly, kind by kind.
    text = estimate(job, "--frames", "1003-1006", "--chunk", "4")
    manifest = json.loads((out / "manifest.json").read_text())
    sizes = {f: (out / f).stat().st_size for f in manifest["frame_files"]["1003"]}
    kinds = {"usd": "layers/clips/", "textures": "textures/", "vdb": "vdb/", "render": "render/",
             "preview": "preview/"}
    for kind, prefix in kinds.items():
        assert estimate_field(text, kind) == sum(s for f, s in sizes.items() if f.startswith(prefix)), kind
    assert estimate_field(text, "per frame") == sum(sizes.values())
    assert estimate_field(text, "frames") == 4 and estimate_field(text, "tasks") == 1


def test_estimate_of_ten_thousand_frames_answers_within_seconds(tmp_path):
    job = small_job(tmp_path, frames=24)
    t0 = time.monotonic()
    text = estimate(job, "--set", "frames.end=11000", "--chunk", "3")
    assert time.monotonic() - t0 < 20  # one frame evaluated, not 10,000
    assert estimate_field(text, "frames") == 10000
    assert estimate_field(text, "tasks") == 3334  # ceil(10000 / 3)
    per_frame = estimate_field(text, "per frame")
    assert estimate_field(text, "frames total") == 10000 * per_frame
    assert estimate_field(text, "job total") > 10000 * per_frame


def test_estimate_tasks_are_what_openjd_makes_of_the_frames(tmp_path):
    """A stepped or gapped --frames: OpenJD's CONTIGUOUS chunks split at every gap."""
    from openjd.model._step_param_space_iter import divide_int_list_into_contiguous_chunks
    job = small_job(tmp_path, frames=40)
    for spec, chunk in (("1001-1040", 7), ("1001-1020x2", 4), ("1001-1010,1015-1040", 8)):
        text = estimate(job, "--frames", spec, "--chunk", str(chunk))
        frames = sorted(set(parse_spec(spec)))
        assert estimate_field(text, "frames") == len(frames)
        assert estimate_field(text, "tasks") == len(divide_int_list_into_contiguous_chunks(chunk, frames)), spec
        assert f"estimate from frame {frames[0]}," in text


def parse_spec(spec):
    for part in spec.split(","):
        a, _, rest = part.partition("-")
        b, _, step = rest.partition("x")
        yield from range(int(a), int(b or a) + 1, int(step or 1))


def test_estimate_without_chunk_suggests_one(tmp_path):
    text = estimate(small_job(tmp_path, frames=12))
    chunk = int(re.search(r"chunks of (\d+) frames: suggested", text).group(1))
    assert estimate_field(text, "tasks") == -(-12 // chunk)


def test_estimate_bad_input_exits_2_and_writes_nothing(tmp_path):
    job = small_job(tmp_path, frames=6)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = clean_env(TMPDIR=str(tmp))
    for args, expected in ((["--set", "params.grid=7"], "params.grid"),
                           (["--frames", "2001-2002"], "--frames"),
                           (["--chunk", "0"], "--chunk"),
                           (["--set", "output.resolution=-1"], "output.resolution")):
        r = run(["validate", job, "--estimate", *args], env=env)
        assert r.returncode == 2 and expected in r.stderr, (args, r.stderr)
        assert r.stdout == "" and list(tmp.iterdir()) == [], args
    r = run(["validate", job, "--chunk", "4"], env=env)
    assert r.returncode == 2 and "--estimate" in r.stderr, r.stderr
