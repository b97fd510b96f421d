#!/usr/bin/env python3
"""Farm scale in one run: what a farm task costs against the job's length, the per-task overhead
and the per-frame cost inside a task, where start-up goes, and the Finish step of a long job.

    .venv/bin/python bench/farm_bench.py [--build build] [--grid 256] [--repeat 3] [--finish-frames 2000]

1. A 2-frame chunk (--usd-mode clips --frames 1011-1012) of examples/ocean.json made 24, 480 and
   4,800 frames long (frames.end): the goal is a flat line (480 within 1.1x of 24).
2. Chunks of 1, 2, 4 and 8 frames of the 24-frame job: a line fit gives the per-task overhead
   (intercept) and the per-frame cost (slope); `-v`'s start-up line says where the overhead goes.
3. `celwater farm` of a 10,000-frame job, and the Finish step (`celwater farm --finish`: verify
   every file, write the stage and manifest.json) over --finish-frames frames rendered small.
Times are wall-clock medians of --repeat runs, each into a fresh folder.
"""
import argparse
import json
import os
import pathlib
import re
import shutil
import statistics
import subprocess
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default="build")
    ap.add_argument("--grid", type=int, default=256)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--finish-frames", type=int, default=2000)
    a = ap.parse_args()
    celwater = (ROOT / a.build / "bin" / "celwater").resolve()
    env = {k: v for k, v in os.environ.items() if k not in ("OCIO", "CELWATER_PLUGIN_PATH")}
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="celwater-farm-bench-"))
    base = json.loads((ROOT / "examples" / "ocean.json").read_text())
    base["params"]["grid"] = a.grid

    def job(end, **output):
        j = json.loads(json.dumps(base))
        j["frames"]["end"] = end
        j["output"].update(output)
        p = tmp / f"job-{end}-{len(output)}.json"
        p.write_text(json.dumps(j))
        return p

    def timed(args, out):
        shutil.rmtree(out, ignore_errors=True)
        t = time.perf_counter()
        r = subprocess.run([str(celwater), *map(str, args)], capture_output=True, text=True, env=env)
        dt = time.perf_counter() - t
        if r.returncode != 0:
            raise SystemExit(f"failed: {args}\n{r.stderr}")
        return dt, r.stderr

    def median(args):
        runs = [timed(args, tmp / "out")[0] for _ in range(a.repeat)]
        return statistics.median(runs)

    print(f"celwater farm benchmark: examples/ocean.json, grid {a.grid}, {os.cpu_count()} cores, "
          f"median of {a.repeat}")
    print("\n1. A 2-frame chunk (1011-1012, clips) against the job's length")
    chunk = {}
    for frames in (24, 480, 4800):
        chunk[frames] = median(["render", job(1000 + frames), "--out", tmp / "out", "--usd-mode", "clips",
                                "--frames", "1011-1012", "-q"])
        print(f"   {frames:5d}-frame job: {chunk[frames]:.2f} s  ({chunk[frames] / chunk[24]:.2f}x the 24-frame job's)")

    print("\n2. Chunk size: per-task overhead and per-frame cost (24-frame job)")
    j24 = job(1024)
    sizes = [1, 2, 4, 8]
    costs = [median(["render", j24, "--out", tmp / "out", "--usd-mode", "clips", "--frames",
                     f"1001-{1000 + n}", "-q"]) for n in sizes]
    mx, my = statistics.mean(sizes), statistics.mean(costs)
    slope = sum((x - mx) * (y - my) for x, y in zip(sizes, costs)) / sum((x - mx) ** 2 for x in sizes)
    icpt = my - slope * mx
    for n, c in zip(sizes, costs):
        print(f"   {n} frames: {c:.2f} s")
    print(f"   fit: per-task overhead {icpt:.2f} s, per frame {slope:.3f} s "
          f"(a task of N frames ~ {icpt:.2f} + {slope:.3f} N s)")
    _, err = timed(["render", j24, "--out", tmp / "out", "--usd-mode", "clips", "--frames", "1001", "-v",
                    "--threads", "1"], tmp / "out")
    m = re.search(r"start-up: .*", err)
    print("   " + (m.group(0) if m else "(no start-up line)"))
    m = re.search(r"frame 1001: .*", err)
    print("   " + (m.group(0) if m else ""))
    t = time.perf_counter()
    subprocess.run([str(celwater), "--version"], capture_output=True, env=env)
    print(f"   process with no job (celwater --version): {time.perf_counter() - t:.3f} s")
    t = time.perf_counter()
    subprocess.run([str(celwater), "validate", j24, "-q"], capture_output=True, env=env)
    print(f"   celwater validate (job, plugin, colour config, effect set-up): {time.perf_counter() - t:.3f} s")

    print("\n3. A 10,000-frame job")
    j10k = job(11000)
    dt, err = timed(["farm", j10k, "--out", tmp / "out", "--chunk", "8"], tmp / "out")
    print(f"   celwater farm: {dt:.2f} s ({err.strip().splitlines()[-1] if err.strip() else ''})")
    n = a.finish_frames
    small = job(1000 + n, resolution=16, render_resolution=[16, 16], write=["usd"])
    small_job = json.loads(small.read_text())
    small_job["params"]["grid"] = 64
    small.write_text(json.dumps(small_job))
    out = tmp / "finish"
    shutil.rmtree(out, ignore_errors=True)
    t = time.perf_counter()
    # All frames but the last, then the last as its own task (the one that completes the job).
    subprocess.run([str(celwater), "render", small, "--out", out, "--usd-mode", "clips", "--frames",
                    f"1001-{999 + n}", "-q"], check=True, env=env)
    render_s = time.perf_counter() - t
    t = time.perf_counter()
    subprocess.run([str(celwater), "render", small, "--out", out, "--usd-mode", "clips", "--frames",
                    str(1000 + n), "-q"], check=True, env=env)
    last = time.perf_counter() - t
    t = time.perf_counter()
    subprocess.run([str(celwater), "farm", small, "--out", out, "--finish", "-q"], check=True, env=env)
    fin = time.perf_counter() - t
    sizes = {p.name: p.stat().st_size for p in (out / "layers").glob("*.usda")}
    sizes["ocean.usda (root)"] = (out / "ocean.usda").stat().st_size
    print(f"   {n} frames rendered small in {render_s:.1f} s; the last task (1 frame + stage + manifest "
          f"from {n} records): {last:.2f} s; Finish (verify every file, nothing to write): {fin:.2f} s")
    print(f"   layer sizes: " + ", ".join(f"{k} {v / 1024:.0f} KiB" for k, v in sorted(sizes.items())))
    print(f"   manifest.json: {(out / 'manifest.json').stat().st_size / 1024:.0f} KiB")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
