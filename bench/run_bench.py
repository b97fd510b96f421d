"""Runs celwater's benchmarks (and, if asked, the Blender peers) and writes the results.

Called by bench/run.sh after the build; see bench/README.md for what each figure means.
Writes bench/results/latest.json and latest.md and prints the table. Every figure is a median
over repetitions of this run, and every ratio compares figures of this run.
"""

import argparse
import datetime
import glob
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
OCEAN_JOB = os.path.join(ROOT, "examples", "ocean.json")
CAUSTICS_JOB = os.path.join(ROOT, "examples", "caustics.json")
BLENDER_ARGS = ["-b", "--factory-startup", "-noaudio", "--python-exit-code", "1", "-P"]
GOAL_OCEAN = 3.0      # product goal: >= 3x Blender's ocean bake at equal grid
GOAL_CAUSTICS = 500.0  # product goal: >= 500x Cycles' Voronoi render (quality-matched)
GOAL_CAUSTICS_EXPORT = 15.0  # issue 8: the whole export >= 15x Cycles' 1-spp render + EXR
# The wake (issue 11) and the longshore (issue 12), each next to the ocean alone at the same FFT
# grid and map size (2048²), shot at 1280×720, measured in one run: an evaluation goal in ms per
# frame and a whole-frame goal as a ratio to the ocean's. The longshore's frames start at 125 (a
# wave washing back while the next comes in; its first frames have only the first wave).
VS_OCEAN = [
    {"name": "wake", "job": os.path.join(ROOT, "examples", "wake.json"), "start": None,
     "grid": 512, "sets": ["params.ocean.grid=512", "output.resolution=2048",
                           "output.render_resolution=[1280,720]"],
     "goal_eval_ms": 40.0,   # Table 1: the wake totals 83 ms at preview size
     "goal_frame": 1.5},
    {"name": "longshore", "job": os.path.join(ROOT, "examples", "longshore.json"), "start": 125,
     "grid": 128, "sets": ["output.resolution=2048", "output.render_resolution=[1280,720]"],
     "goal_eval_ms": 100.0,  # Table 1: 99.5 ms at preview size
     "goal_frame": 2.0},
]


# Issue 21: the shot with every AOV (output.render_aovs "all") next to the beauty alone ([]),
# each example as it stands (the longshore from frame 125, as above), in one run: the render
# in-process (celwater_bench E_shot/aovs:none|all, one invocation of their own, random order),
# the shot's EXR alone (output.write ["render"]: evaluate, render, EXR) and the whole frame
# (every output).
AOV_EXAMPLES = [("ocean", OCEAN_JOB, None), ("caustics", CAUSTICS_JOB, None),
                ("wake", os.path.join(ROOT, "examples", "wake.json"), None),
                ("longshore", os.path.join(ROOT, "examples", "longshore.json"), 125)]
GOAL_AOVS = 1.3  # the shot with every AOV costs at most 1.3x the beauty-only shot


def aov_label(name, what, aovs):
    return f"{name}_{what}/aovs:{aovs}"


def ocean_sets(spec):
    """The ocean baseline of a VS_OCEAN entry: its grid, map size and shot."""
    return [f"params.grid={spec['grid']}"] + [x for x in spec["sets"] if x.startswith("output.")]


def base_label(spec, what):
    return f"{spec['name']}_base_ocean_{what}_2048/grid:{spec['grid']}"
# Cycles' Voronoi picture, (width, height, cells) -> the fewest fixed samples per pixel that are
# converged: RMSE < 0.5/255 (sRGB × 255) against a 1024-spp reference, found by
# bench/cycles_convergence.py (see bench/README.md). 1 spp is kept as an aliased lower bound.
CYCLES_CASES = ((2048, 2048, 100), (1920, 1080, 100), (1920, 1080, 500))
CYCLES_CONVERGED_SPP = {(2048, 2048, 100): 16, (1920, 1080, 100): 16, (1920, 1080, 500): 64}


def log(msg):
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


def parse_args():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--build-dir", default=os.path.join(ROOT, "build"))
    p.add_argument("--results", default=os.path.join(HERE, "results"))
    p.add_argument("--with-blender", action="store_true", help="also run the Blender peers")
    p.add_argument("--quick", action="store_true", help="fewer frames (smoke check)")
    p.add_argument("--repetitions", type=int, default=3, help="at least 3")
    p.add_argument("--only", default=None,
                   help="only the figures whose name contains this (e.g. longshore: the "
                        "longshore and its ocean baseline); no Blender peers")
    return p.parse_args()


