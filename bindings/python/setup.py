"""pip's build of the xsq package: a self-contained wheel.

`pip install --no-build-isolation ./bindings/python` (docs/python.md "Installing with pip") runs
this file through setuptools. Besides the Python sources, the wheel carries libxsq.so.1, the
shipped similarity plugins and the plugin probe, built here by CMake from the libxsq source tree
this folder belongs to (../..), in the layout of an installed prefix:

    xsq/lib/libxsq.so.1                     loaded by xsq/_lib.py (its "package folder")
    xsq/lib/xsq/plugins/libxsq_*.so         found by libxsq beside itself (no XSQ_PLUGIN_PATH)
    xsq/lib/xsq/xsq-plugin-probe            the out-of-process plugin probe, found the same way

Everything is built out of tree: CMake's build folder, setuptools' build/ and the egg-info go to
one temporary folder that is removed when the build ends, so nothing is written into the source
tree. The CMake build is offline and needs what libxsq needs (a C/C++ compiler, cmake, Eigen:
CMake's message names the Debian package when one is missing). CMAKE_BUILD_PARALLEL_LEVEL sets
its parallel jobs (default: the number of CPUs). `cmake --install` installs the same package
without the library (bindings/python/CMakeLists.txt): it finds the installed one instead.
"""

import atexit
import os
import shutil
import stat
import subprocess
import sys
import tempfile

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.dist import Distribution

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.dirname(os.path.dirname(HERE))
SONAME = "libxsq.so.1"

try:  # setuptools >= 70.1 has its own bdist_wheel; before, it is the wheel package's
    from setuptools.command.bdist_wheel import bdist_wheel
except ImportError:
    try:
        from wheel.bdist_wheel import bdist_wheel
    except ImportError:
        bdist_wheel = None

# pip's metadata step (dist_info) needs bdist_wheel too.
if bdist_wheel is None and ("bdist_wheel" in sys.argv or "dist_info" in sys.argv):
    sys.exit("error: building the xsq wheel needs the 'wheel' package, which the interpreter "
             "running pip (%s) lacks. Use Debian's interpreter, which has it (python3-wheel): "
             "/usr/bin/python3 -m venv --system-site-packages VENV && "
             "VENV/bin/pip install --no-build-isolation ./bindings/python" % sys.executable)

# One scratch folder per setup.py run (pip runs one per build step), removed at exit.
SCRATCH = tempfile.mkdtemp(prefix="xsq-pip-build-")
atexit.register(shutil.rmtree, SCRATCH, True)


def _run(cmd):
    print("xsq: " + " ".join(cmd), flush=True)
    subprocess.check_call(cmd)


def build_library(into):
    """Configures and builds libxsq, its shipped plugins and the probe with CMake in SCRATCH, and
    copies them into `into` (the package's lib/ folder in setuptools' build folder)."""
    if not os.path.isfile(os.path.join(SOURCE, "CMakeLists.txt")) or not os.path.isfile(
            os.path.join(SOURCE, "capi", "libxsq.map")):
        sys.exit("error: the xsq package is built from the libxsq source tree, and %s is not one "
                 "(setup.py expects the project two folders up, as in the repository: "
                 "pip install ./bindings/python from a checkout)" % SOURCE)
    cmake = shutil.which("cmake")
    if cmake is None:
        sys.exit("error: building the xsq package needs CMake (apt-get install cmake) to build "
                 "libxsq.so.1")
    build = os.path.join(SCRATCH, "cmake-build")
    stage = os.path.join(SCRATCH, "stage")
    # Only what the package holds: libxsq, the experiment library it links, the plugins and the
    # probe (no tests, tools, examples, benchmarks, docs or other bindings).
    _run([cmake, "-S", SOURCE, "-B", build, "-DCMAKE_BUILD_TYPE=Release",
          "-DCMAKE_INSTALL_LIBDIR=lib", "-DXSQ_BUILD_TESTS=OFF", "-DXSQ_BUILD_APPS=OFF",
          "-DXSQ_BUILD_EXAMPLES=OFF", "-DXSQ_BUILD_BENCHMARKS=OFF", "-DXSQ_BUILD_DOCS=OFF",
          "-DXSQ_BUILD_RUST=OFF", "-DXSQ_BUILD_GO=OFF"])
    jobs = os.environ.get("CMAKE_BUILD_PARALLEL_LEVEL") or str(os.cpu_count() or 1)
    _run([cmake, "--build", build, "-j", jobs])
    _run([cmake, "--install", build, "--prefix", stage, "--strip"])
    lib = os.path.join(stage, "lib")
    plugins = os.path.join(lib, "xsq", "plugins")
    probe = os.path.join(lib, "xsq", "xsq-plugin-probe")
    os.makedirs(os.path.join(into, "xsq", "plugins"), exist_ok=True)
    shutil.copyfile(os.path.join(lib, SONAME), os.path.join(into, SONAME))  # the file, not a link
    shipped = sorted(f for f in os.listdir(plugins)
                     if f.startswith("libxsq_") and f.endswith(".so"))
    if not shipped:
        sys.exit("error: the CMake build installed no plugin into %s" % plugins)
    for name in shipped:
        shutil.copyfile(os.path.join(plugins, name), os.path.join(into, "xsq", "plugins", name))
    shutil.copyfile(probe, os.path.join(into, "xsq", "xsq-plugin-probe"))
    for root, _, files in os.walk(into):
        for f in files:
            os.chmod(os.path.join(root, f), stat.S_IRWXU | stat.S_IRGRP | stat.S_IXGRP |
                     stat.S_IROTH | stat.S_IXOTH)


class BuildPyWithLibrary(build_py):
    """build_py, then libxsq and its plugins into <build_lib>/xsq/lib."""

    def run(self):
        super().run()
        if not self.dry_run:
            build_library(os.path.join(self.build_lib, "xsq", "lib"))


class BinaryDistribution(Distribution):
    """The wheel holds compiled code: a platform wheel, installed into platlib."""

    def has_ext_modules(self):
        return True


cmdclass = {"build_py": BuildPyWithLibrary}
if bdist_wheel is not None:
    class BdistWheel(bdist_wheel):
        """Tagged py3-none-<platform>: ctypes code over a C library, for any Python 3."""

        def get_tag(self):
            _, _, platform = super().get_tag()
            return "py3", "none", platform

    cmdclass["bdist_wheel"] = BdistWheel

setup(
    cmdclass=cmdclass,
    distclass=BinaryDistribution,
    # setuptools' build folder and the egg-info in the scratch folder, not in the source tree.
    options={"build": {"build_base": os.path.join(SCRATCH, "build")},
             "egg_info": {"egg_base": SCRATCH}},
)
