"""What the Python package's tests share. They test celwater as `pip install .` installed it
(scripts/test.sh does) into the project's .venv, against the command in the build folder."""
import importlib.util
import pathlib

from conftest import small_job

if importlib.util.find_spec("celwater") is None:
    raise ImportError("the celwater package is not installed in this Python: run scripts/test.sh, "
                      "or bash scripts/build-python.sh (README, Python)")


def small_ocean(tmp_path, frames=4, name="small.json", **output):
    """conftest.small_job with 4 frames by default."""
    return small_job(tmp_path, frames=frames, name=name, **output)


def package_command():
    """The command inside the installed package (celwater/bin/celwater)."""
    import celwater
    return pathlib.Path(celwater.__file__).parent / "bin" / "celwater"


def cli_lines(stderr):
    """The command's error lines without their "celwater: error: " prefix."""
    return [line[len("celwater: error: "):] for line in stderr.splitlines() if line.startswith("celwater: error: ")]
