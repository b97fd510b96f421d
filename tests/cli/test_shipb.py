"""`celwater shipb`: the waterline of a ship asset as the wake's shipb.points, read from the
asset with Sdf and checked against usd-core's own view of the hull."""
import json

import numpy as np
from pxr import Usd, UsdGeom

from conftest import EXAMPLES, run

SHIP = EXAMPLES / "assets" / "ship.usda"


def test_waterline_of_the_example_ship():
    r = run(["shipb", SHIP, "--points", "20"])
    assert r.returncode == 0, r.stderr
    points = np.array(json.loads(r.stdout)["shipb"]["points"])
    assert points.shape == (20, 2)
    x, z = points[:, 0], points[:, 1]
    area = 0.5 * np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z)
    assert area > 0, "counter-clockwise in (x, z)"
    stage = Usd.Stage.Open(str(SHIP))  # kept: its prims are valid only while it lives
    hull = UsdGeom.Mesh(stage.GetPrimAtPath("/Boat/Hull"))
    p = np.array(hull.GetPointsAttr().Get())
    assert x.max() <= p[:, 0].max() and x.min() >= p[:, 0].min()
    assert np.abs(z).max() <= np.abs(p[:, 2]).max()
    assert x.max() > 0.8 * p[:, 0].max(), "the bow is on the waterline"


def test_the_example_job_uses_the_sliced_waterline():
    r = run(["shipb", SHIP, "--points", "12"])
    job = json.loads((EXAMPLES / "wake.json").read_text())
    assert json.loads(r.stdout)["shipb"]["points"] == job["params"]["shipb"]["points"]


def test_bad_assets_are_bad_input(tmp_path):
    r = run(["shipb", tmp_path / "missing.usda"])
    assert r.returncode == 2 and "cannot open" in r.stderr
    r = run(["shipb", SHIP, "--height", "40"])
    assert r.returncode == 2 and "misses the hull" in r.stderr
    r = run(["shipb", SHIP, "--points", "2"])
    assert r.returncode == 2 and "--points" in r.stderr
