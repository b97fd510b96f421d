"""celwater: procedural cel-look water as production caches (USD, EXR, OpenVDB), in Python.

The same C++ core as the `celwater` command (the effects, the job reader, the writers), called in
process: the same files, byte for byte, and the same messages.

    import celwater
    job = celwater.Job.load("examples/ocean.json")
    job.set("params.grid", 512)                  # the command's --set
    job.validate()                               # raises celwater.JobError
    summary = celwater.render(job, "out/ocean", frames="1001-1010", progress=print)
    frame = celwater.evaluate(job, 1001)         # NumPy views of one frame in memory
    template = celwater.farm(job, chunk=8, out="/shared/out/ocean")   # OpenJD, as a dict
    celwater.effects()                           # every effect with its parameters
"""
from ._types import (Camera, Frame, HeightField, JobError, Layer, Light, Mesh, Placement, Prop,
                     RenderError, RenderSummary)
from ._celwater import Job, effects, evaluate, farm, render, version

__version__ = version()

__all__ = ["Job", "render", "evaluate", "farm", "effects", "version", "JobError", "RenderError",
           "RenderSummary", "Frame", "Mesh", "Layer", "Placement", "HeightField", "Camera", "Prop",
           "Light"]
