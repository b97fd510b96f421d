"""The farm template (examples/farm, Open Job Description) run locally by openjd-cli: chunks of
frames as separate tasks into one folder, then the stage; the same bytes as one process."""
import json
import pathlib
import shutil
import subprocess
import sys

import pytest

from conftest import CELWATER, EXAMPLES, all_files, render

TEMPLATE = EXAMPLES / "farm" / "celwater-job.template.yaml"
OPENJD = pathlib.Path(sys.executable).parent / "openjd"


def test_template_passes_openjd_checks():
    r = subprocess.run([str(OPENJD), "check", str(TEMPLATE)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_farm_run_gives_the_bytes_of_one_process(tmp_path):
    job = json.loads((EXAMPLES / "ocean.json").read_text())
    job["frames"] = {"start": 1001, "end": 1005, "fps": 24}
    job["output"] = {"resolution": 64, "render_resolution": [160, 90]}
    job["params"]["grid"] = 64
    path = tmp_path / "job.json"
    path.write_text(json.dumps(job))
    reference = all_files(render(path, tmp_path / "one", "--usd-mode", "clips"))

    out = tmp_path / "farm"
    r = subprocess.run([str(OPENJD), "run", str(TEMPLATE), "--step", "Stage", "--run-dependencies",
                        "-p", f"Celwater={CELWATER}", "-p", f"JobFile={path}", "-p", f"OutDir={out}",
                        "-p", "FrameStart=1001", "-p", "FrameEnd=1005", "-p", "ChunkSize=2"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert "Chunks run: 3" in r.stdout or "1001-1002" in r.stdout
    farm = all_files(out)
    assert farm.keys() == reference.keys()
    assert [k for k in reference if farm[k] != reference[k]] == []
