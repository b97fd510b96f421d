"""Blender peer of the ocean benchmark: bakes an Ocean modifier to EXR (displacement + foam).

Run inside Blender in background mode:

    blender -b --factory-startup -noaudio --python-exit-code 1 \
        -P bench/blender_ocean_bake.py -- --resolution 16 --out out/bake

The modifier's FFT grid is resolution² per side (resolution 16 bakes 256 x 256 maps, 32 bakes
1024 x 1024; run_bench.py checks the size of the baked EXRs). `bpy.ops.object.ocean_bake`
returns at once and bakes on a job thread, so the time is taken from just before the operator
until that thread has exited and every frame's files exist. Prints one line
`CELWATER_BENCH_JSON {...}` with the timing.
"""

import argparse
import json
import os
import sys
import time

import bpy


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="blender_ocean_bake.py")
    p.add_argument("--resolution", type=int, required=True,
                   help="Ocean modifier resolution (grid = resolution^2)")
    p.add_argument("--spatial-size", type=float, default=200.0, help="patch size, m")
    p.add_argument("--wind", type=float, default=12.0, help="wind speed, m/s")
    p.add_argument("--choppiness", type=float, default=1.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--start", type=int, default=1001)
    p.add_argument("--end", type=int, default=1024)
    p.add_argument("--out", required=True, help="bake folder (created)")
    p.add_argument("--timeout", type=float, default=600.0, help="seconds")
    return p.parse_args(argv)


def thread_names():
    """Thread id -> name of this process (Linux)."""
    names = {}
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/comm") as f:
                names[tid] = f.read().strip()
        except OSError:
            pass  # the thread exited meanwhile
    return names


def make_ocean(args):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_plane_add(size=2.0)
    plane = bpy.context.active_object
    mod = plane.modifiers.new("Ocean", 'OCEAN')
    mod.resolution = args.resolution
    mod.viewport_resolution = 4  # keep the depsgraph's own evaluation cheap
    mod.spatial_size = int(round(args.spatial_size))
    mod.wind_velocity = args.wind
    mod.choppiness = args.choppiness
    mod.random_seed = args.seed
    mod.use_foam = True
    mod.bake_foam_fade = 0.98
    mod.frame_start = args.start
    mod.frame_end = args.end
    mod.filepath = os.path.join(os.path.abspath(args.out), "")
    return mod


def expected_files(args):
    frames = range(args.start, args.end + 1)
    return [os.path.join(args.out, f"{kind}_{f:04d}.exr")
            for f in frames for kind in ("disp", "foam")]


def bake(args):
    os.makedirs(args.out, exist_ok=True)
    make_ocean(args)
    files = expected_files(args)
    before = set(thread_names())
    start = time.perf_counter()
    result = bpy.ops.object.ocean_bake(modifier="Ocean")
    if 'FINISHED' not in result:
        raise RuntimeError(f"ocean_bake returned {result}")
    job_threads = {tid for tid, name in thread_names().items()
                   if tid not in before and not name.startswith("jemalloc")}
    while True:
        alive = job_threads & set(thread_names())
        if not alive and all(os.path.exists(f) for f in files):
            break
        if time.perf_counter() - start > args.timeout:
            raise RuntimeError("ocean bake did not finish in time")
        time.sleep(0.001)
    seconds = time.perf_counter() - start
    frames = args.end - args.start + 1
    return {
        "peer": "blender_ocean_bake",
        "blender": bpy.app.version_string,
        "resolution": args.resolution,
        "grid": args.resolution * args.resolution,
        "frames": frames,
        "bake_seconds": seconds,
        "ms_per_frame": 1000.0 * seconds / frames,
        "files": len(files),
        "bytes": sum(os.path.getsize(f) for f in files),
    }


def main():
    report = bake(parse_args())
    print("CELWATER_BENCH_JSON " + json.dumps(report), flush=True)


if __name__ == "__main__":
    main()
