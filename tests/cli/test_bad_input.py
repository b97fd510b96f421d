"""Bad input never crashes or hangs (issue 10): huge values, numbers that do not fit, duplicate
keys, files that are not files, names too long for the file system, unknown commands and broken
modules on the plugin path. Each case: exit 2, one message naming the field or argument, nothing
written, and an answer within seconds (a subprocess timeout, so a hang fails instead of waiting)."""
import json
import os
import pathlib
import shutil
import subprocess
import threading

import pytest

from conftest import BROKEN_PLUGINS, CELWATER, EXAMPLES, clean_env

OCEAN = EXAMPLES / "ocean.json"
FAST = 30  # seconds: every case answers in well under a second; 30 leaves room for a busy machine


def run(args, env=None, cwd=None, timeout=FAST):
    return subprocess.run([str(CELWATER), *map(str, args)], capture_output=True, text=True,
                          env=env or clean_env(), cwd=cwd, timeout=timeout)


def job_text(raw=None, **changes):
    """examples/ocean.json with top-level keys replaced; `raw` maps placeholder strings in the
    result to JSON text that json.dumps cannot write (1e400, huge integers, duplicate keys)."""
    job = json.loads(OCEAN.read_text())
    job.update(changes)
    text = json.dumps(job)
    for placeholder, replacement in (raw or {}).items():
        text = text.replace(json.dumps(placeholder), replacement)
    return text


FRAMES = {"start": 1001, "end": 1024, "fps": 24}


def expect_bad(tmp_path, args, expected, cwd=None, env=None):
    """Runs `args` (render gets --out tmp/out) and checks exit 2, the message and that nothing
    was written; validate must agree for job problems."""
    out = tmp_path / "out"
    extra = ["--out", out] if args and args[0] == "render" and "--out" not in args else []
    r = run([*args, *extra], cwd=cwd or tmp_path, env=env)
    assert r.returncode == 2, f"exit {r.returncode}:\n{r.stderr[-2000:]}"
    for text in expected:
        assert text in r.stderr, f"{text!r} not in {r.stderr[-2000:]!r}"
    assert "Segmentation" not in r.stderr and "terminate" not in r.stderr
    assert len(r.stderr) < 20000, "messages must stay readable (values are cut)"
    assert not out.exists(), "bad input must write nothing"
    assert not (tmp_path / "out").exists()
    return r


# Job files that must be refused: (id, file text, words the message must contain).
BAD_JOB_TEXTS = [
    ("name_100k", job_text(name="a" * 100_000), ["name: expected a string of at most 200 characters",
                                                 "found a string of 100000 characters"]),
    ("name_100k_bad_chars", job_text(name="a/" * 50_000), ["name: expected a string"]),
    ("name_300", job_text(name="n" * 300), ["name: expected a string of at most 200 characters"]),
    # Within maxLength but too long for the file names a render writes (name.####.exr + temporary).
    ("name_too_long_for_files", job_text(name="n" * 180),
     ["name: expected at most", "fits 255 bytes", "found 180 bytes"]),
    ("write_million", job_text(output={"write": ["usd"] * 1_000_000}),
     ["output.write: expected an array", "of at most 5 items", "found an array of 1000000 items"]),
    ("write_duplicates", job_text(output={"write": ["usd", "vdb", "usd"]}),
     ["output.write: expected", "without duplicates", '"usd" at [0] and [2]']),
    ("fps_1e400", job_text(frames=dict(FRAMES, fps="@"), raw={"@": "1e400"}),
     ["frames.fps: expected a number within the range of a double", "1e400"]),
    ("step_beyond_uint64", job_text(frames=dict(FRAMES, step="@"), raw={"@": "99999999999999999999999"}),
     ["frames.step: expected an integer"]),
    ("start_uint64_max", job_text(frames=dict(FRAMES, start="@"), raw={"@": "18446744073709551615"}),
     ["frames.start: expected an integer", "18446744073709551615"]),
    ("seed_beyond_int64", job_text(seed="@", raw={"@": "9223372036854775808"}), ["seed: expected an integer"]),
    ("duplicate_key", job_text(seed="@", raw={"@": "1, \"seed\": 2"}), ["seed: duplicate key"]),
    ("duplicate_nested_key", job_text(frames=dict(FRAMES, end="@"), raw={"@": '2, "end": 3'}),
     ["frames.end: duplicate key"]),
    ("deep_nesting", job_text(params="@", raw={"@": "[" * 100_000 + "]" * 100_000}),
     ["params", "levels of nested objects and arrays"]),
    ("many_unknown_keys", job_text(params={f"k{i}": i for i in range(200_000)}), ["params.k", "unknown key"]),
    ("long_unknown_key", job_text(**{"x" * 100_000: 1}), ["unknown key"]),
    ("invalid_utf8", None, ["invalid JSON"]),
    ("colorspace_huge", job_text(output={"colorspace": "c" * 100_000}),
     ["output.colorspace: expected a string of at most 256 characters"]),
]


