"""parzsweep: RZSweep volume rendering under pluggable tile-scheduling policies.

render(scene, policy="fifo", threads=2, tiles="8x8", set={}) -> (image, run)
policies() -> list of dicts;  profile(scene) -> dict;  simulate(scene_or_profile, policies, threads, tiles) -> [run]
sweep(spec, out_dir, resume=False) -> [results.jsonl records];  read_image(path) -> array
"""
from ._parzsweep import __version__, policies, profile, read_image, render, simulate, sweep  # noqa: F401

__all__ = ["render", "policies", "profile", "simulate", "sweep", "read_image", "__version__"]
