"""Evaluate one frame of the wake in memory and save its foam mask as a PNG (Pillow): no files
are written but the picture. The arrays are the frame's own memory (NumPy views, no copy).

    python examples/python/evaluate_to_numpy.py examples/wake.json 1010 wake_foam.png"""
import sys

import numpy as np
from PIL import Image

import celwater


def main(job_file, frame, png):
    job = celwater.Job.load(job_file)
    job.set("output.resolution", 512)
    data = celwater.evaluate(job, int(frame))
    layer = data.layers["wake"]
    foam = layer.pixels[:, :, layer.channels.index("foam")]   # (H, W) float32, 0..1
    Image.fromarray((np.clip(foam, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8), mode="L").save(png)
    ship = next(p for p in data.props if p.path == "Ship")
    print(f"frame {data.frame:g}: foam covers {float((foam > 0.5).mean()) * 100:.1f} % of the "
          f"{layer.pixels.shape[1]}x{layer.pixels.shape[0]} map around the ship at "
          f"x {ship.translate[0]:.1f} m, z {ship.translate[2]:.1f} m -> {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:4]))
