"""How many Cycles samples the Voronoi-edge peer needs to be converged (quality-matched).

One command (about 6 minutes of both cores; `--quick` under 1 minute):

    blender -b --factory-startup -noaudio --python-exit-code 1 \\
        -P bench/cycles_convergence.py -- [--quick] [--only CASE] [--out DIR]

(DIR defaults to celwater-cycles-convergence in the system's temporary folder: the EXRs are
kept there for a look.)

It builds exactly the scene of bench/blender_voronoi_cycles.py and renders, with Cycles' render
border, a centred crop at full density (same pixels per cell as the bench) of:

- `2048x2048/cells:100` (the bench's texture case), 512×512 crop,
- `1920x1080/cells:100`, 384×384 crop, and
- `1920x1080/cells:500` (the densest bench case: the thinnest lines), 256×256 crop,

at 1, 4, 8, 16, 32, 64, 256 samples per pixel and a reference at 1024 (fixed samples, no adaptive
sampling, no denoising, factory 1.5 px Blackman-Harris pixel filter, float32 EXR), plus once
with Blender's factory sampling (4096 max samples, adaptive, threshold 0.01, automatic min
samples; denoising off, since it would smear the lines). Each image is compared with the
reference in display-referred 8-bit terms: the scene-linear value, clipped to [0, 1],
sRGB-encoded and × 255; RMSE over all pixels and RGB channels, and max abs error. Converged
means RMSE < 0.5 (of 255). Every render is timed around `bpy.ops.render.render(write_still=True)`
as the bench does (a warm-up render first, not timed).

Then, for predicting full-size costs without long renders, it times full-frame 2048² renders
(100 cells) at 1, 2, 4 and 8 samples, fits seconds = fixed + per_sample × samples (wall and
CPU), and predicts each case's full-frame CPU time at its converged spp (per-sample part scaled
by pixel count) and with factory sampling (as "equivalent spp": the factory render's CPU time
over the crop's CPU time per sample). Predictions use CPU time, which other jobs on a shared
machine disturb far less than wall time; on free cores wall ≈ CPU ÷ threads.

Prints a markdown table and one `CELWATER_CONVERGENCE_JSON {...}` line.
"""

import argparse
import json
import math
import os
import sys
import tempfile
import time

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_voronoi_cycles as peer  # noqa: E402

SPP = (1, 4, 8, 16, 32, 64, 256)
REFERENCE_SPP = 1024
# width, height, cells, crop side (the crop holds about 6, 7 and 16 cells)
CASES = ((2048, 2048, 100, 512), (1920, 1080, 100, 384), (1920, 1080, 500, 256))
FULL_TIMING_SPP = (1, 2, 4, 8)
CONVERGED_RMSE = 0.5  # of 255, display-referred


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="cycles_convergence.py")
    p.add_argument("--out", default=os.path.join(tempfile.gettempdir(), "celwater-cycles-convergence"))
    p.add_argument("--only", metavar="CASE", help="one case, e.g. 1920x1080/cells:500")
    p.add_argument("--quick", action="store_true",
                   help="only the 2048²/100-cell case, reference at 256 spp, no factory run, "
                        "no full-frame timing")
    return p.parse_args(argv)


