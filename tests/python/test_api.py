"""celwater's Python API against the command: the same library underneath, so the same values,
the same problems, the same template and the same effects. Small jobs (grid 64, 64² maps)."""
import json
import pathlib
import pydoc
import subprocess

import pytest
import yaml

import celwater
from conftest import CELWATER, EXAMPLES, clean_env, run
from python_helpers import cli_lines, package_command, small_ocean


def test_version_and_the_package_command():
    r = run(["--version"])
    assert r.stdout.strip() == f"celwater {celwater.__version__}"
    assert package_command().is_file()
    assert celwater.__version__ == celwater.version()


def test_help_shows_the_whole_api():
    text = pydoc.render_doc(celwater, renderer=pydoc.plaintext)
    for name in ("Job", "render", "evaluate", "farm", "effects", "JobError", "RenderError", "RenderSummary",
                 "Frame", "Mesh", "Layer", "HeightField"):
        assert name in text, name
    for f in (celwater.render, celwater.evaluate, celwater.farm, celwater.effects, celwater.Job.load,
              celwater.Job.set, celwater.Job.get, celwater.Job.validate, celwater.Job.from_dict):
        assert f.__doc__ and len(f.__doc__) > 60, f
    stubs = (pathlib.Path(celwater.__file__).parent / "__init__.pyi").read_text()
    for name in celwater.__all__:
        assert name in stubs, name
    assert (pathlib.Path(celwater.__file__).parent / "py.typed").is_file()


def test_load_get_set_to_dict():
    job = celwater.Job.load(EXAMPLES / "ocean.json")
    assert job.file == str(EXAMPLES / "ocean.json") and job.base_dir == EXAMPLES
    given = json.loads((EXAMPLES / "ocean.json").read_text())
    assert job.to_dict() == given
    # Defaults from the job schema and from the effect's params schema.
    assert job.get("frames.step") == 1 and job.get("output.padding") == 4
    assert job.get("output.write") == ["usd", "textures", "vdb", "render", "preview"]
    assert job.get("params.amplitude") == 1 and job.get("params.camera.horizontal_aperture") == 36
    assert job.get("output.render_resolution.1") == 720
    with pytest.raises(KeyError):
        job.get("params.no_such_thing")
    job.set("params.grid", 128)
    job.set("output.compression", "zip")
    job.set("output.render_resolution", [960, 540])
    job.set("output.render_resolution.1", 720)
    d = job.to_dict()
    assert d["params"]["grid"] == 128 and d["output"]["compression"] == "zip"
    assert job.get("output.render_resolution") == [960, 720]
    assert job.overrides == ["params.grid=128", 'output.compression="zip"', "output.render_resolution=[960,540]",
                             "output.render_resolution.1=720"]
    # The document is what the command validates with the same --set (validate -v prints it).
    r = run(["validate", EXAMPLES / "ocean.json", "-v", *sum((["--set", o] for o in job.overrides), [])])
    assert r.returncode == 0, r.stderr
    shown = json.loads(r.stdout[r.stdout.index("{"):])
    assert all(job.get(k) == v for k, v in shown.items() if k != "params")
    assert shown["params"]["grid"] == job.get("params.grid") == 128
    job.validate()


def test_from_dict_and_save(tmp_path):
    doc = json.loads((EXAMPLES / "ocean.json").read_text())
    job = celwater.Job.from_dict(doc, base_dir=EXAMPLES)
    assert job.file is None and job.label == "<dict>"
    job.set("params.grid", 64)
    job.validate()
    with pytest.raises(ValueError, match="save"):
        celwater.farm(job, 4, tmp_path / "o")
    job.save(tmp_path / "saved.json")
    assert job.file == str(tmp_path / "saved.json") and job.overrides == []
    assert json.loads((tmp_path / "saved.json").read_text())["params"]["grid"] == 64
    with pytest.raises(TypeError, match="params.bad"):
        job.set("params.bad", object())
    with pytest.raises(TypeError):
        celwater.Job.from_dict({1: 2})


BAD = [
    ({"frames": {"start": 1001, "end": 1010, "step": 0}}, []),
    ({}, ["--set", "params.gird=12"]),
    ({"effect": "ocaen"}, []),
    ({"output": {"resolution": "big", "compression": "zipp"}}, []),
    ({"name": "a/b"}, []),
    ({"frames": {"start": 1010, "end": 1001}}, []),
    ({}, ["--set", "params.grid=5"]),
]