def median(values):
    return statistics.median(values) if values else None


# --- in-process effect timings (celwater_bench) --------------------------------------------

def run_effects(build_dir, frames, reps, results, extra=(), out_name="celwater_bench.json"):
    exe = os.path.join(build_dir, "bin", "celwater_bench")
    if not os.access(exe, os.X_OK):
        log(f"celwater_bench not built ({os.path.relpath(exe, ROOT)}): no effect timings")
        return {}, ["celwater_bench not built"]
    out = os.path.join(results, out_name)
    cmd = [exe, f"--frames={frames}", f"--benchmark_repetitions={reps}",
           "--benchmark_display_aggregates_only=true",
           f"--benchmark_out={out}", "--benchmark_out_format=json", *extra]
    log("celwater_bench: " + " ".join(cmd[1:]))
    proc = subprocess.run(cmd, stderr=subprocess.PIPE, text=True)
    # Keep the bench's own messages (skipped cases, bad jobs), not Google Benchmark's header.
    notes, keep = [], False
    for line in proc.stderr.splitlines():
        keep = line.startswith("celwater_bench:") or (keep and line.startswith("  "))
        if keep:
            notes.append(line.strip())
            log(line)
    if proc.returncode != 0:
        notes.append(f"celwater_bench exited with {proc.returncode}")
    # No file, or an empty one when --only matched no in-process case.
    if not os.path.exists(out) or os.path.getsize(out) == 0:
        return {}, notes
    with open(out) as f:
        data = json.load(f)
    cases = {}
    for b in data.get("benchmarks", []):
        name = b.get("run_name", b["name"]).split("/iterations:")[0]
        if b.get("error_occurred"):
            notes.append(f"{name}: {b.get('error_message')}")
            continue
        entry = cases.setdefault(name, {"runs_ms": []})
        if b.get("run_type") == "aggregate":
            entry[b["aggregate_name"] + "_ms"] = b["real_time"]  # unit: ms (kMillisecond)
        else:
            entry["runs_ms"].append(b["real_time"])
    for entry in cases.values():
        entry.setdefault("median_ms", median(entry["runs_ms"]))
    return cases, notes


# --- whole-process timings (celwater render) -----------------------------------------------

def timed(cmd, cwd=None):
    """Wall seconds and child CPU seconds of one command; raises on failure."""
    before = os.times()
    t = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True)
    wall = time.perf_counter() - t
    after = os.times()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:3])}... exited {proc.returncode}:\n"
                           f"{proc.stderr[-2000:]}")
    cpu = (after.children_user - before.children_user
           + after.children_system - before.children_system)
    return wall, cpu, proc.stdout


def outputs_of(folder):
    files = [f for f in glob.glob(os.path.join(folder, "**", "*"), recursive=True)
             if os.path.isfile(f)]
    layers = sorted({re.sub(r"\.\d+\.exr$", "", os.path.basename(f))
                     for f in glob.glob(os.path.join(folder, "textures", "*.exr"))})
    return {"files": len(files), "bytes": sum(os.path.getsize(f) for f in files),
            "texture_layers": layers}


def celwater_case(celwater, job, sets, frames, label, write=None, start=None):
    sets = list(sets)
    if write is not None:
        sets.append("output.write=" + json.dumps(write))
    if start is None:
        with open(job) as f:
            start = json.load(f)["frames"]["start"]
    args = ["render", job, "-q", "--usd-mode", "single",
            "--frames", f"{start}-{start + frames - 1}"]
    for s in sets:
        args += ["--set", s]

    def run(tmp):
        out = os.path.join(tmp, label)
        shutil.rmtree(out, ignore_errors=True)
        wall, cpu, _ = timed([celwater] + args + ["--out", out])
        info = outputs_of(out)
        shutil.rmtree(out, ignore_errors=True)
        return {"wall_s": wall, "cpu_s": cpu, **info}

    return {"label": label, "kind": "celwater", "frames": frames,
            "command": "celwater " + " ".join(args + ["--out", "<tmp>"]).replace(
                job, os.path.relpath(job, ROOT)), "run": run}


def ocean_peer_args(resolution, frames, params):
    """The arguments both Blender ocean peers take: the job's ocean, frames 1001 on."""
    return ["--resolution", str(resolution), "--spatial-size", str(params["patch_size"]),
            "--wind", str(params["wind_speed"]), "--choppiness", str(params["choppiness"]),
            "--seed", str(params["seed"]), "--start", "1001", "--end", str(1000 + frames)]


