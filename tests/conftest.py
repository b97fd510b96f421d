"""Shared fixtures: the built celwater binary, and renders of the example jobs made once per session."""
import json
import os
import pathlib
import subprocess
import tempfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
BUILD = (ROOT / os.environ.get("CELWATER_BUILD_DIR", "build")).resolve()
CELWATER = BUILD / "bin" / "celwater"
EXAMPLES = ROOT / "examples"
BROKEN_PLUGINS = BUILD / "tests" / "broken_plugins"


def clean_env(**extra):
    """The environment without anything that would change celwater's behaviour (OCIO, plugin path)."""
    env = {k: v for k, v in os.environ.items() if k not in ("OCIO", "CELWATER_PLUGIN_PATH")}
    env.update(extra)
    return env


def run(args, env=None, timeout=600, **kw):
    """Runs celwater with `args`; returns the CompletedProcess (text output)."""
    return subprocess.run([str(CELWATER), *map(str, args)], capture_output=True, text=True,
                          env=env or clean_env(), timeout=timeout, **kw)


# The child's half of run_python: emit(obj) hands obj to the parent through a file of its own.
_EMIT = ("import json as _celwater_json, os as _celwater_os\n"
         "def emit(obj):\n"
         "    with open(_celwater_os.environ['CELWATER_CHILD_RESULT'], 'w') as _f:\n"
         "        _celwater_json.dump(obj, _f)\n")


def run_python(python, script, *args, timeout=600):
    """Runs `script` in a child `python` (with `args` as sys.argv[1:]) and returns what the child
    passed to emit(obj), which it must call once. The answer travels through a file, never the
    child's stdout: libraries in the child (Blender writes through C stdio) share that stream and
    flush it in their own order, which depends on the environment (PYTHONUNBUFFERED, a terminal)."""
    with tempfile.TemporaryDirectory(prefix="celwater-child-") as tmp:
        answer = pathlib.Path(tmp) / "result.json"
        env = dict(os.environ, CELWATER_CHILD_RESULT=str(answer))
        result = subprocess.run([str(python), "-c", _EMIT + script, *map(str, args)],
                                capture_output=True, text=True, env=env, timeout=timeout)
        assert result.returncode == 0, f"child exited {result.returncode}:\n{result.stdout[-2000:]}\n{result.stderr[-4000:]}"
        assert answer.is_file(), f"the child never called emit():\n{result.stdout[-2000:]}\n{result.stderr[-4000:]}"
        return json.loads(answer.read_text())


def render(job, out, *args, env=None):
    result = run(["render", job, "--out", out, "-q", *args], env=env)
    assert result.returncode == 0, f"render failed ({result.returncode}):\n{result.stderr}"
    return out


def all_files(root):
    """{relative path: bytes} of every file below root."""
    root = pathlib.Path(root)
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def write_job(path, **changes):
    """A copy of examples/ocean.json with top-level keys replaced, written to path."""
    job = json.loads((EXAMPLES / "ocean.json").read_text())
    job.update(changes)
    path.write_text(json.dumps(job))
    return path


def small_job(tmp_path, frames=5, name="job.json", **output):
    """examples/ocean.json at grid 64 with 64² maps and a 160×90 shot (output keys replaced by
    `output`), frames 1001 on, written to tmp_path/name."""
    job = json.loads((EXAMPLES / "ocean.json").read_text())
    job["frames"] = {"start": 1001, "end": 1000 + frames, "fps": 24}
    job["output"] = dict({"resolution": 64, "render_resolution": [160, 90]}, **output)
    job["params"]["grid"] = 64
    path = tmp_path / name
    path.write_text(json.dumps(job))
    return path


@pytest.fixture(scope="session")
def ocean_single(tmp_path_factory):
    return render(EXAMPLES / "ocean.json", tmp_path_factory.mktemp("ocean_single"), "--usd-mode", "single")


@pytest.fixture(scope="session")
def ocean_clips(tmp_path_factory):
    return render(EXAMPLES / "ocean.json", tmp_path_factory.mktemp("ocean_clips"), "--usd-mode", "clips")
