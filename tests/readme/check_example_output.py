"""Run by ctest (readme.c_example, readme.python_example): runs one of README.md's examples and
checks what it must show. Exit status 0; a line "greedy return G" with an "optimum O" after it on
the same line, both numbers, with O - 1 <= G <= O (the agent learned the task: XSQ on scenario 3
settles within 1 of its optimum, 81); for the Python one also the rendered grid, a line holding the
agent's '@'.

    check_example_output.py PROGRAM [ARGS ...]
"""
import re
import subprocess
import sys


def main(cmd):
    out = subprocess.run(cmd, capture_output=True, text=True)
    print(out.stdout + out.stderr)
    failures = []
    if out.returncode != 0:
        failures.append("%s exited with status %d" % (" ".join(cmd), out.returncode))
    m = re.search(r"greedy return \(?(-?[0-9.]+)\)?\D+optimum \(?(-?[0-9.]+)", out.stdout)
    if not m:
        failures.append("no 'greedy return G ... optimum O' line in the output")
    else:
        greedy, optimum = float(m.group(1)), float(m.group(2))
        if not optimum - 1 <= greedy <= optimum + 1e-9:
            failures.append("greedy return %g is not within 1 below the optimum %g"
                            % (greedy, optimum))
    if cmd[-1].endswith(".py") and not re.search(r"(?m)^.*@.*$", out.stdout):
        failures.append("no rendered grid (a line with the agent's '@') in the output")
    for failure in failures:
        print("FAIL:", failure)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