@pytest.mark.parametrize("case,text,expected", BAD_JOB_TEXTS, ids=[c[0] for c in BAD_JOB_TEXTS])
def test_bad_job_is_refused_quickly(tmp_path, case, text, expected):
    job = tmp_path / "job.json"
    if text is None:
        job.write_bytes(b'{"name": "\xff\xfe", "effect": "ocean", "frames": {"start": 1, "end": 2}}')
    else:
        job.write_text(text)
    expect_bad(tmp_path, ["render", job], expected)
    r = run(["validate", job], cwd=tmp_path)
    assert r.returncode == 2 and expected[0] in r.stderr


def test_a_name_that_fits_renders_every_file(tmp_path):
    """The file-name bound is not too strict: the longest name it allows renders."""
    job = json.loads(OCEAN.read_text())
    r = run(["validate", OCEAN])
    assert r.returncode == 0
    probe = tmp_path / "probe.json"
    probe.write_text(job_text(name="n" * 180))
    msg = run(["validate", probe]).stderr
    allowed = int(msg.split("expected at most ")[1].split(" ")[0])
    job["name"] = "n" * allowed
    job["frames"] = {"start": 1001, "end": 1001, "fps": 24}
    job["output"] = {"resolution": 16, "render_resolution": [16, 16]}
    job["params"] = dict(job.get("params", {}), grid=64)
    path = tmp_path / "job.json"
    path.write_text(json.dumps(job))
    out = tmp_path / "out"
    r = run(["render", path, "--out", out, "-q"], timeout=300)
    assert r.returncode == 0, r.stderr
    assert (out / "render" / f"{'n' * allowed}.1001.exr").exists()
    too_long = tmp_path / "too_long.json"
    job["name"] = "n" * (allowed + 1)
    too_long.write_text(json.dumps(job))
    assert run(["validate", too_long]).returncode == 2


def test_job_file_over_16_mib(tmp_path):
    job = tmp_path / "job.json"
    job.write_text(job_text(params={"pad": "x" * (17 << 20)}))
    expect_bad(tmp_path, ["render", job], ["job.json: cannot read the job file", "16 MiB"])


def test_job_is_a_folder(tmp_path):
    folder = tmp_path / "folder.json"
    folder.mkdir()
    expect_bad(tmp_path, ["render", folder], ["folder.json", "expected a regular file, found a folder"])


def test_job_is_dev_zero(tmp_path):
    expect_bad(tmp_path, ["render", "/dev/zero"], ["/dev/zero", "found a character device"])
    assert run(["validate", "/dev/zero"]).returncode == 2


def test_job_is_a_fifo_nobody_writes(tmp_path):
    fifo = tmp_path / "job.fifo"
    os.mkfifo(fifo)
    expect_bad(tmp_path, ["render", fifo], ["job.fifo", "found a FIFO"])
    assert run(["validate", fifo]).returncode == 2


