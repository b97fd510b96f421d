"""Blender peer of the caustics benchmark: Voronoi "Distance to Edge" rendered with Cycles (CPU).

The usual way to get a caustics-like cell pattern in a DCC: a plane filling an orthographic
camera's view, an emission shader driven by a Voronoi texture (2D, feature Distance to Edge)
whose scale gives about `--cells` cells over the image, rendered with Cycles on the CPU, no
denoising, written as a half-float EXR. Run inside Blender in background mode:

    blender -b --factory-startup -noaudio --python-exit-code 1 \
        -P bench/blender_voronoi_cycles.py -- --width 2048 --height 2048 --cells 100 --out out/v

Sampling: `--samples N` fixed samples per pixel (default 1: the fastest, aliased picture);
the quality-matched (converged: RMSE < 0.5/255 against a 1024-sample reference, see
bench/cycles_convergence.py) settings are `--samples 16` at 2048² or 1920×1080 with 100 cells
and `--samples 64` at 1920×1080 with 500 cells (thinner lines in pixels). `--adaptive` turns on
adaptive sampling with Blender's factory noise threshold (0.01) and automatic minimum samples,
`--samples` then being the maximum (Blender's factory default is `--samples 4096 --adaptive`).
Denoising is always off: it would smear the thin lines (and Debian's Blender has no
OpenImageDenoise). The pixel filter stays the factory 1.5 px Blackman-Harris.

Each frame is a full Cycles render of the scene (sync, render, EXR write), timed with
perf_counter around `bpy.ops.render.render(write_still=True)`; prints one line
`CELWATER_BENCH_JSON {...}` with the per-frame times.
"""

import argparse
import json
import math
import os
import statistics
import sys
import time

import bpy


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="blender_voronoi_cycles.py")
    p.add_argument("--width", type=int, default=2048)
    p.add_argument("--height", type=int, default=2048)
    p.add_argument("--cells", type=int, default=100, help="Voronoi cells over the image")
    p.add_argument("--frames", type=int, default=3, help="frames rendered (each timed)")
    p.add_argument("--start", type=int, default=1001)
    p.add_argument("--samples", type=int, default=1,
                   help="samples per pixel (the maximum with --adaptive); default 1")
    p.add_argument("--adaptive", action="store_true",
                   help="adaptive sampling, Blender's factory threshold and min samples")
    p.add_argument("--out", required=True, help="output folder (created)")
    args = p.parse_args(argv)
    if args.samples < 1:
        p.error("--samples must be at least 1")
    return args


# Blender 3.4's factory adaptive-sampling settings (scene.cycles under --factory-startup).
FACTORY_ADAPTIVE_THRESHOLD = 0.01
FACTORY_ADAPTIVE_MIN_SAMPLES = 0  # 0 = automatic


def set_sampling(scene, samples, adaptive):
    """Cycles sampling as the bench uses it: `samples` per pixel, adaptive or not, never
    denoised; returns the settings as reported in the JSON line."""
    c = scene.cycles
    c.samples = samples
    c.use_adaptive_sampling = adaptive
    c.adaptive_threshold = FACTORY_ADAPTIVE_THRESHOLD
    c.adaptive_min_samples = FACTORY_ADAPTIVE_MIN_SAMPLES
    c.use_denoising = False
    c.time_limit = 0.0
    return sampling_report(scene)


def sampling_report(scene):
    c = scene.cycles
    r = {"samples": c.samples, "adaptive": bool(c.use_adaptive_sampling),
         "denoising": bool(c.use_denoising),
         "pixel_filter": f"{c.pixel_filter_type} {c.filter_width:g}px",
         "sampling_pattern": c.sampling_pattern, "seed": c.seed}
    if c.use_adaptive_sampling:
        r["adaptive_threshold"] = round(c.adaptive_threshold, 6)
        r["adaptive_min_samples"] = c.adaptive_min_samples
    return r


def voronoi_material(scale):
    mat = bpy.data.materials.new("Caustics")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    coords = nodes.new("ShaderNodeTexCoord")
    voronoi = nodes.new("ShaderNodeTexVoronoi")
    voronoi.voronoi_dimensions = '2D'
    voronoi.feature = 'DISTANCE_TO_EDGE'
    voronoi.inputs["Scale"].default_value = scale
    ramp = nodes.new("ShaderNodeValToRGB")  # thin bright lines along the cell edges
    ramp.color_ramp.elements[0].position = 0.0
    ramp.color_ramp.elements[0].color = (1.0, 1.0, 1.0, 1.0)
    ramp.color_ramp.elements[1].position = 0.05
    ramp.color_ramp.elements[1].color = (0.0, 0.05, 0.1, 1.0)
    emission = nodes.new("ShaderNodeEmission")
    output = nodes.new("ShaderNodeOutputMaterial")
    links.new(coords.outputs["Object"], voronoi.inputs["Vector"])
    links.new(voronoi.outputs["Distance"], ramp.inputs["Fac"])
    links.new(ramp.outputs["Color"], emission.inputs["Color"])
    links.new(emission.outputs["Emission"], output.inputs["Surface"])
    return mat


def make_scene(args):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    aspect = args.width / args.height
    # The plane covers aspect x 1 m of object space; cells per m² = scale², so N cells need
    # scale = sqrt(N / area).
    bpy.ops.mesh.primitive_plane_add(size=1.0)
    plane = bpy.context.active_object
    plane.scale = (aspect, 1.0, 1.0)
    bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
    mat = voronoi_material(math.sqrt(args.cells / aspect))
    plane.data.materials.append(mat)

    cam_data = bpy.data.cameras.new("Camera")
    cam_data.type = 'ORTHO'
    cam_data.ortho_scale = max(aspect, 1.0)
    camera = bpy.data.objects.new("Camera", cam_data)
    camera.location = (0.0, 0.0, 2.0)
    scene.collection.objects.link(camera)
    scene.camera = camera

    scene.render.engine = 'CYCLES'
    scene.cycles.device = 'CPU'
    set_sampling(scene, getattr(args, "samples", 1), getattr(args, "adaptive", False))
    scene.render.resolution_x = args.width
    scene.render.resolution_y = args.height
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = 'OPEN_EXR'
    scene.render.image_settings.color_depth = '16'
    scene.render.image_settings.exr_codec = 'PIZ'
    return scene


def main():
    args = parse_args()
    os.makedirs(args.out, exist_ok=True)
    scene = make_scene(args)
    seconds = []
    for i in range(args.frames):
        frame = args.start + i
        scene.frame_set(frame)
        scene.render.filepath = os.path.join(os.path.abspath(args.out), f"voronoi.{frame:04d}")
        t = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        seconds.append(time.perf_counter() - t)
    report = {
        "peer": "blender_voronoi_cycles",
        "blender": bpy.app.version_string,
        "width": args.width,
        "height": args.height,
        "cells": args.cells,
        "threads": scene.render.threads,
        "sampling": sampling_report(scene),
        "frame_seconds": seconds,
        "ms_per_frame_median": 1000.0 * statistics.median(seconds),
    }
    print("CELWATER_BENCH_JSON " + json.dumps(report), flush=True)


if __name__ == "__main__":
    main()
