"""parzsweep: RZSweep volume rendering under pluggable tile-scheduling policies.

render(scene, policy, threads, tiles, set={}) -> (image, run)
policies() -> list of dicts;  profile(scene) -> dict;  simulate(scene_or_profile, policies, threads, tiles) -> [run]
sweep(spec, out_dir, resume=False) -> [results.jsonl records];  read_image(path) -> array
defaults: the defaults every call shares with the CLI (policy, render_threads, tiles, simulate_threads, ...)
"""
import os as _os

# An installed wheel carries the OpenImageIO plugin beside the extension (python/backend):
# point the loader at it unless the caller named one
_plugin = _os.path.join(_os.path.dirname(__file__), "parz_image_oiio.so")
if _os.path.isfile(_plugin):
    _os.environ.setdefault("PARZ_IMAGE_PLUGIN", _plugin)

from ._parzsweep import __version__, defaults, policies, profile, read_image, render, simulate, sweep  # noqa: F401

__all__ = ["render", "policies", "profile", "simulate", "sweep", "read_image", "defaults", "__version__"]
