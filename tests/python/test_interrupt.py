"""Ctrl-C during celwater.render stops it as SIGINT stops the command: the frames in flight
finish, no file is left half written, KeyboardInterrupt is raised, and resume=True finishes with
the bytes of a clean run. SIGINT is sent from another thread, both ways Python has
(signal.pthread_kill to the main thread, os.kill to the process), in a child Python whose main
thread is the one rendering. A plugin that throws surfaces as RenderError, never a crash."""
import json
import os
import sys

import pytest

import celwater
from conftest import BROKEN_PLUGINS, all_files, render, run_python
from python_helpers import small_ocean

INTERRUPT = r"""
import os, signal, sys, threading, time
import celwater
job = celwater.Job.load(sys.argv[1])
how = sys.argv[3]
seen = []
def send():
    if how == "pthread_kill":
        signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
    else:
        os.kill(os.getpid(), signal.SIGINT)
def progress(frame, done, total):
    seen.append(frame)
    if done == 2:
        threading.Thread(target=send).start()
try:
    celwater.render(job, sys.argv[2], threads=1, usd_mode=sys.argv[4], progress=progress)
    emit({"interrupted": False, "seen": seen})
except KeyboardInterrupt:
    emit({"interrupted": True, "seen": seen})
"""


@pytest.mark.parametrize("how,mode", [("pthread_kill", "single"), ("kill", "clips")])
def test_keyboard_interrupt_leaves_whole_files_and_resume_finishes(tmp_path, how, mode):
    path = small_ocean(tmp_path, frames=12)
    clean = all_files(render(path, tmp_path / "clean", "--usd-mode", mode))
    out = tmp_path / "out"
    answer = run_python(sys.executable, INTERRUPT, path, out, how, mode)
    assert answer["interrupted"], answer
    assert 2 <= len(answer["seen"]) < 12, answer
    files = all_files(out)
    assert not [k for k in files if ".tmp-" in k], "no temporary left"
    # Every file there is whole: the clean run's bytes. The frames' records and manifest.json
    # (the checkpoint one process keeps of the frames done so far) are the run's own, whole too.
    own = [k for k in files if k.startswith(".frames/") or k == "manifest.json"]
    assert [k for k in files if k not in own and files[k] != clean.get(k)] == []
    for k in own:
        json.loads(files[k])
    assert not (out / "ocean.usda").exists(), "the stage waits for every frame"
    summary = celwater.render(celwater.Job.load(path), out, usd_mode=mode, resume=True)
    assert summary.status == "complete" and summary.skipped >= 2 and summary.rendered + summary.skipped == 12
    assert all_files(out) == clean


def broken_job(tmp_path, effect):
    doc = json.loads(small_ocean(tmp_path).read_text())
    doc.update(effect=effect, params={})
    path = tmp_path / f"{effect}.json"
    path.write_text(json.dumps(doc))
    return celwater.Job.load(path)


def test_a_plugin_that_throws_is_a_python_exception(tmp_path, monkeypatch):
    monkeypatch.setenv("CELWATER_PLUGIN_PATH", str(BROKEN_PLUGINS))
    job = broken_job(tmp_path, "throwsatframe")
    with pytest.raises(celwater.RenderError) as e:
        celwater.render(job, tmp_path / "out")
    assert e.value.frame == 1001 and e.value.cause == "cannot evaluate (test fixture)"
    assert "effect 'throwsatframe' failed at frame 1001" in str(e.value)
    assert isinstance(e.value.__cause__, RuntimeError) and e.value.frames_kept == 0
    with pytest.raises(celwater.RenderError) as e:
        celwater.evaluate(job, 1002)
    assert e.value.frame == 1002 and e.value.cause == "cannot evaluate (test fixture)"
    with pytest.raises(celwater.JobError, match="could not start: refusing to start"):
        celwater.render(broken_job(tmp_path, "throwsatstart"), tmp_path / "start")
    assert not (tmp_path / "start").exists()
    for effect, why in (("wrongversion", "interface version"), ("noentry", "entry point")):
        with pytest.raises(celwater.JobError, match=why):
            broken_job(tmp_path, effect).validate()
    # The session goes on: a good job renders after them.
    monkeypatch.delenv("CELWATER_PLUGIN_PATH")
    assert celwater.render(celwater.Job.load(small_ocean(tmp_path, frames=1)), tmp_path / "good").rendered == 1