def blender_bake_case(blender, resolution, frames, params):
    label = f"blender_ocean_bake/grid:{resolution * resolution}"
    script = os.path.join(HERE, "blender_ocean_bake.py")
    extra = ocean_peer_args(resolution, frames, params)

    def run(tmp):
        out = os.path.join(tmp, label.replace("/", "_"))
        shutil.rmtree(out, ignore_errors=True)
        wall, cpu, stdout = timed([blender] + BLENDER_ARGS + [script, "--"] + extra
                                  + ["--out", out])
        report = blender_report(stdout)
        report["grid_checked"] = exr_size(os.path.join(out, "disp_1001.exr"))
        shutil.rmtree(out, ignore_errors=True)
        return {"wall_s": wall, "cpu_s": cpu, "inner_s": report["bake_seconds"], **report}

    return {"label": label, "kind": "blender", "frames": frames,
            "command": "blender " + " ".join(BLENDER_ARGS) + " bench/blender_ocean_bake.py -- "
                       + " ".join(extra) + " --out <tmp>", "run": run}


def bpy_usd_export_case(python, resolution, frames, params):
    """Blender 4.4's Ocean modifier generating the grid + its own USD export with animation
    (bench/blender_ocean_usd_export.py) through PyPI's bpy in `python` (Debian's Blender 3.4
    has no USD)."""
    label = f"blender_ocean_usd_export/grid:{resolution * resolution}"
    script = os.path.join(HERE, "blender_ocean_usd_export.py")
    extra = ocean_peer_args(resolution, frames, params)

    def run(tmp):
        out = os.path.join(tmp, label.replace("/", "_"))
        shutil.rmtree(out, ignore_errors=True)
        wall, cpu, stdout = timed([python, script] + extra + ["--out", out])
        report = blender_report(stdout)
        shutil.rmtree(out, ignore_errors=True)
        return {"wall_s": wall, "cpu_s": cpu, "inner_s": report["export_seconds"], **report}

    return {"label": label, "kind": "blender", "frames": frames,
            "command": "python bench/blender_ocean_usd_export.py " + " ".join(extra)
                       + " --out <tmp>", "run": run}


def have_bpy(python):
    return subprocess.run([python, "-c", "import importlib.util, sys; "
                           "sys.exit(importlib.util.find_spec('bpy') is None)"]).returncode == 0


def blender_report(stdout):
    for line in stdout.splitlines():
        if line.startswith("CELWATER_BENCH_JSON "):
            return json.loads(line.split(" ", 1)[1])
    raise RuntimeError("the Blender script printed no CELWATER_BENCH_JSON line")


def exr_size(path):
    """(width, height) of an image, read with OpenImageIO's iinfo, or None."""
    if not shutil.which("iinfo") or not os.path.exists(path):
        return None
    text = subprocess.run(["iinfo", path], stdout=subprocess.PIPE, text=True).stdout
    m = re.search(r":\s*(\d+)\s*x\s*(\d+)", text)
    return [int(m.group(1)), int(m.group(2))] if m else None


def run_cases(cases, reps, tmp):
    """Runs every case `reps` times, repetition-major (A B C, A B C, ...), so that a change in
    the machine's load hits every case alike. Returns label -> summary."""
    runs = {c["label"]: [] for c in cases}
    for rep in range(reps):
        for c in cases:
            log(f"[{rep + 1}/{reps}] {c['label']}")
            try:
                runs[c["label"]].append(c["run"](tmp))
            except Exception as e:  # one failing case must not lose the others
                log(f"{c['label']}: FAILED: {e}")
                runs[c["label"]].append({"error": str(e)})
    summary = {}
    for c in cases:
        ok = [r for r in runs[c["label"]] if "error" not in r]
        s = {"kind": c["kind"], "frames": c["frames"], "command": c["command"],
             "repetitions": len(ok), "runs": runs[c["label"]]}
        if ok:
            s["wall_ms_per_frame"] = 1000.0 * median([r["wall_s"] for r in ok]) / c["frames"]
            s["cpu_ms_per_frame"] = 1000.0 * median([r["cpu_s"] for r in ok]) / c["frames"]
            if "inner_s" in ok[0]:
                s["inner_ms_per_frame"] = (1000.0 * median([r["inner_s"] for r in ok])
                                           / c["frames"])
            for key in ("files", "bytes", "texture_layers", "grid_checked"):
                if key in ok[0]:
                    s[key] = ok[0][key]
        else:
            s["error"] = runs[c["label"]][-1]["error"]
        summary[c["label"]] = s
    return summary


