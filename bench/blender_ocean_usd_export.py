"""Blender peer of the whole ocean export: an Ocean modifier generating the geometry (resolution
32: a 1024 x 1024 grid, like `--set params.grid=1024`), its time keyed over the frames, exported as
animated USD with Blender's own exporter (`wm.usd_export`, animation on: points per frame).

Needs a Blender built with USD (4.x; Debian's 3.4 is not): PyPI's `bpy` 4.4 module runs it
directly,
    .venv/bin/python bench/blender_ocean_usd_export.py --resolution 32 --out /tmp/peer
or inside Blender:
    blender -b --factory-startup -noaudio --python-exit-code 1 \
        -P bench/blender_ocean_usd_export.py -- --resolution 32 --out /tmp/peer
Times the export call (geometry generation for every frame happens inside it, as the depsgraph
evaluates the modifier at each frame) and prints one line `CELWATER_BENCH_JSON {...}`.
"""
import argparse
import json
import os
import sys
import time

import bpy


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    p = argparse.ArgumentParser(prog="blender_ocean_usd_export.py")
    p.add_argument("--resolution", type=int, default=32, help="Ocean modifier resolution")
    p.add_argument("--spatial-size", type=float, default=200.0, help="patch size, m")
    p.add_argument("--wind", type=float, default=12.0, help="wind speed, m/s")
    p.add_argument("--choppiness", type=float, default=1.3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--start", type=int, default=1001)
    p.add_argument("--end", type=int, default=1024)
    p.add_argument("--out", required=True, help="folder for ocean.usdc (created)")
    return p.parse_args(argv)


def make_scene(args):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = args.start, args.end
    bpy.ops.mesh.primitive_plane_add(size=2.0)
    plane = bpy.context.active_object
    mod = plane.modifiers.new("Ocean", 'OCEAN')
    mod.geometry_mode = 'GENERATE'
    mod.resolution = args.resolution
    mod.viewport_resolution = args.resolution  # the export evaluates the viewport settings
    mod.spatial_size = int(round(args.spatial_size))
    mod.wind_velocity = args.wind
    mod.choppiness = args.choppiness
    mod.random_seed = args.seed
    # Time keyed: time = frame / fps seconds, linear.
    fps = scene.render.fps / scene.render.fps_base
    for f in (args.start, args.end):
        mod.time = f / fps
        mod.keyframe_insert("time", frame=f)
    for fc in plane.animation_data.action.fcurves:
        for k in fc.keyframe_points:
            k.interpolation = 'LINEAR'
    return plane


def main():
    args = parse_args()
    os.makedirs(args.out, exist_ok=True)
    plane = make_scene(args)
    path = os.path.join(os.path.abspath(args.out), "ocean.usdc")
    start = time.perf_counter()
    result = bpy.ops.wm.usd_export(filepath=path, export_animation=True, export_materials=False,
                                   selected_objects_only=False)
    seconds = time.perf_counter() - start
    if 'FINISHED' not in result:
        raise RuntimeError(f"usd_export returned {result}")
    frames = args.end - args.start + 1
    depsgraph = bpy.context.evaluated_depsgraph_get()
    vertices = len(plane.evaluated_get(depsgraph).data.vertices)
    print("CELWATER_BENCH_JSON " + json.dumps({
        "peer": "blender_ocean_usd_export",
        "blender": bpy.app.version_string,
        "resolution": args.resolution,
        "vertices": vertices,
        "frames": frames,
        "export_seconds": seconds,
        "ms_per_frame": 1000.0 * seconds / frames,
        "bytes": os.path.getsize(path),
    }))


if __name__ == "__main__":
    main()
