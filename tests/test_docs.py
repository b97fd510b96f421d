"""The README's job reference is generated from schemas/ and must be current; every schema
property is documented (description and, where optional, a default)."""
import json
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from gen_reference import load_schema  # noqa: E402  (schemas as the build composes them)


def test_readme_reference_is_generated_from_schemas():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "gen_reference.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def walk(schema, path, required=()):
    for key, s in schema.get("properties", {}).items():
        yield f"{path}.{key}", s, key in required
        if s.get("type") == "object":
            yield from walk(s, f"{path}.{key}", s.get("required", ()))


def test_every_schema_property_has_description_and_default():
    missing = []
    for file in [ROOT / "schemas" / "job.schema.json", *sorted((ROOT / "schemas" / "effects").glob("*.json"))]:
        schema = load_schema(file)
        for path, s, required in walk(schema, file.name, schema.get("required", ())):
            if not s.get("description"):
                missing.append(f"{path}: description")
            if not required and "default" not in s and s.get("type") != "object":
                missing.append(f"{path}: default")
    assert missing == []


def test_every_effect_doc_block_lists_every_parameter():
    """The entry file's opening comment is the manual: every top-level parameter has a row."""
    missing = []
    for file in sorted((ROOT / "schemas" / "effects").glob("*.schema.json")):
        effect = file.name.split(".")[0]
        entry = ROOT / "plugins" / effect / f"{effect}.cpp"
        doc = entry.read_text().split("*/", 1)[0]
        for key in load_schema(file).get("properties", {}):
            if key not in doc:
                missing.append(f"{effect}: {key}")
    assert missing == []
