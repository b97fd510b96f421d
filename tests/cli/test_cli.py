"""The command line as a user meets it: bad input exits 2 and writes nothing; help, version,
validate, effects; overrides; frame selection; determinism across threads; kill and resume."""
import json
import os
import pathlib
import signal
import subprocess
import time

import pytest

from conftest import (BROKEN_PLUGINS, CELWATER, EXAMPLES, all_files, clean_env, render, run,
                      write_job)

OCEAN = EXAMPLES / "ocean.json"


def small_ocean(tmp_path, **params):
    """A quick ocean job (3 frames, small maps) with extra params."""
    job = json.loads(OCEAN.read_text())
    job["frames"] = {"start": 1001, "end": 1003, "fps": 24}
    job["output"] = {"resolution": 64, "render_resolution": [160, 90]}
    job["params"] = dict(job.get("params", {}), grid=64, **params)
    path = tmp_path / "small.json"
    path.write_text(json.dumps(job))
    return path


def full_ocean(tmp_path, frames):
    """The example ocean over frames 1..frames: long enough to be stopped half way."""
    job = json.loads(OCEAN.read_text())
    job["frames"] = {"start": 1, "end": frames, "fps": 24}
    path = tmp_path / "job.json"
    path.write_text(json.dumps(job))
    return path


def start_render(path, out, **kw):
    return subprocess.Popen([str(CELWATER), "render", str(path), "--out", str(out), "--threads", "1"],
                            env=clean_env(), **kw)


def test_help_and_version():
    h = run(["--help"])
    assert h.returncode == 0 and "render" in h.stdout and "validate" in h.stdout and "effects" in h.stdout
    r = run(["render", "--help"])
    assert r.returncode == 0
    for flag in ("--out", "--frames", "--set", "--threads", "--resume", "--usd-mode"):
        assert flag in r.stdout
    v = run(["--version"])
    assert v.returncode == 0 and v.stdout.startswith("celwater ")


def test_effects_lists_ocean_with_parameter_table():
    r = run(["effects"])
    assert r.returncode == 0 and "ocean" in r.stdout
    t = run(["effects", "ocean"])
    assert t.returncode == 0
    assert "params.grid" in t.stdout and "params.wind_speed" in t.stdout


def test_validate_ok():
    r = run(["validate", OCEAN])
    assert r.returncode == 0, r.stderr
    assert "ok" in r.stdout


# Each case: how to break the job, and what the one-line message must name.
BAD_JOBS = [
    ("syntax", '{"name": "x",, }', ["invalid JSON", ":1:"]),
    ("not_object", "[1, 2]", ["expected a JSON object"]),
    ("typo_key", {"framse": {"start": 1, "end": 2}}, ["framse: unknown key", "did you mean 'frames'"]),
    ("wrong_type", {"frames": {"start": "one", "end": 2}}, ["frames.start: expected an integer", '"one"']),
    ("missing_required", {"frames": {"start": 1}}, ["frames.end: expected an integer", "required"]),
    ("end_before_start", {"frames": {"start": 10, "end": 2}}, ["frames.end: expected an integer >= frames.start"]),
    ("range", {"output": {"resolution": 3}}, ["output.resolution: expected an integer >= 16", "found 3"]),
    ("enum", {"output": {"compression": "pizz"}}, ["output.compression: expected one of", "did you mean 'piz'"]),
    ("render_enum", {"output": {"render_compression": "rl"}},
     ["output.render_compression: expected one of", "did you mean 'rle'"]),
    ("bad_name", {"name": "my shot/1"}, ["name: expected a string"]),
    ("unknown_effect", {"effect": "oceann"}, ["effect: expected one of the installed effects", "did you mean 'ocean'"]),
    ("param_typo", {"params": {"wind_sped": 3}}, ["params.wind_sped: unknown key", "did you mean 'wind_speed'"]),
    ("param_type", {"params": {"wind_speed": "big"}}, ["params.wind_speed: expected a number", '"big"']),
    ("param_enum", {"params": {"grid": 100}}, ["params.grid: expected one of 64, 128, 256", "found 100"]),
    ("colorspace", {"output": {"colorspace": "NotASpace"}}, ["output.colorspace"]),
]


@pytest.mark.parametrize("case,change,expected", BAD_JOBS, ids=[c[0] for c in BAD_JOBS])
def test_bad_job_exits_2_and_writes_nothing(tmp_path, case, change, expected):
    job = tmp_path / "job.json"
    if isinstance(change, str):
        job.write_text(change)
    else:
        write_job(job, **change)
    out = tmp_path / "out"
    r = run(["render", job, "--out", out])
    assert r.returncode == 2, r.stderr
    for text in expected:
        assert text in r.stderr, f"{text!r} not in {r.stderr!r}"
    assert not out.exists(), "bad input must write nothing"
    assert "Traceback" not in r.stderr and "terminate" not in r.stderr
    # validate says the same
    assert run(["validate", job]).returncode == 2


