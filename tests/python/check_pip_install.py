"""Run by ctest (python.pip_install): docs/python.md's pip install, literally, on a fresh copy of
the source tree, then training from / with no environment variable.

1. The tracked and untracked (not ignored) files of SOURCE_DIR are copied to WORK_DIR/src and
   committed there in a new git repository: a fresh clone of the working tree.
2. `/usr/bin/python3 -m venv --system-site-packages WORK_DIR/v`, then, in the copy,
   `WORK_DIR/v/bin/pip install --no-build-isolation ./bindings/python` (docs/python.md): setup.py
   builds libxsq, its plugins and the probe with CMake (nothing reused from the build that runs
   this test) and the wheel carries them.
3. From /, with no XSQ_* variable, LD_LIBRARY_PATH or PYTHONPATH: `import xsq` loads the
   package's own libxsq.so.1, the default registry finds the bundled plugins, the bundled probe
   probes them, and an XSQ agent (whose similarity is a plugin) trains to the optimum.
4. The copy's `git status --porcelain --ignored` is empty (no build/, egg-info or __pycache__
   written into the source tree) and the build left nothing in its temporary folder.

HOME is a fresh folder of WORK_DIR (pip's cache and libxsq's probe cache go there, not to the
user's); TMPDIR too, so step 4 can look at what the build left. PIP_NO_INDEX keeps pip offline;
CMAKE_BUILD_PARALLEL_LEVEL=2 the build at two jobs. Exits 77 (ctest: skipped) with the reason when
venv, pip or git is missing.

    check_pip_install.py SOURCE_DIR WORK_DIR
"""
import os
import shutil
import subprocess
import sys
import time

SKIP = 77


def run(*cmd, **kw):
    print("+", " ".join(cmd), "(in %s)" % kw.get("cwd", os.getcwd()), flush=True)
    start = time.monotonic()
    out = subprocess.run(cmd, capture_output=True, text=True, **kw)
    print(out.stdout + out.stderr, flush=True)
    print("  (%.1f s, exit %d)" % (time.monotonic() - start, out.returncode), flush=True)
    return out


def fresh_copy(source, copy, git):
    """The working tree's files (git ls-files when SOURCE is a checkout, else every file outside
    build*/ and results*/) into `copy`, committed in a new repository there."""
    listed = subprocess.run([git, "-C", source, "ls-files", "-z", "--cached", "--others",
                             "--exclude-standard"], capture_output=True)
    if listed.returncode == 0:
        for rel in filter(None, listed.stdout.decode().split("\0")):
            src = os.path.join(source, rel)
            if not os.path.lexists(src):  # deleted in the working tree
                continue
            dst = os.path.join(copy, rel)
            os.makedirs(os.path.dirname(dst), exist_ok=True)
            shutil.copy2(src, dst, follow_symlinks=False)
    else:
        shutil.copytree(source, copy, symlinks=True, ignore=shutil.ignore_patterns(
            ".git", "build*", "results*", "__pycache__", "*.egg-info"))
    for cmd in (["init", "-q"], ["add", "-A"],
                ["-c", "user.name=xsq test", "-c", "user.email=test@invalid", "commit", "-q",
                 "--no-gpg-sign", "-m", "the working tree"]):
        if subprocess.run([git, "-C", copy] + cmd, capture_output=True).returncode != 0:
            raise RuntimeError("git %s failed in %s" % (" ".join(cmd), copy))


