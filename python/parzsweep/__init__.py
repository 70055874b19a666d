"""parzsweep: RZSweep volume rendering under pluggable tile-scheduling policies.

render(scene, policy, threads, tiles, set={}) -> (image, run)
policies() -> list of dicts;  profile(scene) -> dict;  simulate(scene_or_profile, policies, threads, tiles) -> [run]
sweep(spec, out_dir, resume=False) -> [results.jsonl records];  report(runs, out=None) -> html;  read_image(path) -> array
defaults: the defaults every call shares with the CLI (policy, render_threads, tiles, simulate_threads, ...)
"""
import os as _os

# The OpenImageIO plugin: beside the extension in a wheel (python/backend), or in
# PREFIX/lib/parzsweep for an install under PREFIX/lib/python3/dist-packages (cmake --install,
# the Debian package). Point the loader at it unless the caller named one.
for _plugin in (_os.path.join(_os.path.dirname(__file__), "parz_image_oiio.so"),
                _os.path.join(_os.path.dirname(__file__), "..", "..", "..", "parzsweep", "parz_image_oiio.so")):
    if _os.path.isfile(_plugin):
        _os.environ.setdefault("PARZ_IMAGE_PLUGIN", _os.path.normpath(_plugin))
        break

from ._parzsweep import __version__, defaults, policies, profile, read_image, render, report, simulate, sweep  # noqa: F401

__all__ = ["render", "policies", "profile", "simulate", "sweep", "report", "read_image", "defaults", "__version__"]