BAD_ARGS = [
    ("missing_file", ["render", "nope.json"], ["nope.json: cannot read the job file"]),
    ("set_without_equals", ["render", OCEAN, "--set", "params.grid"], ["expected KEY=VALUE"]),
    ("set_bad_value", ["render", OCEAN, "--set", "params.choppiness=huge"], ["params.choppiness: expected a number", '"huge"']),
    ("set_unknown_key", ["render", OCEAN, "--set", "output.resoluton=64"], ["did you mean 'resolution'"]),
    ("frames_grammar", ["render", OCEAN, "--frames", "1001-x"], ["--frames:"]),
    ("frames_outside", ["render", OCEAN, "--frames", "1-3"], ["--frames: expected frames of the job"]),
    ("unknown_option", ["render", OCEAN, "--fast"], ["--fast"]),
    ("usd_mode", ["render", OCEAN, "--usd-mode", "layers"], ["--usd-mode"]),
    ("threads", ["render", OCEAN, "--threads", "-1"], ["--threads"]),
    ("ocio_missing", ["render", OCEAN, "--ocio-config", "missing.ocio"], ["colour config"]),
    ("no_subcommand", [], ["subcommand"]),
]


@pytest.mark.parametrize("case,args,expected", BAD_ARGS, ids=[c[0] for c in BAD_ARGS])
def test_bad_arguments_exit_2_and_write_nothing(tmp_path, case, args, expected):
    out = tmp_path / "out"
    extra = ["--out", out] if args and args[0] == "render" else []
    r = run([*args, *extra], cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    for text in expected:
        assert text in r.stderr, f"{text!r} not in {r.stderr!r}"
    assert not out.exists()


def test_bad_ocio_env_is_an_input_error(tmp_path):
    bad = tmp_path / "bad.ocio"
    bad.write_text("this is not an OCIO config\n")
    out = tmp_path / "out"
    r = run(["render", OCEAN, "--out", out], env=clean_env(OCIO=str(bad)))
    assert r.returncode == 2 and "colour config" in r.stderr
    assert not out.exists()


@pytest.mark.parametrize("module,expected,code", [
    ("noentry", "no entry point 'celwater_effect_module'", 2),
    ("wrongversion", "built for effect interface version", 2),
    ("throwsatstart", "refusing to start (test fixture)", 2),
    ("throwsatframe", "cannot evaluate (test fixture)", 1),
])
def test_broken_plugins_fail_cleanly(tmp_path, module, expected, code):
    job = tmp_path / "job.json"
    job.write_text(json.dumps({"name": "broken", "effect": module, "frames": {"start": 1, "end": 2}}))
    out = tmp_path / "out"
    r = run(["render", job, "--out", out], env=clean_env(CELWATER_PLUGIN_PATH=str(BROKEN_PLUGINS)))
    assert r.returncode == code, r.stderr
    assert expected in r.stderr
    assert "Segmentation" not in r.stderr
    # no file that a reader could mistake for a finished one
    if out.exists():
        assert not [p for p in out.rglob("*") if p.is_file() and p.suffix in (".exr", ".vdb", ".usda", ".usdc", ".png")]


def test_set_overrides_change_the_output(tmp_path):
    import OpenEXR
    job = small_ocean(tmp_path)
    a = render(job, tmp_path / "a")
    b = render(job, tmp_path / "b", "--set", "params.wind_speed=20", "--set", "output.resolution=32")
    with OpenEXR.File(str(b / "textures" / "foam.1001.exr")) as f:
        assert f.header()["dataWindow"][1][0] == 31  # 32 pixels wide: --set reached the writer
    ha = (a / "vdb" / "height.1001.vdb").read_bytes()
    hb = (b / "vdb" / "height.1001.vdb").read_bytes()
    assert ha != hb  # another wind gives other waves


def test_maps_and_renders_take_their_own_compression(tmp_path):
    import OpenEXR
    job = small_ocean(tmp_path)
    out = render(job, tmp_path / "o", "--frames", "1001", "--set", "output.compression=zip",
                 "--set", "output.render_compression=zips")
    with OpenEXR.File(str(out / "textures" / "foam.1001.exr")) as f:
        assert f.header()["compression"] == OpenEXR.ZIP_COMPRESSION
    (render_exr,) = (out / "render").glob("*.1001.exr")
    with OpenEXR.File(str(render_exr)) as f:
        assert f.header()["compression"] == OpenEXR.ZIPS_COMPRESSION


def test_frames_subset_and_padding(tmp_path):
    job = small_ocean(tmp_path)
    out = render(job, tmp_path / "o", "--frames", "1001,1003", "--set", "output.padding=6")
    names = sorted(p.name for p in (out / "vdb").iterdir())
    assert names == ["height.001001.vdb", "height.001003.vdb"]


def test_a_render_without_image_inputs_never_loads_openimageio(tmp_path):
    """OIIO's ~260 libraries cost every process ~0.45 s before main: the writers use OpenEXR and
    libpng, and OIIO is a module loaded only to read an image a job names."""
    linked = subprocess.run(["ldd", str(CELWATER)], capture_output=True, text=True, check=True).stdout
    assert "libOpenImageIO" not in linked and "libopencv" not in linked
    out = tmp_path / "o"
    r = subprocess.run([str(CELWATER), "render", str(small_ocean(tmp_path)), "--out", str(out), "-q",
                        "--frames", "1001"], capture_output=True, text=True,
                       env=clean_env(LD_DEBUG="files", LD_DEBUG_OUTPUT=str(tmp_path / "ld")))
    assert r.returncode == 0, r.stderr
    loaded = "".join(p.read_text() for p in tmp_path.glob("ld.*"))
    assert "libOpenEXR" in loaded  # the log is real: the EXR writer's library is in it
    assert "libOpenImageIO" not in loaded and "celwater_image_input" not in loaded


def test_threads_give_identical_bytes(tmp_path):
    job = small_ocean(tmp_path)
    one = all_files(render(job, tmp_path / "t1", "--threads", "1"))
    two = all_files(render(job, tmp_path / "t2", "--threads", "2"))
    assert one.keys() == two.keys()
    different = [k for k in one if one[k] != two[k]]
    assert not different, f"files differ between 1 and 2 threads: {different}"


def test_frame_order_and_chunking_give_identical_bytes(tmp_path):
    job = small_ocean(tmp_path)
    whole = all_files(render(job, tmp_path / "whole", "--usd-mode", "clips"))
    chunked = tmp_path / "chunked"
    render(job, chunked, "--usd-mode", "clips", "--frames", "1003")
    render(job, chunked, "--usd-mode", "clips", "--frames", "1001-1002", "--resume")
    parts = all_files(chunked)
    assert parts.keys() == whole.keys()
    for name, data in whole.items():
        assert parts[name] == data, f"{name} differs when rendered in chunks"


def test_concurrent_farm_tasks_share_one_manifest(tmp_path):
    """Two processes render different frames into one folder at once (farm tasks): the manifest
    ends up with every frame, the same bytes as one process."""
    job = small_ocean(tmp_path)
    whole = all_files(render(job, tmp_path / "whole", "--usd-mode", "clips"))
    out = tmp_path / "farm"
    procs = [subprocess.Popen([str(CELWATER), "render", str(job), "--out", str(out), "--usd-mode", "clips",
                               "--frames", spec, "-q"], env=clean_env())
             for spec in ("1001", "1002", "1003")]
    assert [p.wait(timeout=300) for p in procs] == [0, 0, 0]
    farm = all_files(out)
    assert farm.keys() == whole.keys()
    assert [k for k in whole if farm[k] != whole[k]] == []


def test_sigkill_then_resume_gives_the_same_bytes(tmp_path):
    path = full_ocean(tmp_path, 16)
    reference = all_files(render(path, tmp_path / "reference", "--threads", "1"))

    out = tmp_path / "killed"
    proc = start_render(path, out, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    manifest = out / "manifest.json"
    deadline = time.time() + 120
    done_frames = 0
    while time.time() < deadline and proc.poll() is None:
        try:
            done_frames = len(json.loads(manifest.read_text())["frames"])
        except (OSError, ValueError, KeyError):
            done_frames = 0
        if done_frames >= 2:
            break
        time.sleep(0.01)
    assert proc.poll() is None, "the run ended before it could be killed: make the job longer"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed = all_files(out)
    assert "ocean.usda" not in killed, "the stage is written last"
    assert len(json.loads(killed["manifest.json"])["frames"]) < 16

    r = run(["render", path, "--out", out, "--threads", "1", "--resume", "-v"])
    assert r.returncode == 0, r.stderr
    assert "skipped" in r.stderr
    resumed = all_files(out)
    assert not [k for k in resumed if ".tmp-" in k], "temporaries of the killed run must be cleaned"
    assert resumed.keys() == reference.keys()
    assert [k for k in reference if resumed[k] != reference[k]] == []


def test_sigterm_stops_cleanly_and_says_resume(tmp_path):
    path = full_ocean(tmp_path, 48)
    out = tmp_path / "o"
    proc = start_render(path, out, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and not (out / "manifest.json").exists():
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "--resume" in err
    assert not [p for p in out.rglob("*") if ".tmp-" in p.name]


def test_outputs_not_asked_for_are_neither_written_nor_referenced(tmp_path):
    """output.write without textures and render: the effect may skip those parts, and the stage
    references no file that was not written (UsdValidation finds every dependency)."""
    from pxr import Usd, UsdValidation
    job = small_ocean(tmp_path)
    out = render(job, tmp_path / "o", "--set", 'output.write=["usd","vdb"]')
    assert sorted(p.name for p in out.iterdir()) == [".manifest.lock", "layers", "manifest.json", "ocean.dcc.json",
                                                     "ocean.usda", "vdb"]
    assert not (out / "layers" / "water_look.usda").exists()
    stage = Usd.Stage.Open(str(out / "ocean.usda"))
    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    assert [e.GetMessage() for e in ctx.Validate(stage) if e.GetType() == UsdValidation.ValidationErrorType.Error] == []
    textures_only = render(job, tmp_path / "t", "--set", 'output.write=["textures"]')
    assert sorted(p.name for p in textures_only.iterdir()) == [".manifest.lock", "manifest.json", "textures"]