def cycles_label(width, height, cells, spp=1):
    """1 spp keeps the original label; the converged rows add /spp:N."""
    label = f"cycles_voronoi_{width}x{height}/cells:{cells}"
    return label if spp == 1 else f"{label}/spp:{spp}"


def cycles_cases(blender, frames, converged_frames, tmp):
    """The 1-spp rows (`frames` renders each), then the converged, quality-matched rows
    (`converged_frames` each: a 64-spp 1920×1080 frame takes ~24 s on 2 free cores)."""
    script = os.path.join(HERE, "blender_voronoi_cycles.py")
    out = {}
    runs = [(w, h, c, 1, frames) for w, h, c in CYCLES_CASES]
    runs += [(w, h, c, CYCLES_CONVERGED_SPP[(w, h, c)], converged_frames)
             for w, h, c in CYCLES_CASES]
    for width, height, cells, spp, n in runs:
        label = cycles_label(width, height, cells, spp)
        extra = ["--width", str(width), "--height", str(height), "--cells", str(cells),
                 "--frames", str(n)]
        if spp != 1:
            extra += ["--samples", str(spp)]
        log(label)
        folder = os.path.join(tmp, label.replace("/", "_"))
        try:
            wall, cpu, stdout = timed([blender] + BLENDER_ARGS + [script, "--"] + extra
                                      + ["--out", folder])
            report = blender_report(stdout)
            out[label] = {"kind": "blender", "frames": n, "quality_matched": spp != 1,
                          "command": "blender " + " ".join(BLENDER_ARGS)
                                     + " bench/blender_voronoi_cycles.py -- " + " ".join(extra)
                                     + " --out <tmp>",
                          "repetitions": len(report["frame_seconds"]),
                          "inner_ms_per_frame": report["ms_per_frame_median"],
                          "wall_s": wall, "cpu_s": cpu, **report}
        except Exception as e:
            log(f"{label}: FAILED: {e}")
            out[label] = {"kind": "blender", "error": str(e)}
        shutil.rmtree(folder, ignore_errors=True)
    return out


# --- ratios and the report -----------------------------------------------------------------

def ratio(num, den):
    return num / den if num and den else None


def ocean_params():
    with open(OCEAN_JOB) as f:
        job = json.load(f)
    p = job.get("params", {})
    return {"patch_size": p.get("patch_size", 200), "wind_speed": p.get("wind_speed", 12),
            "choppiness": p.get("choppiness", 1.0), "seed": job.get("seed", 0)}


