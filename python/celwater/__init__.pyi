# Type stubs of the celwater package (the compiled module celwater._celwater and celwater._types).
import os
from typing import Any, Callable, Dict, Iterable, List, Optional, Union

from ._types import (Camera as Camera, Frame as Frame, HeightField as HeightField, JobError as JobError,
                     Layer as Layer, Light as Light, Mesh as Mesh, Placement as Placement, Prop as Prop,
                     RenderError as RenderError, RenderSummary as RenderSummary)

__version__: str

PathLike = Union[str, os.PathLike]
FrameSpec = Union[None, str, int, Iterable[int]]
JsonValue = Any

class Job:
    """A celwater job: one shot of one effect, as a job file describes it."""
    @staticmethod
    def load(path: PathLike) -> Job:
        """Reads a job file (JSON) as `celwater render JOB` reads it."""
    @staticmethod
    def from_dict(document: Dict[str, JsonValue], base_dir: Optional[PathLike] = ...) -> Job:
        """A job from a dict holding what a job file holds."""
    def to_dict(self) -> Dict[str, JsonValue]:
        """The job as given (after set()), without defaults."""
    def save(self, path: PathLike) -> None:
        """Writes the job as a job file; the job is then that file's."""
    def set(self, key: str, value: JsonValue) -> None:
        """Sets one value by its dotted path, as the command's --set does."""
    def get(self, key: str) -> JsonValue:
        """The value at a dotted path, with the schema's default applied."""
    def validate(self) -> None:
        """Checks the job as `celwater validate` does; raises JobError."""
    @property
    def label(self) -> str: ...
    @property
    def file(self) -> Optional[str]: ...
    @property
    def base_dir(self) -> os.PathLike: ...
    @property
    def overrides(self) -> List[str]: ...
    ocio_config: str

def render(job: Job, out: PathLike, frames: FrameSpec = ..., threads: Optional[int] = ..., resume: bool = ...,
           usd_mode: Optional[str] = ..., progress: Optional[Callable[[int, int, int], Any]] = ...) -> RenderSummary:
    """Renders the job into `out`: the files `celwater render` writes, byte for byte."""

def evaluate(job: Job, frame: float, shot: bool = ...) -> Frame:
    """One frame in memory: NumPy views of the frame's own buffers."""

def farm(job: Job, chunk: int, out: PathLike, frames: FrameSpec = ..., celwater: str = ...) -> Dict[str, Any]:
    """The job's Open Job Description template, as a dict (what `celwater farm` prints)."""

def effects() -> List[Dict[str, Any]]:
    """Every installed effect with its name, version, summary, schema and parameters."""

def version() -> str:
    """celwater's version."""