def test_job_is_a_fifo_somebody_writes(tmp_path):
    """Even with a writer on the other end, a FIFO is refused (it could be endless)."""
    fifo = tmp_path / "job.fifo"
    os.mkfifo(fifo)

    def writer():
        try:
            fd = os.open(fifo, os.O_WRONLY)
            os.write(fd, OCEAN.read_bytes())
            os.close(fd)
        except OSError:
            pass

    t = threading.Thread(target=writer, daemon=True)
    t.start()
    expect_bad(tmp_path, ["validate", fifo], ["found a FIFO"])
    # let the writer go
    try:
        fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
        os.close(fd)
    except OSError:
        pass


# Arguments: (id, arguments, words the message must contain). Each names the bad argument.
BAD_ARGS = [
    ("unknown_command", ["frobnicate"], ["unknown command 'frobnicate'", "expected render, validate, effects",
                                         "farm", "shipb"]),
    ("unknown_command_near_farm", ["farmm"], ["unknown command 'farmm'", "did you mean 'farm'"]),
    ("unknown_command_typo", ["rendr", OCEAN], ["unknown command 'rendr'", "did you mean 'render'"]),
    ("unknown_option", ["render", OCEAN, "--fast"], ["--fast"]),
    ("unknown_top_option", ["--fast"], ["unknown option '--fast'"]),
    ("threads_not_a_number", ["render", OCEAN, "--threads", "abc"], ["--threads", "abc"]),
    ("threads_overflow", ["render", OCEAN, "--threads", "99999999999999999999"], ["--threads"]),
    ("frames_overflow", ["render", OCEAN, "--frames", "1-99999999999999"], ["--frames", "out of range"]),
    ("frames_select_nothing", ["render", OCEAN, "--frames", "7-7y2"], ["--frames 7-7y2", "selects at least one frame"]),
    # found by the framespec fuzz target: an empty complement over a huge span walked the span
    ("frames_empty_complement_huge_span", ["render", OCEAN, "--frames=-1073741824--2147483648y-1"],
     ["--frames -1073741824--2147483648y-1", "selects at least one frame"]),
    ("frames_too_many", ["render", OCEAN, "--frames=-2000000000-2000000000"], ["--frames"]),
    ("set_fps_1e400", ["render", OCEAN, "--set", "frames.fps=1e400"],
     ["--set frames.fps: expected a number within the range of a double", "1e400"]),
    ("set_int_overflow", ["render", OCEAN, "--set", "frames.start=99999999999999999999999"],
     ["frames.start: expected an integer"]),
    ("set_duplicate_key", ["render", OCEAN, "--set", 'output={"padding": 4, "padding": 5}'],
     ["--set output.padding: duplicate key"]),
    ("set_huge_index", ["render", OCEAN, "--set", "params.camera.position.99999999999999999999=5"],
     ["--set params.camera.position.99999999999999999999=5", "expected an index"]),
    ("set_deep_key", ["render", OCEAN, "--set", ".".join(["a"] * 10_000) + "=1"], ["--set", "segments"]),
    ("set_long_name", ["render", OCEAN, "--set", "name=" + "a" * 100_000],
     ["name: expected a string of at most 200 characters"]),
    ("out_is_a_file", ["render", OCEAN, "--out", "file.txt"], ["--out file.txt: expected a folder, found a file"]),
    ("out_below_a_file", ["render", OCEAN, "--out", "file.txt/sub"], ["--out file.txt/sub: expected a folder",
                                                                      "(file.txt)"]),
    ("out_name_too_long", ["render", OCEAN, "--out", "d" * 300], ["--out: expected folder names of at most 255 bytes",
                                                               "found one of 300"]),
    ("effects_path_name", ["effects", "../plugins/ocean"], ["effects ../plugins/ocean: expected an effect name"]),
    ("ocio_folder", ["render", OCEAN, "--ocio-config", "."], ["colour config", "found a folder"]),
    ("ocio_dev_zero", ["render", OCEAN, "--ocio-config", "/dev/zero"], ["colour config", "/dev/zero",
                                                                        "character device"]),
    ("ocio_missing", ["render", OCEAN, "--ocio-config", "missing.ocio"], ["colour config", "missing.ocio"]),
]