def comparisons(effects, process, peers):
    rows = []

    def get(table, label, key):
        return table.get(label, {}).get(key)

    for grid, res in ((256, 16), (1024, 32)):
        bake = f"blender_ocean_bake/grid:{grid}"
        ours_tex = get(process, f"ocean_textures/grid:{grid}", "wall_ms_per_frame")
        ours_all = get(process, f"ocean_all/grid:{grid}", "wall_ms_per_frame")
        rows.append({
            "what": f"ocean {grid}² displacement + foam EXRs: Blender bake / celwater "
                    f"(textures only, whole process)",
            "peer_ms": get(peers, bake, "inner_ms_per_frame"), "ours_ms": ours_tex,
            "goal": GOAL_OCEAN})
        rows.append({
            "what": f"ocean {grid}² displacement + foam EXRs, both whole process (Blender "
                    f"start-up and scene set-up included)",
            "peer_ms": get(peers, bake, "wall_ms_per_frame"), "ours_ms": ours_tex,
            "goal": None})
        rows.append({
            "what": f"ocean {grid}²: Blender bake / celwater with all outputs (USD, EXR, VDB, "
                    f"render, preview)",
            "peer_ms": get(peers, bake, "inner_ms_per_frame"), "ours_ms": ours_all,
            "goal": None})
    rows.append({
        "what": "ocean 1024²: Blender 4.4 Ocean modifier (resolution 32) + animated USD export / "
                "celwater with all outputs",
        "peer_ms": get(peers, "blender_ocean_usd_export/grid:1024", "inner_ms_per_frame"),
        "ours_ms": get(process, "ocean_all/grid:1024", "wall_ms_per_frame"),
        "goal": GOAL_OCEAN})
    rows.append({
        "what": "ocean 1024²: the same peer / celwater writing only what it writes (the "
                "animated mesh in USD)",
        "peer_ms": get(peers, "blender_ocean_usd_export/grid:1024", "inner_ms_per_frame"),
        "ours_ms": get(process, "ocean_usd/grid:1024", "wall_ms_per_frame"),
        "goal": None})
    pairs = (("cycles_voronoi_2048x2048/cells:100", "caustics_texture_2048/cells:100",
              "caustics 2048² texture, 100 cells: Cycles Voronoi {spp} / celwater evaluate"),
             ("cycles_voronoi_1920x1080/cells:100", "caustics_frame_1920x1080/cells:100",
              "caustics 1920×1080 frame, 100 cells: Cycles {spp} / celwater evaluate + render"),
             ("cycles_voronoi_1920x1080/cells:500", "caustics_frame_1920x1080/cells:500",
              "caustics 1920×1080 frame, 500 cells: Cycles {spp} / celwater evaluate + render"))
    # The quality-matched rows (converged spp) carry the goal; 1 spp is an aliased picture,
    # cheaper than celwater's anti-aliased one: an informative lower bound, no goal.
    for peer, ours, what in pairs:
        w, h, c = (int(v) for v in re.match(r"cycles_voronoi_(\d+)x(\d+)/cells:(\d+)",
                                            peer).groups())
        spp = CYCLES_CONVERGED_SPP[(w, h, c)]
        rows.append({"what": what.format(spp=f"**{spp} spp, quality-matched**"),
                     "peer_ms": get(peers, cycles_label(w, h, c, spp), "inner_ms_per_frame"),
                     "ours_ms": get(effects, ours, "median_ms"), "goal": GOAL_CAUSTICS})
        rows.append({"what": what.format(spp="1 spp (aliased, lower bound)"),
                     "peer_ms": get(peers, peer, "inner_ms_per_frame"),
                     "ours_ms": get(effects, ours, "median_ms"), "goal": None})
    spp = CYCLES_CONVERGED_SPP[(2048, 2048, 100)]
    for label, sampling in ((cycles_label(2048, 2048, 100, spp), f"{spp} spp, quality-matched"),
                            (cycles_label(2048, 2048, 100), "1 spp")):
        rows.append({"what": f"caustics 2048² texture, 100 cells, EXR written: Cycles "
                             f"{sampling} / celwater (textures only, whole process)",
                     "peer_ms": get(peers, label, "inner_ms_per_frame"),
                     "ours_ms": get(process, "caustics_textures_2048/cells:100",
                                    "wall_ms_per_frame"),
                     "goal": None})
    rows.append({"what": "caustics, the whole export (1024² maps, 1920×1080 shot, USD, EXR, VDB, "
                         "render, preview): Cycles 1 spp 1920×1080 render + EXR / celwater "
                         "(whole process)",
                 "peer_ms": get(peers, cycles_label(1920, 1080, 100), "inner_ms_per_frame"),
                 "ours_ms": get(process, "caustics_all_1024/cells:100", "wall_ms_per_frame"),
                 "goal": GOAL_CAUSTICS_EXPORT})
    rows.append({"what": "caustics: the same peer / celwater writing only what it writes (the "
                         "1920×1080 shot as one EXR a frame, whole process)",
                 "peer_ms": get(peers, cycles_label(1920, 1080, 100), "inner_ms_per_frame"),
                 "ours_ms": get(process, "caustics_render_1920x1080/cells:100",
                                "wall_ms_per_frame"),
                 "goal": None})
    for r in rows:
        r["ratio"] = ratio(r["peer_ms"], r["ours_ms"])
        r["goal_met"] = (r["ratio"] >= r["goal"]) if r["ratio"] and r["goal"] else None
    return rows


def vs_ocean_rows(spec, effects, process):
    """An effect next to the ocean alone at the same grid and map size, same run."""
    def get(table, label, key):
        return table.get(label, {}).get(key)

    name = spec["name"]
    rows = [
        {"what": "evaluation, 2048² maps (in-process, no I/O)",
         "ours_ms": get(effects, f"{name}_eval_2048", "median_ms"),
         "base_ms": get(effects, base_label(spec, "eval"), "median_ms"),
         "goal": f"≤ {spec['goal_eval_ms']:g} ms",
         "goal_met_by": lambda r: r["ours_ms"] <= spec["goal_eval_ms"]},
        {"what": "evaluate + shot render 1280×720 (in-process, no I/O)",
         "ours_ms": get(effects, f"{name}_frame_2048", "median_ms"),
         "base_ms": get(effects, base_label(spec, "frame"), "median_ms"),
         "goal": None, "goal_met_by": None},
        {"what": "whole frame, every output written (whole process: USD, EXR, VDB, render, "
                 "preview)",
         "ours_ms": get(process, f"{name}_all_2048", "wall_ms_per_frame"),
         "base_ms": get(process, base_label(spec, "all"), "wall_ms_per_frame"),
         "goal": f"≤ {spec['goal_frame']:g}× the ocean",
         "goal_met_by": lambda r: r["ratio"] <= spec["goal_frame"]},
    ]
    for r in rows:
        r["ratio"] = ratio(r["ours_ms"], r["base_ms"])
        test = r.pop("goal_met_by")
        r["goal_met"] = test(r) if test and r["ours_ms"] and r["ratio"] else None
    return rows


