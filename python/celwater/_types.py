"""What celwater's functions return and raise (re-exported by the package)."""
from __future__ import annotations

import dataclasses
import pathlib
from typing import TYPE_CHECKING, Dict, List, Optional, Tuple

if TYPE_CHECKING:  # NumPy is imported by the first evaluate(), not by `import celwater`
    import numpy as np


class JobError(ValueError):
    """Bad input, as `celwater` reports it with exit code 2 (nothing is written).

    str() is the command's message (one line per problem, after the job's file); .problems the
    (JSON path, expected, found) of each problem, in the same order; .lines the lines."""

    def __init__(self, message: str, problems: List[Tuple[str, str, str]], lines: List[str]):
        super().__init__(message)
        self.problems = [tuple(p) for p in problems]
        self.lines = list(lines)

    def __str__(self) -> str:
        return self.args[0]


class RenderError(RuntimeError):
    """A failure while rendering (the command's exit code 1): the frames finished before it are
    kept, and render(..., resume=True) continues once the cause is fixed.

    .frame is the frame that failed (None when the failure is not a frame's), .cause what failed
    in its own words (the effect's or the writer's exception, also chained as __cause__),
    .frames_kept the frames finished before it, .hint what to do."""

    def __init__(self, message: str, frame: Optional[int] = None, cause: str = "", frames_kept: int = 0,
                 hint: str = ""):
        super().__init__(message)
        self.frame = frame
        self.cause = cause or message
        self.frames_kept = frames_kept
        self.hint = hint
        if self.cause != message:
            self.__cause__ = RuntimeError(self.cause)


@dataclasses.dataclass(frozen=True)
class RenderSummary:
    """What render() did. status: "complete" (every frame of the run written, and the stage and
    manifest), or "pending" (clips mode: the stage waits for other tasks' frames; pending_note says
    how to finish). stage_seconds: seconds per stage summed over the frames rendered ("evaluate",
    "textures", "vdb", "render", "render exr", "preview", "usd", "record"), and "start-up", "stage and
    manifest"."""
    status: str
    job_name: str
    out: pathlib.Path
    frames: List[int]
    rendered: int
    skipped: int
    files: int
    bytes: int
    seconds: float
    stage_seconds: Dict[str, float]
    pending_note: str


@dataclasses.dataclass(frozen=True, eq=False)
class Mesh:
    """A grid mesh on the water plane (Y up, meters): vertex (i, j) is points[j * nu + i]. points,
    normals, velocities (m/s), accelerations (m/s², may be empty): (N, 3) float32; st: (N, 2)
    float32 texture coordinates. face_vertex_counts / face_vertex_indices: int32, as the USD stage
    authors them. The float arrays are views of the frame's memory."""
    nu: int
    nv: int
    points: np.ndarray
    normals: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    st: np.ndarray
    face_vertex_counts: np.ndarray
    face_vertex_indices: np.ndarray


@dataclasses.dataclass(frozen=True)
class Placement:
    """Where a layer lies on its mesh (UsdTransform2d: scale, then rotation in degrees, then
    translation, applied to st)."""
    scale: Tuple[float, float]
    rotation: float
    translation: Tuple[float, float]


@dataclasses.dataclass(frozen=True, eq=False)
class Layer:
    """One texture map (textures/<name>.####.exr): pixels (H, W, C) float32, row 0 the top,
    channels named in `channels`. Colour channels (has_color) are scene-linear in the working space;
    the others are data. The EXR stores half floats except float_channels."""
    name: str
    pixels: Optional[np.ndarray]
    channels: List[str]
    has_color: bool
    material_input: str
    float_channels: List[str]
    repeat: bool
    target: str
    placement: Placement


@dataclasses.dataclass(frozen=True, eq=False)
class HeightField:
    """A height field (vdb/<...>.####.vdb grid `name`): values (nz, nx) float32; sample (i, k) at
    world (origin[0] + i * voxel_size, 0, origin[1] + k * voxel_size), meters."""
    name: str
    values: np.ndarray
    voxel_size: float
    origin: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class Camera:
    """The shot camera: translate (3, float64, m), rotate_xyz (3, float32, degrees; XformCommonAPI
    order), lens and film back in mm, focus distance and clipping range in meters."""
    translate: np.ndarray
    rotate_xyz: np.ndarray
    focal_length: float
    horizontal_aperture: float
    vertical_aperture: float
    focus_distance: float
    f_stop: float
    clipping_range: Tuple[float, float]


@dataclasses.dataclass(frozen=True, eq=False)
class Prop:
    """An asset moved every frame (/World/<path> in the stage): its transform this frame."""
    path: str
    asset: str
    translate: np.ndarray
    rotate_xyz: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class Light:
    """A distant light (the sun): transform, colour (working space, linear), intensity, angle."""
    name: str
    translate: np.ndarray
    rotate_xyz: np.ndarray
    color: np.ndarray
    intensity: float
    angle: float


@dataclasses.dataclass(frozen=True, eq=False)
class Frame:
    """One evaluated frame (evaluate()). layers and fields by name; meshes: the static scene meshes
    (e.g. the beach) by name; render: the shot (H, W, C) when evaluated with shot=True, its
    channels named in render_channels (R, G, B, A, then the job's AOVs: Z, N.X, ...)."""
    frame: float
    surface: Optional[Mesh]
    surface_repeat: int
    layers: Dict[str, Layer]
    fields: Dict[str, HeightField]
    camera: Camera
    props: List[Prop]
    lights: List[Light]
    meshes: Dict[str, Mesh]
    render: Optional[np.ndarray]
    render_channels: List[str]