@pytest.mark.parametrize("case,args,expected", BAD_ARGS, ids=[c[0] for c in BAD_ARGS])
def test_bad_argument_names_itself(tmp_path, case, args, expected):
    (tmp_path / "file.txt").write_text("not a folder\n")
    r = expect_bad(tmp_path, args, expected)
    if case == "out_is_a_file" or case == "out_below_a_file":
        assert (tmp_path / "file.txt").read_text() == "not a folder\n"
    assert not [p for p in tmp_path.rglob("*") if p.name not in ("file.txt",)], "nothing written"


def test_ocio_fifo_is_refused_without_hanging(tmp_path):
    fifo = tmp_path / "config.ocio"
    os.mkfifo(fifo)
    expect_bad(tmp_path, ["render", OCEAN, "--ocio-config", fifo], ["colour config", "found a FIFO"])
    r = run(["validate", OCEAN], env=clean_env(OCIO=str(fifo)))
    assert r.returncode == 2 and "found a FIFO" in r.stderr


def broken_plugin_dir(tmp_path):
    """A plugin folder with modules that cannot load: garbage, empty, a folder named .so, a
    dangling link, and the test fixtures without an entry point or of another version."""
    d = tmp_path / "plugins"
    d.mkdir()
    (d / "garbage.so").write_bytes(os.urandom(4096))
    (d / "empty.so").write_bytes(b"")
    (d / "folder.so").mkdir()
    (d / "dangling.so").symlink_to(d / "nowhere.so")
    for name in ("noentry", "wrongversion"):
        shutil.copy(BROKEN_PLUGINS / f"{name}.so", d / f"{name}.so")
    return d


