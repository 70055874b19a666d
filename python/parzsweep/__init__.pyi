# Type stubs of the parzsweep module (the pybind11 extension _parzsweep). tests/python/
# test_stubs.py holds them to the module: the same functions, the same parameters in the same
# order, and the same defaults wherever a default is written here (`...` where it depends on
# the machine, e.g. a thread per core).
from os import PathLike
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str
#: the defaults every call shares with the CLI: policy, render_threads, tiles,
#: simulate_threads, simulate_policies
defaults: dict[str, Any]

#: a scene file's path (or a volume file's: the scene `parzsweep scene VOLUME` prints), or a scene dict
Scene = Union[str, PathLike[str], Mapping[str, Any]]
#: a run record: what the CLI writes as run.json
Run = dict[str, Any]

def render(scene: Scene, policy: str = ..., threads: int = ..., tiles: str = "8x8",
           set: Mapping[str, Any] = {}, check: bool = True) -> tuple[npt.NDArray[np.float32], Run]:
    """Render a scene under a policy: (premultiplied RGBA float32 of shape (height, width, 4), run)."""
    ...

def policies() -> list[dict[str, Any]]:
    """Every registered policy: name, description, parameters, notes, whether it is the default."""
    ...

def profile(scene: Scene, set: Mapping[str, Any] = {}, sizes: Sequence[int] = [], repeat: int = 2) -> dict[str, Any]:
    """Measure a scene's cost profile on one thread (the profile dict, as `parzsweep profile` writes)."""
    ...

def simulate(scene_or_profile: Union[Scene, npt.ArrayLike, Sequence[Union[str, PathLike[str], Mapping[str, Any]]]],
             policies: Union[str, Sequence[Union[str, Mapping[str, Any]]]] = "all",
             threads: Sequence[int] = [1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024], tiles: str = "8x8", seed: int = 1,
             emulate: bool = False, scale: float = 20.0, set: Mapping[str, Any] = {}, frames: int = 1,
             jitter: float = 0.0, runs: int = 1, accept_model_error: bool = False, synchronisation: str = "machine",
             task_cost_us: float = -1.0) -> list[Run]:
    """Simulate policies at many worker counts on a profile, a scene, a per-pixel cost image
    (a 2-D array of seconds) or a sequence of profiles; the run dicts `parzsweep simulate` writes."""
    ...

def sweep(spec: Union[str, PathLike[str], Mapping[str, Any]], out_dir: Union[str, PathLike[str]],
          resume: bool = False) -> list[dict[str, Any]]:
    """Run a sweep spec into out_dir; the results.jsonl records."""
    ...

def report(runs: Union[str, PathLike[str], Sequence[Union[str, PathLike[str], Mapping[str, Any]]]],
           out: Optional[Union[str, PathLike[str]]] = None, trace: Optional[Union[str, PathLike[str]]] = None,
           gantt: Sequence[str] = [], max_gantt: int = 24, title: str = "parzsweep load-balance report",
           image: Optional[Union[str, PathLike[str]]] = None) -> Optional[str]:
    """The HTML report of runs (paths, a directory, a sweep's output, or run dicts): written to
    `out`, or returned as a string when out is None; `trace` writes the Chrome trace too."""
    ...

def read_image(path: Union[str, PathLike[str]]) -> npt.NDArray[np.float32]:
    """Read an image (EXR, PNG, ...) as float32 of shape (height, width, 4)."""
    ...
