#!/usr/bin/env python3
"""Generates the job file reference from schemas/: the README's section between the markers
<!-- reference:begin --> and <!-- reference:end -->. Run it after changing a schema:
    python3 scripts/gen_reference.py          # rewrite README.md
    python3 scripts/gen_reference.py --check  # exit 1 if README.md is out of date (the tests do this)
"""
import json
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- reference:begin -->", "<!-- reference:end -->"


def compose(schema):
    """Merges "x-include-properties" files into their object schemas, at any depth, as the build
    does (cmake/CelwaterEmbed.cmake): included properties come after the schema's own."""
    if not isinstance(schema, dict):
        return schema
    inc = schema.pop("x-include-properties", None)
    props = schema.get("properties", {})
    for name in [inc] if isinstance(inc, str) else (inc or []):
        shared = json.loads((ROOT / "schemas" / name).read_text())["properties"]
        props = {**props, **{k: v for k, v in shared.items() if k not in props}}
    if props or inc is not None:
        schema["properties"] = {k: compose(v) for k, v in props.items()}
    return schema


def load_schema(path):
    return compose(json.loads(pathlib.Path(path).read_text()))


def type_of(s):
    if "enum" in s:
        return " \\| ".join(f"`{v}`" for v in s["enum"])
    t = s.get("type", "any")
    if t == "array" and isinstance(s.get("items"), dict):
        inner = s["items"]
        n = s.get("minItems") if s.get("minItems") == s.get("maxItems") else ""
        return f"{type_of(inner)}[{n}]"
    return t


def range_of(s):
    b = s["items"] if isinstance(s.get("items"), dict) and s.get("type") == "array" else s
    lo = str(b["minimum"]) if "minimum" in b else (f"> {b['exclusiveMinimum']}" if "exclusiveMinimum" in b else "")
    hi = str(b["maximum"]) if "maximum" in b else (f"< {b['exclusiveMaximum']}" if "exclusiveMaximum" in b else "")
    if lo and hi and not lo.startswith(">") and not hi.startswith("<"):
        return f"{lo} … {hi}"
    return " ".join(x for x in (lo and (lo if lo.startswith(">") else f"≥ {lo}"),
                                 hi and (hi if hi.startswith("<") else f"≤ {hi}")) if x)


def rows(schema, prefix, required=()):
    for key, s in schema.get("properties", {}).items():
        name = f"{prefix}{key}"
        if s.get("type") == "object" and "properties" in s:
            yield from rows(s, name + ".", s.get("required", ()))
            continue
        default = "required" if key in required else (f"`{json.dumps(s['default'])}`" if "default" in s else "")
        desc = s.get("description", "").replace("|", "\\|")
        yield f"| `{name}` | {type_of(s)} | {s.get('x-units', '')} | {default} | {range_of(s)} | {desc} |"


def table(schema, prefix, required=()):
    head = ["| key | type | units | default | range | description |", "|---|---|---|---|---|---|"]
    return "\n".join(head + list(rows(schema, prefix, required)))


def reference():
    job = load_schema(ROOT / "schemas" / "job.schema.json")
    parts = ["### The job file", "", job.get("description", ""), "", table(job, "", job.get("required", ())), ""]
    for path in sorted((ROOT / "schemas" / "effects").glob("*.schema.json")):
        effect = path.name.split(".")[0]
        s = load_schema(path)
        parts += [f"### `params` of the `{effect}` effect", "", s.get("description", ""), "",
                  table(s, "params."), ""]
    return "\n".join(parts).rstrip() + "\n"


def main():
    readme = ROOT / "README.md"
    text = readme.read_text()
    start, end = text.index(BEGIN) + len(BEGIN), text.index(END)
    new = text[:start] + "\n" + reference() + text[end:]
    if "--check" in sys.argv:
        if new != text:
            print("README.md's job reference is out of date: run python3 scripts/gen_reference.py", file=sys.stderr)
            return 1
        return 0
    readme.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
