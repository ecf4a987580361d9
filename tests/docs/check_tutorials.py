"""Runs the tutorials' scripts as the pages show them and checks what they print against what the
pages say (docs/tutorials/train-builtin.md, own-environment.md): the printed lines are the pages'
"What it prints" blocks, exactly, and the claims the pages make in words hold.

usage: check_tutorials.py PYTHON SCRIPT_DIR DOCS_DIR
"""
import re
import subprocess
import sys


def printed_block(page):
    """The ```text block after the heading "What it prints" of a page."""
    text = open(page, encoding="utf-8").read()
    m = re.search(r"## What it prints\n.*?```text\n(.*?)```", text, re.S)
    if not m:
        sys.exit(f"{page}: no ```text block under '## What it prints'")
    return m.group(1)


def run(python, script):
    done = subprocess.run([python, script], capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        sys.exit(f"{script} failed ({done.returncode}):\n{done.stdout}{done.stderr}")
    return done.stdout


def main():
    python, scripts, docs = sys.argv[1:4]
    failures = []

    out = run(python, f"{scripts}/cliff.py")
    if out != printed_block(f"{docs}/tutorials/train-builtin.md"):
        failures.append(f"train-builtin.md: the script printed\n{out}not the page's block")
    m = re.search(r"q steps to the optimum: ([\d.]+).*\nxsq steps to the optimum: ([\d.]+)", out)
    ci = re.search(r"95% CI \[(-?\d+), (-?\d+)\]", out)
    if not m or not ci:
        failures.append("train-builtin.md: no steps or interval printed")
    elif not (float(m.group(2)) < float(m.group(1)) and int(ci.group(1)) > 0):
        failures.append("train-builtin.md says XSQ gets there sooner and the interval excludes 0")

    out = run(python, f"{scripts}/corridor.py")
    if out != printed_block(f"{docs}/tutorials/own-environment.md"):
        failures.append(f"own-environment.md: the script printed\n{out}not the page's block")
    curves = dict(re.findall(r"^(q|xsq) \[(.*)\]$", out, re.M))
    policy = re.search(r"greedy action per cell: \[([\d ]+)\]", out)
    if set(curves) != {"q", "xsq"} or not policy:
        failures.append("own-environment.md: curves or policy not printed")
    else:
        q = [float(v) for v in curves["q"].split(",")]
        x = [float(v) for v in curves["xsq"].split(",")]
        # The page: both start at -1.0 (every test episode cut), XSQ reaches the end by 1,000
        # steps (third point) where Q-learning needs about 2,500 (sixth point), and the final
        # policy goes right everywhere.
        if q[0] != -1.0 or x[0] != -1.0 or not (x[2] > 0 and q[4] < 0 and q[5] > 0):
            failures.append("own-environment.md: the curves do not say what the page says")
        if set(policy.group(1).split()) != {"1"}:
            failures.append("own-environment.md: the greedy policy does not go right everywhere")

    for f in failures:
        print("FAIL:", f)
    print(f"{len(failures)} failures" if failures else "both tutorials print what their pages show")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
