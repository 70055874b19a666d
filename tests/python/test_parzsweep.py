"""The Python binding only (every behaviour is tested in C++): the module's results equal the
CLI's for the same run, errors raise with the CLI's messages, the GIL is released while
rendering, and simulate / profile / sweep return what the CLI writes."""
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import parzsweep

CLI = os.environ["PARZSWEEP_CLI"]
SOURCE = os.environ["PARZ_SOURCE_DIR"]
SCENE = {"volume": {"generator": "marschner-lobb", "size": [24, 24, 24]},
         "transfer_function": {"preset": "threshold", "threshold": 0.3, "max_opacity": 0.6},
         "camera": {"azimuth": 30, "elevation": 20},
         "image": {"width": 64, "height": 48}}


def cli(*args):
    return subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)


@pytest.fixture
def scene_file(tmp_path):
    p = tmp_path / "scene.json"
    p.write_text(json.dumps(SCENE))
    return p


def test_render_equals_the_cli(scene_file, tmp_path):
    r = cli("render", scene_file, "--policy", "job-sharing:band_rows=1,min_rows=1", "--threads", 2, "--tiles", "4x4",
            "--out", tmp_path / "x.exr", "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    image, run = parzsweep.render(str(scene_file), policy="job-sharing:band_rows=1,min_rows=1", threads=2, tiles="4x4")
    assert image.dtype == np.float32 and image.shape == (48, 64, 4)
    exr = parzsweep.read_image(str(tmp_path / "x.exr"))
    assert np.array_equal(image.view(np.uint32), exr.view(np.uint32))  # the same bits
    cli_run = json.loads((tmp_path / "r.json").read_text())
    assert set(run) == set(cli_run)
    assert run["policy"] == "job-sharing" and run["threads"] == 2 and run["error"]["identical"]
    # a dict scene with overrides gives the same frame as the file
    image2, _ = parzsweep.render(SCENE, policy="fifo", threads=1, tiles="2x2", set={"camera.azimuth": 30})
    assert np.array_equal(image.view(np.uint32), image2.view(np.uint32))


def test_errors_raise_with_the_cli_messages(scene_file, tmp_path):
    with pytest.raises(ValueError, match="unknown policy 'fifoo'"):
        parzsweep.render(str(scene_file), policy="fifoo")
    with pytest.raises(ValueError, match="cannot open scene file"):
        parzsweep.render(str(tmp_path / "none.json"))
    bad = dict(SCENE, camera={"azimut": 3})
    with pytest.raises(ValueError, match="camera.azimut: unknown key"):
        parzsweep.render(bad)
    cli_err = cli("render", scene_file, "--set", "camera.zoom=-1").stderr
    with pytest.raises(ValueError) as e:
        parzsweep.render(str(scene_file), set={"camera.zoom": -1})
    assert str(e.value) in cli_err
    with pytest.raises(ValueError, match="unknown parameter 'quantm_ms'"):
        parzsweep.simulate(SCENE, policies=["timestamp-resplit:quantm_ms=5"], threads=[2])
    with pytest.raises(ValueError, match="not a parzsweep profile|cannot open"):
        parzsweep.simulate(str(scene_file) + ".missing")


def test_the_gil_is_released_while_rendering():
    big = dict(SCENE, image={"width": 384, "height": 384}, volume={"generator": "marschner-lobb", "size": [96, 96, 96]})
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    start = time.perf_counter()
    parzsweep.render(big, policy="fifo", threads=1, tiles="1x1", check=False)
    end = time.perf_counter()
    done.set()
    t.join()
    during = [x for x in ticks if start < x < end]
    # a held GIL would leave the counter thread still for the whole render
    assert end - start > 0.05, "render too quick to tell"
    assert len(during) >= 10, f"{len(during)} ticks in {end - start:.3f} s"


def test_the_defaults_are_the_clis():
    d = parzsweep.defaults
    # the Python signatures carry them (pybind11 writes each default into the docstring)
    assert f"policy: str = '{d['policy']}'" in parzsweep.render.__doc__
    assert f"threads: int = {d['render_threads']}" in parzsweep.render.__doc__
    assert f"tiles: str = '{d['tiles']}'" in parzsweep.render.__doc__
    assert f"tiles: str = '{d['tiles']}'" in parzsweep.simulate.__doc__
    assert d["simulate_threads"] == [2 ** k for k in range(11)]
    # and so does the CLI's help
    render_help = cli("render", "--help").stdout
    simulate_help = cli("simulate", "--help").stdout
    assert f"default {d['policy']})" in render_help
    assert f"(default {d['tiles']})" in render_help and f"(default {d['tiles']})" in simulate_help
    assert "(default " + ",".join(map(str, d["simulate_threads"])) + ")" in simulate_help
    assert f"default {d['render_threads']}, the cores" in render_help


def test_simulate_a_per_pixel_cost_image(tmp_path):
    costs = np.full((4, 4), 1e-3 / 4)
    costs[:2, :2] = 4e-3 / 4  # 2x2 tiles costing 4, 1, 1 and 1 ms, each task 0.5 ms more
    (fifo,) = parzsweep.simulate(costs, policies="fifo", threads=[2], tiles="2x2", task_cost_us=500)
    assert fifo["makespan_s"] == pytest.approx(4.5e-3)
    (static,) = parzsweep.simulate(costs, policies="static", threads=[2], tiles="2x2", task_cost_us=500)
    assert static["makespan_s"] == pytest.approx(6e-3)
    with pytest.raises(ValueError, match="2-D array"):
        parzsweep.simulate(np.zeros(4), policies="fifo", threads=[2])
    costs[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"pixel \(2, 1\)"):
        parzsweep.simulate(costs, policies="fifo", threads=[2])


def test_a_cost_image_saved_by_numpy_is_read_by_the_cli(tmp_path):
    # numpy.save's files, float32 in Fortran order and float64 big-endian, read by the CLI's
    # own .npy reader: the same schedule as the array handed to Python
    rng = np.random.default_rng(7)
    costs = rng.uniform(1e-6, 1e-4, size=(12, 20))
    (expected,) = parzsweep.simulate(costs.astype(np.float32).astype(np.float64), policies="fifo", threads=[3],
                                     tiles="4x3", task_cost_us=0)
    for name, array in (("f4-fortran.npy", np.asfortranarray(costs.astype(np.float32))),
                        ("f8-big.npy", costs.astype(np.float32).astype(">f8"))):
        np.save(tmp_path / name, array)
        out = tmp_path / name.replace(".npy", "")
        r = cli("simulate", "--cost-image", tmp_path / name, "--task-cost-us", 0, "--policies", "fifo", "--threads", 3,
                "--tiles", "4x3", "--out", out)
        assert r.returncode == 0, r.stderr
        run = json.loads((out / "fifo-3t.json").read_text())
        assert run["makespan_s"] == pytest.approx(expected["makespan_s"], rel=1e-12)
    np.save(tmp_path / "ints.npy", np.ones((4, 4), dtype=np.int32))
    r = cli("simulate", "--cost-image", tmp_path / "ints.npy", "--out", tmp_path / "x")
    assert r.returncode == 1 and "ints.npy: npy dtype '<i4'" in r.stderr


def test_render_writes_a_cost_image_numpy_loads(scene_file, tmp_path):
    r = cli("render", scene_file, "--threads", 2, "--tiles", "4x4", "--policy", "fifo", "--cost-image", tmp_path / "c.npy",
            "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    costs = np.load(tmp_path / "c.npy")
    run = json.loads((tmp_path / "r.json").read_text())
    assert costs.shape == (48, 64) and costs.dtype == np.float64 and (costs >= 0).all()
    tasks_s = sum(t["end_s"] - t["start_s"] for t in run["tasks"])
    assert costs.sum() == pytest.approx(tasks_s, rel=1e-9) == run["cost_image"]["total_s"]
    # and back through Python: one thread, the frame's tiling, no per-task cost: the tasks' sum
    (one,) = parzsweep.simulate(costs, policies="fifo", threads=[1], tiles="4x4", task_cost_us=0)
    assert one["makespan_s"] == pytest.approx(tasks_s, rel=1e-9)


def test_a_volume_file_renders_as_the_cli_renders_it(tmp_path):
    # a bare volume instead of a scene: the scene `parzsweep scene VOLUME` prints, in Python too
    z, y, x = np.mgrid[0:12, 0:12, 0:12]
    ball = ((x - 6) ** 2 + (y - 5) ** 2 + (z - 6) ** 2 < 16) * 180 + 20
    volume = tmp_path / "ball_12x12x12_uint8.raw"
    ball.astype(np.uint8).tofile(volume)
    printed = cli("scene", volume)
    assert printed.returncode == 0, printed.stderr
    scene = json.loads(printed.stdout)
    assert 20 < scene["transfer_function"]["threshold"] < 200  # Otsu's, between the two classes
    small = {"image.width": 32, "image.height": 24}
    image, run = parzsweep.render(str(volume), threads=1, set=small)
    again, _ = parzsweep.render(scene, threads=1, set=small)
    assert image.shape == (24, 32, 4) and image[..., 3].max() > 0 and np.array_equal(image, again)


def test_report_of_run_dicts_and_of_files(tmp_path):
    costs = np.full((16, 32), 1e-6)
    runs = parzsweep.simulate(costs, policies="fifo,job-sharing", threads=[1, 4], tiles="4x2", task_cost_us=0)
    page = parzsweep.report(runs, gantt=["policy=job-sharing"])
    assert page.startswith("<!DOCTYPE html>") and "Which policy wins where" in page
    assert "4 runs" in page and "shared by the charts of" in page
    # to a file, with the Chrome trace of the chosen runs, from a directory of run.json files
    (tmp_path / "runs").mkdir()
    for i, run in enumerate(runs):
        (tmp_path / "runs" / f"r{i}.json").write_text(json.dumps(run))
    assert parzsweep.report(tmp_path / "runs", out=tmp_path / "r.html", trace=tmp_path / "t.json",
                            gantt=["policy=fifo,P=4"]) is None
    assert "Which policy wins where" in (tmp_path / "r.html").read_text()
    assert json.loads((tmp_path / "t.json").read_text())["traceEvents"]
    with pytest.raises(ValueError, match="runs"):
        parzsweep.report(42)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no run.json records"):
        parzsweep.report(tmp_path / "empty", out=tmp_path / "n.html")
    assert not (tmp_path / "n.html").exists()


def test_policies_lists_the_registry():
    names = [p["name"] for p in parzsweep.policies()]
    # the CLI's table (docs/policies.md's) in the same order: one registry, the list written nowhere
    rows = [line.split("`")[1] for line in cli("policies", "--markdown").stdout.splitlines() if line.startswith("| `")]
    assert names == rows and len(names) >= 7
    ts = next(p for p in parzsweep.policies() if p["name"] == "timestamp-resplit")
    assert {q["name"] for q in ts["parameters"]} == {"quantum_ms", "min_rows", "band_rows", "ways"}


def test_profile_and_simulate_equal_the_cli(tmp_path):
    prof = parzsweep.profile(SCENE, repeat=1)
    assert prof["format"] == "parzsweep-profile"
    (tmp_path / "p.json").write_text(json.dumps(prof))
    runs = parzsweep.simulate(prof, policies=["fifo", "work-stealing"], threads=[1, 4, 256], tiles="8x8")
    assert [(r["policy"], r["threads"], r["mode"]) for r in runs] == [
        (p, n, "simulated") for p in ("fifo", "work-stealing") for n in (1, 4, 256)]
    r = cli("simulate", "--profile", tmp_path / "p.json", "--policies", "fifo,work-stealing", "--threads", "1,4,256",
            "--tiles", "8x8", "--out", tmp_path / "sim")
    assert r.returncode == 0, r.stderr
    for run in runs:  # virtual time is deterministic: the same makespans, to the bit
        f = tmp_path / "sim" / f"{run['policy'] + ('_grain_1' if run['policy'] == 'work-stealing' else '')}-{run['threads']}t.json"
        assert json.loads(f.read_text())["makespan_s"] == run["makespan_s"]
    from_file = parzsweep.simulate(str(tmp_path / "p.json"), policies="all", threads=[2])
    assert len(from_file) == len(parzsweep.policies())
    # jitter and several runs: the median run, every run's makespan, the same as the CLI's to the bit
    noisy = parzsweep.simulate(prof, policies=["timestamp-resplit"], threads=[8], tiles="8x8", jitter=0.05, runs=3)
    assert len(noisy[0]["runs_makespan_s"]) == 3
    assert noisy[0]["makespan_s"] == sorted(noisy[0]["runs_makespan_s"])[1]
    r = cli("simulate", "--profile", tmp_path / "p.json", "--policies", "timestamp-resplit", "--threads", "8",
            "--tiles", "8x8", "--jitter", "0.05", "--runs", "3", "--out", tmp_path / "noisy")
    assert r.returncode == 0, r.stderr
    (f,) = (tmp_path / "noisy").glob("*-8t.json")
    assert json.loads(f.read_text())["runs_makespan_s"] == noisy[0]["runs_makespan_s"]
    with pytest.raises(ValueError, match="jitter"):
        parzsweep.simulate(prof, threads=[2], jitter=1.5)


def test_simulate_refuses_a_model_past_its_goal_unless_accepted(monkeypatch):
    prof = parzsweep.profile(SCENE, repeat=1)
    prof["probes"]["time_s"] = [3 * t for t in prof["probes"]["time_s"]]  # no model comes within 66%
    monkeypatch.delenv("PARZSWEEP_ACCEPT_MODEL_ERROR", raising=False)  # the tests' environment accepts
    with pytest.raises(ValueError, match="held-out probes.*accept_model_error=True"):
        parzsweep.simulate(prof, policies="fifo", threads=[2])
    (run,) = parzsweep.simulate(prof, policies="fifo", threads=[2], accept_model_error=True)
    assert run["model"]["probe_score"] > 1


def test_simulate_a_sequence_of_profiles_equals_the_cli(tmp_path):
    views = [dict(SCENE, camera={"azimuth": a, "elevation": 20}) for a in (0, 90)]
    profs = [parzsweep.profile(v, repeat=1) for v in views]
    for i, p in enumerate(profs):
        (tmp_path / f"p{i}.json").write_text(json.dumps(p))
    runs = parzsweep.simulate(profs, policies=["previous-frame"], threads=[4], tiles="4x4", frames=2)
    assert len(runs) == 1 and [f["frame"] for f in runs[0]["sequence"]] == [0, 1]
    r = cli("simulate", "--profile", tmp_path / "p0.json", "--profile", tmp_path / "p1.json", "--frames", "2",
            "--policies", "previous-frame", "--threads", "4", "--tiles", "4x4", "--out", tmp_path / "seq")
    assert r.returncode == 0, r.stderr
    lines = [json.loads(x) for x in (tmp_path / "seq" / "frames.jsonl").read_text().splitlines()]
    assert [x["makespan_s"] for x in lines] == [f["makespan_s"] for f in runs[0]["sequence"]]  # to the bit
    small = parzsweep.profile(dict(SCENE, image={"width": 32, "height": 32}), repeat=1)
    with pytest.raises(ValueError, match=r"scene_or_profile\[1\]: image is 32x32"):
        parzsweep.simulate([profs[0], small], threads=[2])
    with pytest.raises(ValueError, match="frames: 0"):
        parzsweep.simulate(profs, threads=[2], frames=0)


def test_sweep_and_resume(tmp_path, scene_file):
    spec = {"scenes": [str(scene_file)], "policies": ["fifo", "static"], "threads": [1, 2], "tiles": ["4x4"]}
    first = parzsweep.sweep(spec, str(tmp_path / "out"))
    assert len(first) == 4 and all(r["identical"] for r in first)
    again = parzsweep.sweep(spec, str(tmp_path / "out"), resume=True)
    assert [r["key"] for r in again] == [r["key"] for r in first]  # nothing rerun, nothing lost
    assert (tmp_path / "out" / "results.csv").exists()


def test_the_example_script_plots_efficiency(tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    out = tmp_path / "efficiency.png"
    r = subprocess.run([sys.executable, os.path.join(SOURCE, "examples", "sweep.py"), "--out", str(out), "--small"],
                       capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    assert out.stat().st_size > 1000 and out.read_bytes()[:4] == b"\x89PNG"
