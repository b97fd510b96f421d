#!/usr/bin/env python3
"""Packs dcc/blender as a Blender 4.2+ extension: OUT/celwater-<version>.zip (OUT: the argument,
else $BUILD_DIR, else build/), laid out as `blender --command extension build` lays it out (the
manifest, __init__.py and the helper at the zip's root), which PyPI's bpy cannot run. The same
files give the same bytes (sorted entries, fixed dates and modes). Install it in Blender with
Edit > Preferences > Get Extensions > Install from Disk…, or drop it onto Blender's window."""
import os
import pathlib
import sys
import tomllib
import zipfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
SOURCE = ROOT / "dcc" / "blender"
FILES = ("blender_manifest.toml", "__init__.py", "celwater_blender.py")


def build(out_dir):
    manifest = tomllib.loads((SOURCE / "blender_manifest.toml").read_text(encoding="utf-8"))
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{manifest['id']}-{manifest['version']}.zip"
    temp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    with zipfile.ZipFile(temp, "w", zipfile.ZIP_DEFLATED) as z:
        for name in sorted(FILES):
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = 0o644 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, (SOURCE / name).read_bytes())
    temp.replace(target)  # whole or not at all
    return target


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("BUILD_DIR", str(ROOT / "build"))
    print(build(out))
