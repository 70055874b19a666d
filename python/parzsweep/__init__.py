"""parzsweep: RZSweep volume rendering under pluggable tile-scheduling policies.

render(scene, policy, threads, tiles, set={}) -> (image, run)
policies() -> list of dicts;  profile(scene) -> dict;  simulate(scene_or_profile, policies, threads, tiles) -> [run]
sweep(spec, out_dir, resume=False) -> [results.jsonl records];  read_image(path) -> array
defaults: the defaults every call shares with the CLI (policy, render_threads, tiles, simulate_threads, ...)
"""
from ._parzsweep import __version__, defaults, policies, profile, read_image, render, simulate, sweep  # noqa: F401

__all__ = ["render", "policies", "profile", "simulate", "sweep", "read_image", "defaults", "__version__"]