@pytest.mark.parametrize("change,sets", BAD)
def test_bad_jobs_raise_joberror_with_the_commands_problems(tmp_path, change, sets):
    doc = json.loads((EXAMPLES / "ocean.json").read_text())
    doc.update(change)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    # The package's command: the same installation, so the same folders in the messages.
    r = subprocess.run([str(package_command()), "validate", str(path), *sets], capture_output=True, text=True,
                       env=clean_env())
    assert r.returncode == 2
    expected = cli_lines(r.stderr)
    assert expected
    job = celwater.Job.load(path)
    with pytest.raises(celwater.JobError) as e:
        for i in range(0, len(sets), 2):
            key, value = sets[i + 1].split("=", 1)
            job.set(key, json.loads(value))
        job.validate()
    assert str(e.value).splitlines() == expected
    assert len(e.value.problems) == len(expected)
    for (where, wanted, found), line in zip(e.value.problems, expected):
        assert line.startswith(f"{path}: {where}: "), (where, line)
        if f"{where}: expected " in line:
            assert line.endswith(f"{where}: expected {wanted}, found {found}") or \
                f"{where}: expected {wanted}, found {found} (did you mean" in line
    # render, evaluate and farm refuse it the same way, writing nothing.
    for call in (lambda: celwater.render(job, tmp_path / "out"), lambda: celwater.evaluate(job, 1001),
                 lambda: celwater.farm(job, 4, tmp_path / "out")):
        with pytest.raises(celwater.JobError) as again:
            call()
        assert str(again.value) == str(e.value)
    assert not (tmp_path / "out").exists()


def test_unreadable_jobs(tmp_path):
    with pytest.raises(FileNotFoundError):
        celwater.Job.load(tmp_path / "missing.json")
    (tmp_path / "dup.json").write_text('{"name": "a", "name": "b"}')
    r = run(["validate", tmp_path / "dup.json"])
    with pytest.raises(celwater.JobError) as e:
        celwater.Job.load(tmp_path / "dup.json")
    assert str(e.value).splitlines() == cli_lines(r.stderr)
    assert e.value.problems[0][0] == "name"
    job = celwater.Job.load(EXAMPLES / "ocean.json")
    job.set("output.render_resolution", [960, 540])
    with pytest.raises(celwater.JobError, match="--set output.render_resolution.7=3: index 7 out of range"):
        job.set("output.render_resolution.7", 3)


def test_argument_problems_are_the_commands(tmp_path):
    job = celwater.Job.load(small_ocean(tmp_path))
    r = run(["render", small_ocean(tmp_path), "--out", tmp_path / "o", "--frames", "2001"])
    with pytest.raises(celwater.JobError) as e:
        celwater.render(job, tmp_path / "o", frames="2001")
    assert str(e.value).splitlines() == cli_lines(r.stderr)
    assert e.value.problems[0][0] == "--frames"
    (tmp_path / "file").write_text("x")
    with pytest.raises(OSError):
        celwater.render(job, tmp_path / "file" / "below")
    with pytest.raises(ValueError, match="usd_mode"):
        celwater.render(job, tmp_path / "o", usd_mode="multi")
    assert not (tmp_path / "o").exists()


def test_farm_is_the_commands_template(tmp_path):
    path = small_ocean(tmp_path, frames=10)
    for args, call in [
        ((), {}),
        (("--frames", "1001-1007", "--celwater", "/opt/celwater/bin/celwater"),
         {"frames": "1001-1007", "celwater": "/opt/celwater/bin/celwater"}),
    ]:
        job = celwater.Job.load(path)
        job.set("params.wind_speed", 9)
        r = run(["farm", path, "--chunk", "3", "--out", tmp_path / "o", "--set", "params.wind_speed=9", *args])
        assert r.returncode == 0, r.stderr
        template = celwater.farm(job, 3, tmp_path / "o", **call)
        assert template == yaml.safe_load(r.stdout.replace(str(CELWATER), str(package_command())))
        assert list(template) == ["specificationVersion", "extensions", "name", "parameterDefinitions", "steps"]
    assert template["parameterDefinitions"][0]["default"] == "/opt/celwater/bin/celwater"
    assert celwater.farm(celwater.Job.load(path), 3, "o")["parameterDefinitions"][0]["default"] == \
        str(package_command())
    with pytest.raises(celwater.JobError, match="--chunk"):
        celwater.farm(job, 0, tmp_path / "o")


def test_effects_are_the_commands():
    listed = celwater.effects()
    r = run(["effects"])
    assert [e["name"] for e in listed] == [line.split()[0] for line in r.stdout.splitlines()]
    for e in listed:
        assert e["version"] == celwater.__version__ and e["summary"] in r.stdout
        assert e["schema"]["type"] == "object" and pathlib.Path(e["file"]).is_file()
        table = run(["effects", e["name"]]).stdout.splitlines()[3:]
        assert [p["path"] for p in e["parameters"]] == [row.split()[0] for row in table]
        for p, row in zip(e["parameters"], table):
            assert p["required"] or json.dumps(p["default"]).replace(", ", ",") in row.replace(", ", ",")
            assert p["description"] in row and (not p["units"] or p["units"] in row)
    grid = next(p for p in next(e for e in listed if e["name"] == "ocean")["parameters"] if p["path"] == "params.grid")
    assert grid["default"] == 256 and grid["type"] == "64|128|256|512|1024|2048" and grid["schema"]["enum"]
