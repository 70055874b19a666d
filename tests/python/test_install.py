"""Python installed as Python users install it: `pip install --no-build-isolation .` into a
venv made with --system-site-packages (Debian's numpy), through the in-tree backend
(python/backend/parz_build.py), here reusing this build tree (PARZSWEEP_BUILD_DIR); and the
repository's scripts run under their shebang's interpreter."""
import ast
import os
import subprocess
import sys

import pytest

SOURCE = os.environ["PARZ_SOURCE_DIR"]
BUILD = os.environ.get("PARZ_BUILD_DIR") or os.path.dirname(os.path.dirname(os.environ["PARZSWEEP_CLI"]))
CLI = os.environ["PARZSWEEP_CLI"]


def test_pip_installs_the_package_into_a_venv(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True)
    env = dict(os.environ, PARZSWEEP_BUILD_DIR=BUILD, PIP_NO_INDEX="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
    env.pop("PYTHONPATH", None)  # the venv's own install, not the build tree's package
    env.pop("PARZ_IMAGE_PLUGIN", None)
    r = subprocess.run([str(venv / "bin" / "pip"), "install", "--no-build-isolation", SOURCE], env=env,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    # an image written by the CLI, read back through the wheel's own image plugin
    scene = tmp_path / "s.json"
    scene.write_text('{"volume": {"generator": "blobs", "size": [24, 24, 24]}, "image": {"width": 32, "height": 24}}')
    assert subprocess.run([CLI, "render", str(scene), "--threads", "1", "--out", str(tmp_path / "a.exr")],
                          capture_output=True).returncode == 0
    probe = ("import os, parzsweep, numpy as np\n"
             "assert parzsweep.__file__.startswith(os.environ['VENV']), parzsweep.__file__\n"
             "here = os.path.dirname(parzsweep.__file__)\n"
             "assert os.path.isfile(os.path.join(here, '__init__.pyi')) and os.path.isfile(os.path.join(here, 'py.typed'))\n"
             "img, run = parzsweep.render(os.environ['SCENE'], threads=1)\n"
             "assert run['error']['identical'] and img.shape == (24, 32, 4)\n"
             "assert np.array_equal(parzsweep.read_image(os.environ['EXR']), img)\n"
             "print('venv ok', parzsweep.__version__)\n")
    r = subprocess.run([str(venv / "bin" / "python"), "-c", probe], cwd=tmp_path, capture_output=True, text=True,
                       env=dict(env, VENV=str(venv), SCENE=str(scene), EXR=str(tmp_path / "a.exr")))
    assert r.returncode == 0 and "venv ok" in r.stdout, r.stdout + r.stderr


THIRD_PARTY = {"numpy", "matplotlib", "parzsweep", "pytest"}


def scripts():
    out = subprocess.run(["git", "-C", SOURCE, "ls-files", "*.py"], capture_output=True, text=True).stdout.split()
    for rel in out:
        path = os.path.join(SOURCE, rel)
        with open(path) as f:
            first = f.readline()
        if first.startswith("#!"):
            yield rel, first[2:].strip(), path


def test_each_script_runs_under_its_shebangs_interpreter():
    found = list(scripts())
    assert len(found) >= 5
    for rel, shebang, path in found:
        tree = ast.parse(open(path).read())
        names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        names |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        needs = sorted(names & THIRD_PARTY - {"parzsweep"})  # parzsweep comes from PYTHONPATH or a venv
        if not needs:
            continue
        # `env python3` is whatever python3 is first on PATH (pyenv, conda): not one with Debian's numpy
        assert shebang == "/usr/bin/python3", f"{rel}: imports {needs} but its shebang is #!{shebang}"
        r = subprocess.run([shebang, "-c", "import " + ", ".join(needs)], capture_output=True, text=True)
        assert r.returncode == 0, f"{rel}: #!{shebang} cannot import {needs}: {r.stderr}"
