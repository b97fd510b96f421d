"""What the Python package's tests share. They test celwater as `pip install .` installed it
(scripts/test.sh does) into the project's .venv, against the command in the build folder."""
import importlib.util
import json
import pathlib

from conftest import EXAMPLES

if importlib.util.find_spec("celwater") is None:
    raise ImportError("the celwater package is not installed in this Python: run scripts/test.sh, "
                            "or .venv/bin/pip install --no-build-isolation . (README, Python)")


def small_ocean(tmp_path, frames=4, name="small.json", **output):
    """examples/ocean.json at grid 64 with small maps and shot, `frames` frames from 1001."""
    job = json.loads((EXAMPLES / "ocean.json").read_text())
    job["frames"] = {"start": 1001, "end": 1000 + frames, "fps": 24}
    job["output"] = dict({"resolution": 64, "render_resolution": [160, 90]}, **output)
    job["params"]["grid"] = 64
    path = tmp_path / name
    path.write_text(json.dumps(job))
    return path


def package_command():
    """The command inside the installed package (celwater/bin/celwater)."""
    import celwater
    return pathlib.Path(celwater.__file__).parent / "bin" / "celwater"


def cli_lines(stderr):
    """The command's error lines without their "celwater: error: " prefix."""
    return [line[len("celwater: error: "):] for line in stderr.splitlines() if line.startswith("celwater: error: ")]
