"""Render a few frames of a job, open the stage with usd-core and print the water's extent per
frame.

    python examples/python/render_and_inspect.py examples/ocean.json out/inspect 1001-1004"""
import sys

import celwater


def main(job_file, out, frames="1001-1004"):
    job = celwater.Job.load(job_file)
    job.set("output.usd_mode", "single")

    def progress(frame, done, total):
        print(f"frame {frame} done ({done}/{total})")

    summary = celwater.render(job, out, frames=frames, progress=progress)
    print(f"{summary.rendered} frames, {summary.files} files, {summary.bytes / 1e6:.1f} MB "
          f"in {summary.seconds:.1f} s")

    from pxr import Usd, UsdGeom  # usd-core: a reader of its own
    stage = Usd.Stage.Open(str(summary.out / f"{summary.job_name}.usda"))
    # The water's own mesh (not the prototype its tiled copies instance).
    water = next(p for p in stage.Traverse()
                 if p.IsA(UsdGeom.Mesh) and p.GetName() == "WaterSurface" and "Prototypes" not in str(p.GetPath()))
    points = UsdGeom.Mesh(water).GetPointsAttr()
    for t in points.GetTimeSamples():
        p = points.Get(t)
        lo = [min(v[i] for v in p) for i in range(3)]
        hi = [max(v[i] for v in p) for i in range(3)]
        print(f"{water.GetPath()} frame {t:g}: x {lo[0]:.2f}..{hi[0]:.2f} y {lo[1]:.3f}..{hi[1]:.3f} "
              f"z {lo[2]:.2f}..{hi[2]:.2f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:4]))