CODE = r"""
import os, sys, glob
import xsq
pkg = os.path.dirname(xsq.__file__)
assert sys.prefix != sys.base_prefix and pkg.startswith(sys.prefix), (pkg, sys.prefix)
assert not [k for k in os.environ if k.startswith("XSQ_")], os.environ
assert "LD_LIBRARY_PATH" not in os.environ and "PYTHONPATH" not in os.environ
# The package's own library, not one of the build running this test or of the system.
assert xsq._lib.lib._name == os.path.join(pkg, "lib", "libxsq.so.1"), xsq._lib.lib._name
from importlib.metadata import version
assert version("xsq") == xsq.__version__ == xsq.version(), (version("xsq"), xsq.__version__)
assert os.path.exists(os.path.join(pkg, "py.typed"))
# The default registry: the four shipped plugins, from the package's folder, none refused.
reg = xsq.Registry.default()
loaded = reg.loaded()
names = sorted(name for name, _, _, _ in loaded)
assert names == ["gaussian", "inverse_distance", "jaccard", "mixed"], names
for _, _, _, path in loaded:
    assert path.startswith(os.path.join(pkg, "lib", "xsq", "plugins") + os.sep), path
assert reg.refused() == [], reg.refused()
# XSQ on scenario 1 (its similarity, inverse_distance, is a plugin) reaches the optimum.
env = xsq.Env.scenario(1)
agent = xsq.Agent("xsq", env)
curve = agent.train(env, steps=20000, seed=0)
optimum = env.solve()[1]
assert curve[-1, 1] == optimum, (curve[-1].tolist(), optimum)
# The plugins were probed by the package's probe: the cache (in this HOME) names it.
cache = glob.glob(os.path.join(os.environ["HOME"], ".cache", "xsq", "*"))
probe = os.path.join(pkg, "lib", "xsq", "xsq-plugin-probe")
assert any(probe in open(f, errors="replace").read() for f in cache if os.path.isfile(f)), cache
print("trained from", os.getcwd(), "with", xsq._lib.lib._name, "version", xsq.__version__,
      "greedy return", curve[-1, 1], "optimum", optimum)
"""


def main():
    source, work = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    try:
        import venv  # noqa: F401
    except ImportError:
        print("SKIPPED: the venv module is missing (apt-get install python3-venv)")
        return SKIP
    if run(sys.executable, "-m", "pip", "--version").returncode != 0:
        print("SKIPPED: pip is missing (apt-get install python3-pip)")
        return SKIP
    git = shutil.which("git")
    if git is None:
        print("SKIPPED: git is missing (apt-get install git)")
        return SKIP
    shutil.rmtree(work, ignore_errors=True)
    copy, home, tmp = (os.path.join(work, d) for d in ("src", "home", "tmp"))
    for d in (copy, home, tmp):
        os.makedirs(d)
    fresh_copy(source, copy, git)
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("XSQ_", "PIP_", "XDG_")) and
           k not in ("PYTHONPATH", "LD_LIBRARY_PATH", "PYTHONHOME")}
    env.update(HOME=home, TMPDIR=tmp, PIP_NO_INDEX="1", PIP_DISABLE_PIP_VERSION_CHECK="1",
               CMAKE_BUILD_PARALLEL_LEVEL="2")
    venv_dir = os.path.join(work, "v")
    if run(sys.executable, "-m", "venv", "--system-site-packages", venv_dir,
           env=env).returncode != 0:
        print("SKIPPED: %s -m venv fails (apt-get install python3-venv)" % sys.executable)
        return SKIP
    start = time.monotonic()
    out = run(os.path.join(venv_dir, "bin", "pip"), "install", "--no-build-isolation",
              "./bindings/python", cwd=copy, env=env)
    if out.returncode != 0:
        print("FAILED: pip install")
        return 1
    print("pip install took %.0f s" % (time.monotonic() - start))
    out = run(os.path.join(venv_dir, "bin", "python"), "-c", CODE, cwd="/", env=env)
    if out.returncode != 0:
        print("FAILED: import and train from /")
        return 1
    status = run(git, "-C", copy, "status", "--porcelain", "--ignored")
    if status.returncode != 0 or status.stdout.strip():
        print("FAILED: pip install wrote into the source tree (git status above)")
        return 1
    left = [os.path.join(r, f) for r, ds, fs in os.walk(tmp) for f in fs + ds
            if "xsq" in f]
    if left:
        print("FAILED: the build left files in its temporary folder: %s" % left[:10])
        return 1
    print("pip install test passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
