"""kill -9 at random points of a checkpoint save: ckpt_saver saves one agent's checkpoint to one
path in a loop (100 training steps between saves) and is killed at a random time, XSQ_TEST_KILLS
times (default 60). After every kill the path must hold a checkpoint that loads and is the old one
or the new one (its step count is the last one the killed process reported as saved, or the next
one), at most one temporary file of the killed process may be left beside it, and the next save
removes it. Usage: check_kill_save.py SAVER WORK_DIR. Only the Python standard library."""

import os
import random
import shutil
import subprocess
import sys
import time


def main():
    saver, work = sys.argv[1], sys.argv[2]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    path = os.path.join(work, "agent.xsqckpt")
    rng = random.Random(13)
    kills = int(os.environ.get("XSQ_TEST_KILLS", "60"))
    known = None  # the step count of the checkpoint at `path`
    counts = {"old": 0, "new": 0, "lost": 0, "saves": 0}
    failures = []
    # How long a saver takes to its first save and between two saves here (a sanitizer build is
    # slower): half the kills fall at random over its start and first saves, half at a random
    # point of the save loop once it runs.
    t0 = time.time()
    proc = subprocess.Popen([saver, "save", os.path.join(work, "timing.xsqckpt")],
                            stdout=subprocess.PIPE, text=True)
    proc.stdout.readline()
    first = time.time() - t0
    for _ in range(5):
        proc.stdout.readline()
    period = (time.time() - t0 - first) / 5
    proc.kill()
    proc.communicate()
    for name in os.listdir(work):
        os.remove(os.path.join(work, name))
    for k in range(kills):
        proc = subprocess.Popen([saver, "save", path], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        early = ""
        if k % 2 == 0:
            time.sleep(rng.uniform(0.3, 1.5) * (first + period))
        else:
            early = proc.stdout.readline()
            time.sleep(rng.uniform(0, 3 * period))
        proc.kill()
        # Read through the pipes' file objects, not communicate(): communicate() reads the file
        # descriptors directly and would drop lines that readline() above had already buffered
        # (a saver that printed several saves before the first readline ran, on a loaded machine).
        out, err = proc.stdout.read(), proc.stderr.read()
        proc.wait()
        proc.stdout.close()
        proc.stderr.close()
        out = early + out
        if proc.returncode != -9:
            failures.append("kill %d: the saver ended by itself (%s): %s"
                            % (k, proc.returncode, err.strip()))
            continue
        saved = [int(line) for line in out.split()]
        counts["saves"] += len(saved)
        last = saved[-1] if saved else known
        if last is None and not os.path.exists(path):
            continue  # killed before its first save: nothing to check yet
        check = subprocess.run([saver, "check", path], capture_output=True, text=True)
        if check.returncode != 0:
            counts["lost"] += 1
            failures.append("kill %d: %s does not load: %s" % (k, path, check.stderr.strip()))
            break
        steps = int(check.stdout)
        if steps == last:
            counts["old"] += 1
        elif last is not None and steps == last + 100 or last is None and steps == 200:
            counts["new"] += 1
        else:
            counts["lost"] += 1
            failures.append("kill %d: %s holds step %d, expected %s or the next save"
                            % (k, path, steps, last))
        known = steps
        temporaries = [n for n in os.listdir(work) if ".tmp-" in n]
        if len(temporaries) > 1:
            failures.append("kill %d: %d temporary files left: %r"
                            % (k, len(temporaries), temporaries))
    print("kill -9 during checkpoint saves: %d kills, %d saves completed, %d old, %d new, "
          "%d lost or unreadable" % (kills, counts["saves"], counts["old"], counts["new"],
                                     counts["lost"]))
    # One more save cleans up what the kills left.
    proc = subprocess.Popen([saver, "save", path], stdout=subprocess.PIPE, text=True)
    proc.stdout.readline()
    proc.kill()
    proc.communicate()
    left = [n for n in os.listdir(work) if ".tmp-" in n]
    # The killed process may have been inside a save again: at most its own temporary file.
    if len(left) > 1:
        failures.append("temporary files left after a clean save: %r" % left)
    for f in failures:
        print("FAIL:", f)
    if counts["old"] + counts["new"] < kills // 2:
        failures.append("too few kills landed after a first save")
        print("FAIL: only %d kills were checked" % (counts["old"] + counts["new"]))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
