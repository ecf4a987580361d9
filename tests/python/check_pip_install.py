"""Run by ctest (python.pip_install): `pip install` of bindings/python, offline, into a fresh venv
(--system-site-packages, for Debian's NumPy) in a temporary folder, then `import xsq` with that
venv's interpreter from another folder, with XSQ_LIBRARY naming the built library (a pip install
holds no library). Exits 77 (ctest: skipped) with the reason when venv or pip is missing.

    check_pip_install.py SOURCE_DIR WORK_DIR
"""
import os
import shutil
import subprocess
import sys

SKIP = 77


def run(*cmd, **kw):
    print("+", " ".join(cmd), flush=True)
    out = subprocess.run(cmd, capture_output=True, text=True, **kw)
    print(out.stdout + out.stderr, flush=True)
    return out


def main():
    source, work = sys.argv[1], sys.argv[2]
    try:
        import venv  # noqa: F401
    except ImportError:
        print("SKIPPED: the venv module is missing (apt-get install python3-venv)")
        return SKIP
    if run(sys.executable, "-m", "pip", "--version").returncode != 0:
        print("SKIPPED: pip is missing (apt-get install python3-pip)")
        return SKIP
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    # pip builds in the source folder (build/, *.egg-info): a copy keeps the checkout clean.
    copy = os.path.join(work, "src")
    shutil.copytree(source, copy, ignore=shutil.ignore_patterns(
        "__pycache__", "build", "*.egg-info", "_paths.py"))
    env_dir = os.path.join(work, "venv")
    made = run(sys.executable, "-m", "venv", "--system-site-packages", env_dir)
    if made.returncode != 0:
        # Without ensurepip (python3-venv), a venv without its own pip: Debian's pip installs
        # into it from the system site-packages.
        shutil.rmtree(env_dir, ignore_errors=True)
        made = run(sys.executable, "-m", "venv", "--system-site-packages", "--without-pip",
                   env_dir)
        if made.returncode != 0:
            print("SKIPPED: python3 -m venv fails (apt-get install python3-venv)")
            return SKIP
    python = os.path.join(env_dir, "bin", "python")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    # The documented command (README.md "Python"): offline, Debian's setuptools, no isolation.
    out = run(python, "-m", "pip", "install", "--no-build-isolation", "--no-index", copy, env=env)
    if out.returncode != 0:
        print("FAILED: pip install")
        return 1
    elsewhere = os.path.join(work, "elsewhere")
    os.makedirs(elsewhere)
    code = ("import os, sys, xsq\n"
            "assert xsq.__file__.startswith(sys.prefix), (xsq.__file__, sys.prefix)\n"
            "assert sys.prefix != sys.base_prefix\n"
            "assert os.path.exists(os.path.join(os.path.dirname(xsq.__file__), 'py.typed'))\n"
            "from importlib.metadata import version\n"
            "assert version('xsq') == xsq.__version__, (version('xsq'), xsq.__version__)\n"
            "env = xsq.Env.from_map('S..G\\n')\n"
            "agent = xsq.Agent('q', env)\n"
            "curve = agent.train(env, steps=1000, eval_every=500, eval_episodes=1)\n"
            "print('imported', xsq.__file__, 'version', xsq.__version__, curve.tolist())\n")
    out = run(python, "-c", code, cwd=elsewhere, env=env)
    if out.returncode != 0:
        print("FAILED: import from the venv")
        return 1
    print("pip install test passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