def test_broken_modules_on_the_plugin_path_do_not_stop_other_effects(tmp_path):
    d = broken_plugin_dir(tmp_path)
    env = clean_env(CELWATER_PLUGIN_PATH=str(d))
    listing = run(["effects"], env=env)
    assert listing.returncode == 0, listing.stderr
    assert "ocean" in listing.stdout
    for name in ("garbage", "empty", "folder", "noentry", "wrongversion"):
        assert f"effect module '{name}' skipped" in listing.stderr, listing.stderr
    assert "Segmentation" not in listing.stderr
    assert run(["effects", "ocean"], env=env).returncode == 0
    assert run(["validate", OCEAN], env=env).returncode == 0
    job = tmp_path / "job.json"
    job.write_text(json.dumps({"name": "small", "effect": "ocean", "frames": {"start": 1, "end": 1},
                               "output": {"resolution": 16, "render_resolution": [16, 16], "write": ["vdb"]},
                               "params": {"grid": 64}}))
    r = run(["render", job, "--out", tmp_path / "out", "-q"], env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    # asking for a broken one by name is bad input that names it
    g = run(["effects", "garbage"], env=env)
    assert g.returncode == 2 and "garbage.so" in g.stderr


def compile_module(tmp_path, name, body):
    """A shared module built from C source now (skips without a C compiler)."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if not cc:
        pytest.skip("no C compiler to build a crashing module")
    src = tmp_path / f"{name}.c"
    src.write_text(body)
    d = tmp_path / "plugins"
    d.mkdir(exist_ok=True)
    subprocess.run([cc, "-shared", "-fPIC", "-o", d / f"{name}.so", src], check=True, timeout=120)
    return d


def test_modules_that_crash_or_hang_while_loading_only_warn(tmp_path):
    """A module whose initialiser crashes or never returns is probed in a child process."""
    compile_module(tmp_path, "crashes", "__attribute__((constructor)) static void boom(void) "
                                        "{ *(volatile int*)0 = 1; }\n")
    d = compile_module(tmp_path, "hangs", "#include <unistd.h>\n__attribute__((constructor)) "
                                          "static void wait_forever(void) { for (;;) pause(); }\n")
    env = clean_env(CELWATER_PLUGIN_PATH=str(d))
    listing = run(["effects"], env=env, timeout=60)
    assert listing.returncode == 0, listing.stderr
    assert "ocean" in listing.stdout
    assert "effect module 'crashes' skipped" in listing.stderr and "crashed while loading" in listing.stderr
    assert "effect module 'hangs' skipped" in listing.stderr and "did not finish loading" in listing.stderr
    assert run(["validate", OCEAN], env=env).returncode == 0
    job = tmp_path / "job.json"
    job.write_text(json.dumps({"name": "c", "effect": "crashes", "frames": {"start": 1, "end": 1}}))
    out = tmp_path / "out"
    r = run(["render", job, "--out", out], env=env)
    assert r.returncode == 2 and "crashes.so: crashed while loading" in r.stderr, r.stderr
    assert not out.exists()


LONGSHORE = EXAMPLES / "longshore.json"


def _text_file(path):
    path.write_text("not a PNG")
    return path


def _oiio_image(path, size, pattern="constant:color=0.5,0.5,0.5"):
    subprocess.run(["oiiotool", "--pattern", pattern, size, "3", "-d", "uint8", "-o", str(path)],
                   check=True, capture_output=True)
    return path


# An image the params name (params.beach.texture) that cannot be used: (id, set-up returning
# the --set overrides, words the message must contain).
BAD_IMAGES = [
    ("missing", lambda d: ["params.beach.texture=" + str(d / "nope.png")],
     ["params.beach.texture", "nope.png", "expected an image file, found nothing there"]),
    ("folder", lambda d: ["params.beach.texture=" + str(d)],
     ["params.beach.texture", "found a folder or a special file"]),
    ("not_an_image", lambda d: ["params.beach.texture=" + str(_text_file(d / "notes.png"))],
     ["params.beach.texture", "expected an image OpenImageIO reads"]),
    ("too_wide", lambda d: ["params.beach.texture=" + str(_oiio_image(d / "wide.png", "20000x1"))],
     ["params.beach.texture", "at most 16384×16384 pixels", "found 20000×1"]),
    ("unknown_colorspace", lambda d: ["params.beach.texture=" + str(_oiio_image(d / "t.png", "4x4")),
                                      "params.beach.texture_colorspace=Kodachrome"],
     ["params.beach.texture: colour space", "no colour space 'Kodachrome'"]),
]


@pytest.mark.parametrize("case,make,expected", BAD_IMAGES, ids=[c[0] for c in BAD_IMAGES])
@pytest.mark.parametrize("command", ["validate", "render"])
def test_an_image_the_params_name_must_be_readable(tmp_path, case, make, expected, command):
    images = tmp_path / "images"
    images.mkdir()
    sets = [a for s in make(images) for a in ("--set", s)]
    expect_bad(tmp_path, [command, LONGSHORE, *sets], expected)


@pytest.mark.parametrize("command", ["validate", "render"])
def test_a_shore_bending_tighter_than_its_reach_is_refused(tmp_path, command):
    """A headland of radius ≈ 13 m with the example's beach reaching 15 m up its inside (limit +
    beach.width): the normals would cross. A gentle bay of the same reach is fine."""
    headland = "params.shore=[[0,-30],[20,-20],[30,0],[20,20],[0,30]]"
    expect_bad(tmp_path, [command, LONGSHORE, "--set", headland],
               ["params.shore: expected a radius of curvature above 15.00 m towards the beach",
                "found 13."])
    bay = run(["validate", LONGSHORE, "--set", "params.shore=[[-40,0],[-10,-20],[10,-20],[40,0]]"])
    assert bay.returncode == 0, bay.stderr