def aov_rows(effects, process):
    """Per example, every AOV ÷ the beauty alone: the render in-process, the render and its EXR,
    the whole frame (same run)."""
    rows = []
    for name, _, _ in AOV_EXAMPLES:
        for what, table, key, label in (
                ("render, in-process (no I/O)", effects, "median_ms", "shot"),
                ("evaluate, render and its EXR (whole process, output.write [\"render\"])", process,
                 "wall_ms_per_frame", "render"),
                ("whole frame, every output (whole process)", process, "wall_ms_per_frame", "all")):
            none = table.get(aov_label(name, label, "none"), {}).get(key)
            every = table.get(aov_label(name, label, "all"), {}).get(key)
            cpu_none = table.get(aov_label(name, label, "none"), {}).get("cpu_ms_per_frame")
            cpu_all = table.get(aov_label(name, label, "all"), {}).get("cpu_ms_per_frame")
            r = ratio(every, none)
            rows.append({"example": name, "what": what, "none_ms": none, "all_ms": every,
                         "ratio": r, "cpu_ratio": ratio(cpu_all, cpu_none),
                         "goal_met": (r <= GOAL_AOVS) if r else None})
    return rows


def fmt(v, digits=1):
    if v is None:
        return "n/a"
    if v >= 100:
        return f"{v:,.0f}"
    return f"{v:.{digits}f}" if v >= 1 else f"{v:.3f}"


def markdown(report):
    m = report["machine"]
    lines = [f"# celwater benchmarks — {report['date']}", "",
             f"Commit `{report['commit']}`, {m['cpus']} CPUs ({m['cpu']}), load average "
             f"{m['load_before']} before / {m['load_after']} after; "
             f"{'quick' if report['quick'] else 'full'} run, {report['repetitions']} "
             f"repetitions, medians.", "",
             "## In-process (celwater_bench: no file I/O)", "",
             "| case | ms/frame (median) | min | max |", "|---|---:|---:|---:|"]
    for name, e in report["effects"].items():
        runs = e.get("runs_ms") or []
        lines.append(f"| {name} | {fmt(e.get('median_ms'), 2)} | "
                     f"{fmt(min(runs), 2) if runs else 'n/a'} | "
                     f"{fmt(max(runs), 2) if runs else 'n/a'} |")
    if not report["effects"]:
        lines.append("| (none ran) | | | |")
    lines += ["", "## Whole process (files written)", "",
              "| case | frames | wall ms/frame | CPU ms/frame | inside ms/frame | written |",
              "|---|---:|---:|---:|---:|---|"]
    for name, p in list(report["process"].items()) + list(report["peers"].items()):
        if "error" in p:
            lines.append(f"| {name} | | failed | | | {p['error'][:80]!r} |")
            continue
        wall = p.get("wall_ms_per_frame")
        if wall is None and "wall_s" in p:
            wall = 1000.0 * p["wall_s"] / p["frames"]
        cpu = p.get("cpu_ms_per_frame")
        if cpu is None and "cpu_s" in p:
            cpu = 1000.0 * p["cpu_s"] / p["frames"]
        if "texture_layers" in p:
            written = f"{p['files']} files, {p['bytes'] / 1e6:.0f} MB" + \
                      ("; EXR layers " + ", ".join(p["texture_layers"])
                       if p["texture_layers"] else "")
        elif "grid_checked" in p:
            written = f"disp + foam EXR, {p['grid_checked']} px"
        elif "sampling" in p:
            sp = p["sampling"]
            written = (f"EXR; {sp['samples']} spp" + (" adaptive" if sp.get("adaptive") else "")
                       + (", **quality-matched** (converged)" if p.get("quality_matched")
                          else ", aliased (lower bound)"))
        else:
            written = "EXR"
        lines.append(f"| {name} | {p['frames']} | {fmt(wall)} | {fmt(cpu)} | "
                     f"{fmt(p.get('inner_ms_per_frame'))} | {written} |")
    lines += ["", "## Ratios (peer ms/frame ÷ celwater ms/frame, same run)", "",
              "| comparison | peer ms/frame | celwater ms/frame | ratio | goal |",
              "|---|---:|---:|---:|---|"]
    def ratio_row(what, num, den, r, goal, met, digits=1):
        goal = "" if goal is None else f"{goal} " + {True: "met", False: "NOT met",
                                                      None: "n/a"}[met]
        return (f"| {what} | {fmt(num, digits)} | {fmt(den, 2)} | "
                f"{fmt(r, digits)}{'×' if r else ''} | {goal} |")

    for r in report["ratios"]:
        lines.append(ratio_row(r["what"], r["peer_ms"], r["ours_ms"], r["ratio"],
                               None if r["goal"] is None else f"≥{r['goal']:g}×", r["goal_met"]))
    for spec in VS_OCEAN:
        name = spec["name"]
        if not report.get("vs_ocean", {}).get(name):
            continue
        lines += ["", f"## {name.capitalize()} next to the ocean (ocean alone at grid "
                  f"{spec['grid']}, 2048² maps, same run)", "",
                  f"| figure | {name} ms/frame | ocean ms/frame | {name} ÷ ocean | goal |",
                  "|---|---:|---:|---:|---|"]
        for r in report["vs_ocean"][name]:
            lines.append(ratio_row(r["what"], r["ours_ms"], r["base_ms"], r["ratio"], r["goal"],
                                   r["goal_met"], digits=2))
    if any(r["ratio"] for r in report.get("aovs", [])):
        lines += ["", "## The shot with every AOV next to the beauty alone (each example, same "
                  "run)", "",
                  "| example | figure | beauty ms/frame | every AOV ms/frame | ratio (wall) | "
                  "ratio (CPU) | goal |", "|---|---|---:|---:|---:|---:|---|"]
        for r in report["aovs"]:
            goal = f"≤ {GOAL_AOVS:g}× " + {True: "met", False: "NOT met", None: "n/a"}[r["goal_met"]]
            cpu = f"{r['cpu_ratio']:.2f}×" if r["cpu_ratio"] else ""
            lines.append(f"| {r['example']} | {r['what']} | {fmt(r['none_ms'], 2)} | "
                         f"{fmt(r['all_ms'], 2)} | {fmt(r['ratio'], 2)}{'×' if r['ratio'] else ''} "
                         f"| {cpu} | {goal} |")
    if report["notes"]:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in report["notes"]]
    return "\n".join(lines) + "\n"


