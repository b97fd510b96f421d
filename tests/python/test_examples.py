"""examples/python run as a user runs them, against the installed package."""
import re
import subprocess
import sys

import yaml
from PIL import Image

from conftest import EXAMPLES, clean_env

PYTHON_EXAMPLES = EXAMPLES / "python"
OPENJD = __import__("pathlib").Path(sys.executable).parent / "openjd"


def example(name, *args):
    r = subprocess.run([sys.executable, str(PYTHON_EXAMPLES / name), *map(str, args)], capture_output=True,
                       text=True, env=clean_env(), timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def test_submit_farm(tmp_path):
    template = tmp_path / "ocean.template.yaml"
    text = example("submit_farm.py", EXAMPLES / "ocean.json", tmp_path / "out", template, 6)
    assert "frames 1001-1024 in chunks of 6" in text
    t = yaml.safe_load(template.read_text())
    args = t["steps"][0]["script"]["actions"]["onRun"]["args"]
    assert args[args.index("--set") + 1] == "params.grid=512"
    r = subprocess.run([str(OPENJD), "check", str(template)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_render_and_inspect(tmp_path):
    text = example("render_and_inspect.py", EXAMPLES / "ocean.json", tmp_path / "out", "1001-1002")
    extents = re.findall(r"WaterSurface frame (\d+): x (\S+)\.\.(\S+) y (\S+)\.\.(\S+) z", text)
    assert [int(e[0]) for e in extents] == [1001, 1002], text
    for _, x0, x1, y0, y1 in extents:
        assert float(x0) < -90 and float(x1) > 90 and -5 < float(y0) < 0 < float(y1) < 5


def test_evaluate_to_numpy(tmp_path):
    png = tmp_path / "foam.png"
    text = example("evaluate_to_numpy.py", EXAMPLES / "wake.json", 1030, png)
    assert "foam covers" in text
    with Image.open(png) as im:
        assert im.mode == "L" and im.size == (512, 512)
        histogram = im.histogram()
        assert histogram[255] > 100 and histogram[0] > 512 * 512 // 2, "white foam on black water"
