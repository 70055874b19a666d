"""A PEP 517 build backend for the parzsweep Python package, in-tree and dependency-free.

Why our own: the machines this project targets reach no package index, so pip cannot fetch
scikit-build-core or setuptools' newer releases, and Debian 12's python3-setuptools (66) has
no CMake step. What a wheel needs is small: configure and build the `_parzsweep` target with
CMake, then zip the package (its __init__.py, type stubs, the extension and the OpenImageIO
plugin it loads) with the three dist-info files PEP 427 asks for.

Environment: PARZSWEEP_BUILD_DIR builds in that CMake build tree (an existing one, e.g.
build/default: nothing is rebuilt that is current) instead of build/pip in the source tree;
PARZSWEEP_CMAKE_ARGS adds configure arguments (e.g. -DPARZ_KERNEL_ISA=x86-64).
"""
import base64
import hashlib
import os
import re
import shlex
import subprocess
import sys
import sysconfig
import zipfile

SOURCE = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
NAME = "parzsweep"


def _version():
    text = open(os.path.join(SOURCE, "CMakeLists.txt")).read()
    m = re.search(r"project\(parzsweep VERSION ([0-9.]+)", text)
    if not m:
        raise RuntimeError("parz_build: no `project(parzsweep VERSION ...)` in CMakeLists.txt")
    return m.group(1)


def _tag():
    impl = f"cp{sys.version_info.major}{sys.version_info.minor}"
    plat = sysconfig.get_platform().replace("-", "_").replace(".", "_")
    return f"{impl}-{impl}-{plat}"


def _build():
    build = os.environ.get("PARZSWEEP_BUILD_DIR") or os.path.join(SOURCE, "build", "pip")
    if not os.path.isfile(os.path.join(build, "CMakeCache.txt")):
        args = ["cmake", "-S", SOURCE, "-B", build, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=RelWithDebInfo",
                "-DPARZ_BUILD_TESTS=OFF", f"-DPython_EXECUTABLE={sys.executable}"]
        args += shlex.split(os.environ.get("PARZSWEEP_CMAKE_ARGS", ""))
        print("parz_build:", " ".join(args), file=sys.stderr, flush=True)
        subprocess.run(args, check=True)
    jobs = str(os.cpu_count() or 1)
    subprocess.run(["cmake", "--build", build, "-j", jobs, "--target", "_parzsweep", "parz_image_oiio"], check=True)
    package = os.path.join(build, "python", NAME)
    ext = [f for f in os.listdir(package) if f.startswith("_parzsweep") and f.endswith(".so")]
    if len(ext) != 1:
        raise RuntimeError(f"parz_build: expected one _parzsweep*.so in {package}, found {ext}")
    lib = None
    for root, _, files in os.walk(build):
        if "parz_image_oiio.so" in files:
            lib = os.path.join(root, "parz_image_oiio.so")
            break
    if lib is None:
        raise RuntimeError(f"parz_build: the image plugin parz_image_oiio.so was not built in {build}")
    files = {f"{NAME}/{f}": os.path.join(package, f) for f in ("__init__.py", "__init__.pyi", "py.typed", ext[0])}
    files[f"{NAME}/parz_image_oiio.so"] = lib
    return files


def _record_line(arcname, data):
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{arcname},sha256={digest},{len(data)}"


def _metadata(version):
    return (f"Metadata-Version: 2.1\nName: {NAME}\nVersion: {version}\n"
            "Summary: RZSweep volume rendering under pluggable tile-scheduling policies\n"
            "Requires-Python: >=3.9\nRequires-Dist: numpy\n")


# --- PEP 517 hooks ---------------------------------------------------------------------
def get_requires_for_build_wheel(config_settings=None):
    return []


def prepare_metadata_for_build_wheel(metadata_directory, config_settings=None):
    info = f"{NAME}-{_version()}.dist-info"
    os.makedirs(os.path.join(metadata_directory, info), exist_ok=True)
    with open(os.path.join(metadata_directory, info, "METADATA"), "w") as f:
        f.write(_metadata(_version()))
    return info


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    version, tag = _version(), _tag()
    wheel_name = f"{NAME}-{version}-{tag}.whl"
    info = f"{NAME}-{version}.dist-info"
    records = []
    with zipfile.ZipFile(os.path.join(wheel_directory, wheel_name), "w", zipfile.ZIP_DEFLATED) as z:
        for arcname, path in sorted(_build().items()):
            data = open(path, "rb").read()
            z.writestr(arcname, data)
            records.append(_record_line(arcname, data))
        extra = {f"{info}/METADATA": _metadata(version),
                 f"{info}/WHEEL": f"Wheel-Version: 1.0\nGenerator: parz_build\nRoot-Is-Purelib: false\nTag: {tag}\n"}
        for arcname, text in extra.items():
            z.writestr(arcname, text)
            records.append(_record_line(arcname, text.encode()))
        records.append(f"{info}/RECORD,,")
        z.writestr(f"{info}/RECORD", "\n".join(records) + "\n")
    return wheel_name