def machine():
    cpu = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpus": os.cpu_count(), "cpu": cpu,
            "load_before": " ".join(f"{x:.2f}" for x in os.getloadavg())}


def git_commit():
    try:
        return subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"],
                              stdout=subprocess.PIPE, text=True).stdout.strip() or "unknown"
    except OSError:
        return "unknown"


def main():
    args = parse_args()
    reps = max(3, args.repetitions)
    frames = 3 if args.quick else 24        # whole-process frames (the example range is 24)
    bench_frames = 3 if args.quick else 12  # in-process frames per repetition
    cycles_frames = 3 if args.quick else 5  # 1-spp Cycles renders per case (median of them)
    converged_frames = 1 if args.quick else 2  # converged (16-64 spp) renders per case
    os.makedirs(args.results, exist_ok=True)
    report = {"date": datetime.datetime.now().isoformat(timespec="seconds"),
              "commit": git_commit(), "machine": machine(), "quick": args.quick,
              "repetitions": reps, "notes": []}

    report["effects"] = {}
    # --only=wake or --only=longshore: that effect and its baseline alone.
    picked = [v for v in VS_OCEAN if args.only is not None and
              (args.only in v["name"] or v["name"] in args.only)]
    aovs_only = args.only is not None and "aovs" in args.only
    if not picked and not aovs_only:
        only = [f"--only={args.only}"] if args.only else []
        skip = "|".join([v["name"] for v in VS_OCEAN] + ["_shot/aovs"])
        effects, notes = run_effects(args.build_dir, bench_frames, reps, args.results,
                                     extra=only + [f"--benchmark_filter=-({skip})"])
        report["effects"] = effects
        report["notes"] += notes
    if args.only is None or aovs_only:
        effects, notes = run_effects(args.build_dir, bench_frames, reps, args.results,
                                     extra=["--only=_shot/aovs",
                                            "--benchmark_enable_random_interleaving=true"],
                                     out_name="celwater_bench_aovs.json")
        report["effects"].update(effects)
        report["notes"] += notes
    # Each effect and its ocean baseline in one invocation of their own, repetitions in random
    # order, so that a change of the machine's load hits both alike.
    for spec in (picked if picked else (VS_OCEAN if args.only is None else [])):
        effects, notes = run_effects(args.build_dir, bench_frames, reps, args.results,
                                     extra=[f"--only={spec['name']}",
                                            "--benchmark_enable_random_interleaving=true"],
                                     out_name=f"celwater_bench_{spec['name']}.json")
        report["effects"].update(effects)
        report["notes"] += notes

    celwater = os.path.join(args.build_dir, "bin", "celwater")
    cases = []
    if not os.access(celwater, os.X_OK):
        report["notes"].append("celwater binary not built: no whole-process figures")
    else:
        for n in (256, 1024):
            sets = [f"params.grid={n}", f"output.resolution={n}"]
            cases.append(celwater_case(celwater, OCEAN_JOB, sets, frames,
                                       f"ocean_all/grid:{n}"))
            cases.append(celwater_case(celwater, OCEAN_JOB, sets, frames,
                                       f"ocean_textures/grid:{n}", write=["textures"]))
        # What the Blender USD peer writes, alone: the animated mesh.
        cases.append(celwater_case(celwater, OCEAN_JOB, ["params.grid=1024",
                                                         "output.resolution=1024"], frames,
                                   "ocean_usd/grid:1024", write=["usd"]))
        if os.path.exists(CAUSTICS_JOB):
            cases.append(celwater_case(celwater, CAUSTICS_JOB,
                                       ["params.cells=100", "output.resolution=2048"], frames,
                                       "caustics_textures_2048/cells:100", write=["textures"]))
            # The example job as it stands: 1024² maps, 1920x1080 shot, every output.
            cases.append(celwater_case(celwater, CAUSTICS_JOB, ["params.cells=100"], frames,
                                       "caustics_all_1024/cells:100"))
            # Only what the Cycles peer writes: the 1920x1080 shot as one EXR a frame.
            cases.append(celwater_case(celwater, CAUSTICS_JOB, ["params.cells=100"], frames,
                                       "caustics_render_1920x1080/cells:100", write=["render"]))
        else:
            report["notes"].append("examples/caustics.json missing: no caustics process figure")
        for spec in VS_OCEAN:
            cases.append(celwater_case(celwater, spec["job"], spec["sets"], frames,
                                       f"{spec['name']}_all_2048", start=spec["start"]))
            cases.append(celwater_case(celwater, OCEAN_JOB, ocean_sets(spec), frames,
                                       base_label(spec, "all")))
        for name, job, start in AOV_EXAMPLES:
            if not os.path.exists(job):
                continue
            for aovs, value in (("none", "[]"), ("all", "all")):
                for what, write in (("render", ["render"]), ("all", None)):
                    cases.append(celwater_case(celwater, job, [f"output.render_aovs={value}"],
                                               frames, aov_label(name, what, aovs), write=write,
                                               start=start))
    if args.only is not None:
        cases = [c for c in cases if args.only in c["label"]]
    blender = shutil.which("blender") if args.with_blender and args.only is None else None
    if args.with_blender and not blender:
        report["notes"].append("--with-blender given but no blender on PATH")
    if blender:
        params = ocean_params()
        for res in (16, 32):
            cases.append(blender_bake_case(blender, res, frames, params))
    if args.with_blender and args.only is None:
        if have_bpy(sys.executable):
            cases.append(bpy_usd_export_case(sys.executable, 32, frames, ocean_params()))
        else:
            report["notes"].append("no bpy module in this Python: the Blender 4.4 ocean USD "
                                   "export peer was skipped (pip install bpy==4.4.0)")
    with tempfile.TemporaryDirectory(prefix="celwater-bench-") as tmp:
        timings = run_cases(cases, reps, tmp)
        report["process"] = {k: v for k, v in timings.items() if v["kind"] == "celwater"}
        report["peers"] = {k: v for k, v in timings.items() if v["kind"] == "blender"}
        if blender:
            report["peers"].update(cycles_cases(blender, cycles_frames, converged_frames, tmp))
    report["machine"]["load_after"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    report["ratios"] = comparisons(report["effects"], report["process"], report["peers"])
    report["vs_ocean"] = {spec["name"]: vs_ocean_rows(spec, report["effects"], report["process"])
                          for spec in VS_OCEAN}
    report["aovs"] = aov_rows(report["effects"], report["process"])

    with open(os.path.join(args.results, "latest.json"), "w") as f:
        json.dump(report, f, indent=2)
    text = markdown(report)
    with open(os.path.join(args.results, "latest.md"), "w") as f:
        f.write(text)
    print(text)


if __name__ == "__main__":
    main()
