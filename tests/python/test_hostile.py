"""Hostile input through the Python binding (docs/hardening.md): Ctrl-C during a long
simulate raises KeyboardInterrupt promptly, thread limits raise OSError and return, and
argument mistakes raise TypeError or ValueError naming the argument."""
import json
import os
import subprocess
import sys
import textwrap

import pytest

import parzsweep

CLI = os.environ["PARZSWEEP_CLI"]
SCENE = {"volume": {"generator": "marschner-lobb", "size": [16, 16, 16]},
         "transfer_function": {"preset": "threshold", "threshold": 0.3, "max_opacity": 0.6},
         "camera": {"azimuth": 30, "elevation": 20},
         "image": {"width": 32, "height": 24}}
SANITIZED = "ASAN_OPTIONS" in os.environ  # ulimit -v cannot be combined with ASan's shadow memory


@pytest.fixture
def profile_file(tmp_path):
    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps(SCENE))
    out = tmp_path / "p.json"
    r = subprocess.run([CLI, "profile", str(scene), "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


def child(code, prefix="", timeout=120):
    """Run `code` in a fresh python3 (the module on the same path), optionally under a shell prefix."""
    env = dict(os.environ, PARZ_CHILD_SCRIPT=textwrap.dedent(code))
    cmd = f'{prefix} exec "{sys.executable}" -c "import os; exec(os.environ[\'PARZ_CHILD_SCRIPT\'])"'
    return subprocess.run(["/bin/sh", "-c", cmd], capture_output=True, text=True, env=env, timeout=timeout)


@pytest.mark.parametrize("emulate", [False, True])
def test_ctrl_c_during_simulate_raises_promptly(profile_file, emulate):
    # before: the KeyboardInterrupt came when the call returned (56-67 s simulated; still
    # running at 120 s emulated). Now within a case (emulated: 50 ms slices), or between cases.
    call = (f"parzsweep.simulate({str(profile_file)!r}, policies='fifo', threads=[1], emulate=True, scale=5000)"
            if emulate else
            f"parzsweep.simulate({str(profile_file)!r}, policies='all', threads=list(range(1, 1025)))")
    r = child(f"""
        import os, signal, threading, time
        import parzsweep
        t0 = time.time()
        threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        try:
            {call}
            print("RETURNED", time.time() - t0)
        except KeyboardInterrupt:
            print("INTERRUPTED", time.time() - t0)
        """)
    assert r.returncode == 0, r.stderr
    word, seconds = r.stdout.split()
    assert word == "INTERRUPTED"
    # 1 s to the signal; the rest is the time to notice it. A generous margin for a loaded
    # host and the sanitizers: the failure this guards against took a minute or more.
    assert float(seconds) < 15


@pytest.mark.skipif(SANITIZED, reason="ulimit -v and the address sanitizer do not mix")
def test_threads_the_system_refuses_raise_oserror_and_return(profile_file):
    # before: "Resource temporarily unavailable", then the process never exited
    r = child(f"""
        import parzsweep
        try:
            parzsweep.simulate({str(profile_file)!r}, policies='fifo', threads=[1024])
            print("NO ERROR")
        except OSError as e:
            print("OSError:", e)
        """, prefix="ulimit -v 700000;", timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("OSError:"), r.stdout + r.stderr
    assert "1024" in r.stdout and "ulimit -v" in r.stdout


def test_argument_mistakes_name_the_argument(tmp_path, profile_file):
    with pytest.raises(TypeError, match="spec: give a sweep spec file path or a dict, not NoneType"):
        parzsweep.sweep(None, str(tmp_path / "out"))
    assert not (tmp_path / "None").exists() and not os.path.exists("None")
    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps(SCENE))
    for bad in (0, 101):
        with pytest.raises(ValueError, match=f"repeat: {bad} is not in 1..100"):
            parzsweep.profile(str(scene), repeat=bad)
    # a profile with a negative task overhead: refused naming the key
    prof = json.loads(profile_file.read_text())
    prof["task_overhead_s"] = -1
    with pytest.raises(ValueError, match="task_overhead_s' must be in 0..1 s"):
        parzsweep.simulate(prof, policies="fifo", threads=[2])
    prof["task_overhead_s"] = 0
    prof["format"] = 7  # a wrong type is bad input, not an internal error
    with pytest.raises(ValueError, match="not a parzsweep profile"):
        parzsweep.simulate(prof, policies="fifo", threads=[2])


def test_arguments_as_the_cli_takes_them(tmp_path, profile_file):
    assert parzsweep.__version__.count(".") == 2
    cli_version = subprocess.run([CLI, "--version"], capture_output=True, text=True).stdout.split()[-1]
    assert parzsweep.__version__ == cli_version
    # one count where a list is expected, as the CLI's --threads 256
    runs = parzsweep.simulate(str(profile_file), policies="fifo", threads=4)
    assert [r["threads"] for r in runs] == [4]
    with pytest.raises(TypeError, match="threads: give a worker count or a list of them, not str"):
        parzsweep.simulate(str(profile_file), policies="fifo", threads="4")
    with pytest.raises(TypeError, match="threads: every item must be an int, not float"):
        parzsweep.simulate(str(profile_file), policies="fifo", threads=[2.5])
    # a sweep-style policy dict, as in a spec's "policies"
    runs = parzsweep.simulate(str(profile_file), policies=[{"policy": "job-sharing", "params": {"band_rows": 2}}], threads=[2])
    assert runs[0]["policy"] == "job-sharing" and "band_rows=2" in runs[0]["params"]
    with pytest.raises(ValueError, match="policies: unknown key 'grid'"):
        parzsweep.simulate(str(profile_file), policies=[{"policy": "fifo", "grid": {}}], threads=[2])
    # an output directory that cannot be made is an OSError, as the README says
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    spec = {"scenes": [str(tmp_path / "scene.json")], "policies": ["fifo"], "threads": [1], "mode": "simulated"}
    (tmp_path / "scene.json").write_text(json.dumps(SCENE))
    with pytest.raises(OSError):
        parzsweep.sweep(spec, str(blocker / "out"))
