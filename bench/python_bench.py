"""The Python module against the command and the C++ core, measured in one run (issue 22):

1. render: `celwater render JOB` and a Python process running celwater.render(JOB) on the same
   job and frames, whole-process wall time (interpreter start, imports and the package's
   libraries included), in pairs taken in turn (command first, then Python first), fresh output
   folders. Goal: Python within 3 % of the command.
2. evaluate: celwater.evaluate(job, frame) of a grid-512 ocean (512² maps) in a loop that keeps
   the previous frame while it evaluates the next, against celwater_bench's in-process
   ocean_eval/grid:512 (Effect::evaluateInto into reused buffers, no Python), repetitions in turn.
   Goal: within 5 %.

    .venv/bin/python bench/python_bench.py [--build-dir build] [--pairs 5] [--frames 1001-1008]

Needs the package installed (scripts/build-python.sh) and celwater_bench built (bench/run.sh).
Prints a table; --json FILE writes the figures."""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

RENDER = """
import sys, celwater
celwater.render(celwater.Job.load(sys.argv[1]), sys.argv[2], frames=sys.argv[3])
"""

EVALUATE = """
import json, sys, time, celwater
job = celwater.Job.load(sys.argv[1])
for s in sys.argv[4:]:
    key, value = s.split("=", 1)
    job.set(key, json.loads(value))
frames = list(range(job.get("frames.start"), job.get("frames.end") + 1))
frame = celwater.evaluate(job, frames[0])        # warm-up: set-up and first-touch
reps, calls = int(sys.argv[2]), int(sys.argv[3])
out = []
for r in range(reps):
    t = time.perf_counter()
    for i in range(calls):
        frame = celwater.evaluate(job, frames[i % len(frames)])
    out.append((time.perf_counter() - t) / calls * 1e3)
print(json.dumps(out))
"""


def wall(cmd):
    """Wall seconds and CPU seconds (user + system) of one whole process."""
    before = os.times()
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    seconds = time.perf_counter() - t
    after = os.times()
    cpu = after.children_user - before.children_user + after.children_system - before.children_system
    return seconds, cpu


def render_pairs(build, job, frames, pairs):
    cli = [os.path.join(build, "bin", "celwater"), "render", job, "--frames", frames, "-q", "--out"]
    py = [sys.executable, "-c", RENDER, job]
    times = {"command": [], "python": [], "command_cpu": [], "python_cpu": []}
    with tempfile.TemporaryDirectory(prefix="celwater-pybench-") as tmp:
        def one(kind, n):
            out = os.path.join(tmp, f"{kind}{n}")
            seconds, cpu = wall(cli + [out] if kind == "command" else py + [out, frames])
            times[kind].append(seconds)
            times[kind + "_cpu"].append(cpu)
            shutil.rmtree(out)
        for n in range(pairs):
            for kind in (("command", "python") if n % 2 == 0 else ("python", "command")):
                one(kind, n)
    return times


def cxx_evaluate(build, frames_per_rep):
    exe = os.path.join(build, "bin", "celwater_bench")
    r = subprocess.run([exe, "--only=ocean_eval/grid:512", f"--frames={frames_per_rep}",
                        "--benchmark_format=json"],
                       check=True, capture_output=True, text=True)
    runs = [b for b in json.loads(r.stdout)["benchmarks"] if b.get("run_type", "iteration") == "iteration"]
    unit = {"ms": 1.0, "us": 1e-3, "ns": 1e-6}[runs[0]["time_unit"]]
    return runs[0]["real_time"] * unit


def evaluate_pairs(build, pairs, calls):
    sets = ["params.grid=512", "output.resolution=512"]
    times = {"C++": [], "python": []}
    for n in range(pairs):
        order = ("C++", "python") if n % 2 == 0 else ("python", "C++")
        for kind in order:
            if kind == "C++":
                times[kind].append(cxx_evaluate(build, calls))
            else:
                r = subprocess.run([sys.executable, "-c", EVALUATE, os.path.join(ROOT, "examples", "ocean.json"),
                                    "1", str(calls), *sets], check=True, capture_output=True, text=True)
                times[kind].extend(json.loads(r.stdout))
    return times


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build"))
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--frames", default="1001-1008", help="frames of examples/ocean.json to render")
    ap.add_argument("--calls", type=int, default=24, help="evaluate() calls per repetition")
    ap.add_argument("--json")
    a = ap.parse_args()
    job = os.path.join(ROOT, "examples", "ocean.json")
    rt = render_pairs(a.build_dir, job, a.frames, a.pairs)
    et = evaluate_pairs(a.build_dir, a.pairs, a.calls)
    med = statistics.median
    # The machine's load drifts (other work on its cores): each pair's ratio, taken close in
    # time, and their median, say more than a ratio of medians.
    render_ratios = [p / c for p, c in zip(rt["python"], rt["command"])]
    render_cpu_ratios = [p / c for p, c in zip(rt["python_cpu"], rt["command_cpu"])]
    eval_ratios = [p / c for p, c in zip(et["python"], et["C++"])]
    report = {
        "render": {"job": "examples/ocean.json", "frames": a.frames, "pairs": a.pairs, "seconds": rt,
                   "median_command_s": med(rt["command"]), "median_python_s": med(rt["python"]),
                   "pair_ratios": render_ratios, "ratio": med(render_ratios), "goal": 1.03,
                   "median_command_cpu_s": med(rt["command_cpu"]), "median_python_cpu_s": med(rt["python_cpu"]),
                   "cpu_pair_ratios": render_cpu_ratios, "cpu_ratio": med(render_cpu_ratios)},
        "evaluate": {"case": "ocean grid 512, maps 512²", "calls": a.calls, "pairs": a.pairs, "ms": et,
                     "median_cxx_ms": med(et["C++"]), "median_python_ms": med(et["python"]),
                     "pair_ratios": eval_ratios, "ratio": med(eval_ratios), "goal": 1.05},
    }
    r, e = report["render"], report["evaluate"]
    print(f"render {r['job']} --frames {r['frames']} ({a.pairs} pairs, whole process, medians): "
          f"command {r['median_command_s']:.2f} s, python {r['median_python_s']:.2f} s, "
          f"median of the pairs' ratios {r['ratio']:.3f} (goal <= {r['goal']}); CPU (user + system) "
          f"command {r['median_command_cpu_s']:.2f} s, python {r['median_python_cpu_s']:.2f} s, "
          f"pairs' ratio {r['cpu_ratio']:.3f}")
    print(f"evaluate {e['case']} ({a.pairs} x {a.calls} calls, medians): C++ {e['median_cxx_ms']:.1f} ms, "
          f"python {e['median_python_ms']:.1f} ms, median of the pairs' ratios {e['ratio']:.3f} "
          f"(goal <= {e['goal']})")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=2)


if __name__ == "__main__":
    main()