def factory_settings():
    """Blender's factory sampling settings (this script runs under --factory-startup)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    c = bpy.context.scene.cycles
    return {k: (round(v, 6) if isinstance(v, float) else v) for k, v in (
        ("samples", c.samples), ("use_adaptive_sampling", c.use_adaptive_sampling),
        ("adaptive_threshold", c.adaptive_threshold),
        ("adaptive_min_samples", c.adaptive_min_samples), ("use_denoising", c.use_denoising),
        ("denoiser", c.denoiser), ("pixel_filter_type", c.pixel_filter_type),
        ("filter_width", c.filter_width), ("sampling_pattern", c.sampling_pattern))}


def build(width, height, cells, crop):
    scene = peer.make_scene(argparse.Namespace(width=width, height=height, cells=cells))
    r = scene.render
    r.use_border = True
    r.use_crop_to_border = True
    # A centred crop × crop window, in full-frame pixels.
    x0 = (width - crop) // 2
    y0 = (height - crop) // 2
    r.border_min_x, r.border_max_x = x0 / width, (x0 + crop) / width
    r.border_min_y, r.border_max_y = y0 / height, (y0 + crop) / height
    r.image_settings.color_depth = '32'
    r.image_settings.exr_codec = 'ZIP'
    return scene


def render(scene, path):
    """(wall seconds, CPU seconds of all of Blender's threads) of one render + write."""
    scene.render.filepath = path
    t, c = time.perf_counter(), time.process_time()
    bpy.ops.render.render(write_still=True)
    return time.perf_counter() - t, time.process_time() - c


def load_display(path):
    """The RGB pixels of an EXR as display-referred 8-bit values (float, 0..255)."""
    img = bpy.data.images.load(path, check_existing=False)
    w, h = img.size
    px = np.empty(w * h * 4, dtype=np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    lin = np.clip(px.reshape(h, w, 4)[:, :, :3].astype(np.float64), 0.0, 1.0)
    srgb = np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * np.power(lin, 1.0 / 2.4) - 0.055)
    return 255.0 * srgb


def compare(img, ref):
    d = img - ref
    return {"rmse": float(math.sqrt(np.mean(d * d))), "max_abs": float(np.max(np.abs(d))),
            "pixels_over_1": float(np.mean(np.max(np.abs(d), axis=2) > 1.0))}


def study_case(width, height, cells, crop, spps, ref_spp, factory, out):
    label = f"{width}x{height}/cells:{cells}"
    scene = build(width, height, cells, crop)
    folder = os.path.join(out, label.replace("/", "_").replace(":", ""))
    os.makedirs(folder, exist_ok=True)
    peer.set_sampling(scene, 1, False)
    render(scene, os.path.join(folder, "warmup"))
    rows = []
    runs = [(s, False) for s in spps] + [(ref_spp, False)]
    if factory:
        runs.append((4096, True))
    for spp, adaptive in runs:
        settings = peer.set_sampling(scene, spp, adaptive)
        name = f"spp{spp:04d}" + ("_adaptive" if adaptive else "")
        path = os.path.join(folder, name)
        seconds, cpu = render(scene, path)
        rows.append({"samples": spp, "adaptive": adaptive, "seconds": seconds, "cpu_s": cpu,
                     "path": path + ".exr", "sampling": settings})
        print(f"[convergence] {label} {name}: {seconds:.2f} s ({cpu:.2f} s CPU)", flush=True)
    ref = load_display(next(r["path"] for r in rows
                            if r["samples"] == ref_spp and not r["adaptive"]))
    for r in rows:
        r.update(compare(load_display(r["path"]), ref))
    return {"case": label, "crop": [crop, crop], "reference_samples": ref_spp, "rows": rows}


def full_timing(out):
    scene = peer.make_scene(argparse.Namespace(width=2048, height=2048, cells=100))
    folder = os.path.join(out, "full_2048")
    os.makedirs(folder, exist_ok=True)
    peer.set_sampling(scene, 1, False)
    render(scene, os.path.join(folder, "warmup"))
    pts = []
    for spp in FULL_TIMING_SPP:
        peer.set_sampling(scene, spp, False)
        seconds, cpu = render(scene, os.path.join(folder, f"spp{spp}"))
        pts.append((spp, seconds, cpu))
        print(f"[convergence] full 2048x2048 {spp} spp: {seconds:.2f} s ({cpu:.2f} s CPU)",
              flush=True)
    return pts


def fit(points):
    """Least-squares seconds = fixed + per_sample × samples."""
    x = np.array([p[0] for p in points], dtype=float)
    y = np.array([p[1] for p in points], dtype=float)
    per, fixed = np.polyfit(x, y, 1)
    return float(fixed), float(per)


def main():
    args = parse_args()
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    factory = factory_settings()
    print("[convergence] factory settings: " + json.dumps(factory), flush=True)
    cases = CASES[:1] if args.quick else CASES
    if args.only:
        cases = [c for c in CASES if f"{c[0]}x{c[1]}/cells:{c[2]}" == args.only]
        if not cases:
            sys.exit(f"cycles_convergence.py: no case {args.only!r}")
    ref_spp = 256 if args.quick else REFERENCE_SPP
    spps = tuple(s for s in SPP if s < ref_spp)
    results = [study_case(w, h, c, crop, spps, ref_spp, not args.quick, out)
               for w, h, c, crop in cases]

    lines = ["Factory sampling (scene.cycles): " + ", ".join(f"{k}={v!r}" for k, v in
                                                          factory.items()), "",
             f"Centred crops at full density; error vs the {ref_spp}-spp reference, "
             f"display-referred (sRGB × 255); converged: RMSE < {CONVERGED_RMSE}.", ""]
    for res in results:
        crop = res["crop"][0]
        lines += [f"### {res['case']}, {crop}×{crop} crop", "",
                  "| spp | RMSE /255 | max abs /255 | px with error > 1/255 | seconds | CPU s |",
                  "|---|---:|---:|---:|---:|---:|"]
        for r in res["rows"]:
            spp = (f"factory: adaptive, ≤{r['samples']}" if r["adaptive"] else
                   f"{r['samples']}" + (" (reference)" if r["samples"] == ref_spp else ""))
            lines.append(f"| {spp} | {r['rmse']:.3f} | {r['max_abs']:.2f} | "
                         f"{100 * r['pixels_over_1']:.2f} % | {r['seconds']:.2f} | "
                         f"{r['cpu_s']:.2f} |")
        fixed_rows = [r for r in res["rows"] if not r["adaptive"]]
        ok = [r["samples"] for r in fixed_rows
              if r["samples"] < ref_spp and r["rmse"] < CONVERGED_RMSE]
        res["converged_samples"] = min(ok) if ok else None
        f0, per = fit([(r["samples"], r["seconds"]) for r in fixed_rows])
        c0, cper = fit([(r["samples"], r["cpu_s"]) for r in fixed_rows])
        res["crop_fit"] = {"fixed_s": f0, "per_sample_s": per,
                           "fixed_cpu_s": c0, "per_sample_cpu_s": cper}
        lines += ["", f"Smallest converged spp: {res['converged_samples']}; crop time fit: "
                      f"{f0:.3f} s + {1000 * per:.2f} ms × spp (CPU: {c0:.3f} s + "
                      f"{1000 * cper:.2f} ms × spp).", ""]
    report = {"blender": bpy.app.version_string, "threads": bpy.context.scene.render.threads,
              "factory_settings": factory, "cases": results}
    if not args.quick:
        # Full-frame time vs spp, then every case's CPU cost predicted at its full resolution:
        # full-frame CPU fit, per-sample part scaled by pixel count. The factory (adaptive)
        # render is turned into "equivalent spp" by its CPU time over the crop's CPU per sample.
        pts = full_timing(out)
        f0, per = fit([(s, t) for s, t, _ in pts])
        c0, cper = fit([(s, c) for s, _, c in pts])
        report["full_2048"] = {"points": pts, "fixed_s": f0, "per_sample_s": per,
                               "fixed_cpu_s": c0, "per_sample_cpu_s": cper}
        lines += ["### Time vs spp, full 2048×2048 frame, 100 cells", "",
                  "| spp | seconds | CPU s |", "|---|---:|---:|"]
        lines += [f"| {s} | {t:.2f} | {c:.2f} |" for s, t, c in pts]
        threads = bpy.context.scene.render.threads
        lines += ["", f"Fit: {f0:.2f} s + {1000 * per:.0f} ms × spp (CPU: {c0:.2f} s + "
                      f"{1000 * cper:.0f} ms × spp).", "",
                  "### Predicted full-frame cost (CPU s; wall ≈ CPU ÷ threads on free cores)",
                  "",
                  f"| case | converged spp | CPU s | wall s ({threads} threads) | "
                  f"factory ≈ spp | factory CPU s | factory wall s |",
                  "|---|---:|---:|---:|---:|---:|---:|"]
        for res in results:
            w, h = (int(v) for v in res["case"].split("/")[0].split("x"))
            k = w * h / (2048 * 2048)
            conv = res["converged_samples"]
            fac = [r for r in res["rows"] if r["adaptive"]]
            eq = fac[0]["cpu_s"] / res["crop_fit"]["per_sample_cpu_s"] if fac else None
            pred = c0 + cper * k * conv if conv else None
            pred_fac = c0 + cper * k * eq if eq else None
            res["predicted_full_cpu_s"] = pred
            res["factory_equivalent_spp"] = eq
            res["predicted_factory_full_cpu_s"] = pred_fac

            def f(v, d=1, div=1):
                return "n/a" if v is None else f"{v / div:.{d}f}"
            lines.append(f"| {res['case']} | {conv} | {f(pred)} | {f(pred, 1, threads)} | "
                         f"{f(eq, 0)} | {f(pred_fac, 0)} | {f(pred_fac, 0, threads)} |")
        lines.append("")
    print("\n".join(lines), flush=True)
    print("CELWATER_CONVERGENCE_JSON " + json.dumps(report), flush=True)


if __name__ == "__main__":
    main()
