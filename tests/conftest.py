"""Shared fixtures: the built celwater binary, and renders of the example jobs made once per session."""
import json
import os
import pathlib
import subprocess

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


@pytest.fixture(scope="session")
def ocean_single(tmp_path_factory):
    return render(EXAMPLES / "ocean.json", tmp_path_factory.mktemp("ocean_single"), "--usd-mode", "single")


@pytest.fixture(scope="session")
def ocean_clips(tmp_path_factory):
    return render(EXAMPLES / "ocean.json", tmp_path_factory.mktemp("ocean_clips"), "--usd-mode", "clips")
