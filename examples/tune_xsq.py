"""Tune XSQ-Learning on map B's three scenarios, then validate on seeds and an environment the
search never saw (docs/tutorials/tune.md; its output is committed in docs/tuning/).

    PYTHONPATH=bindings/python XSQ_LIBRARY=build/lib/libxsq.so.1 \\
        /usr/bin/python3 examples/tune_xsq.py docs/tuning

The study is kept in OUT/study.db: run the same command again after an interruption and it goes on
where it stopped (with the same trials as an uninterrupted run); run it on a finished study and it
only validates and writes the report again.
"""

import os
import sys
import time

import optuna

import xsq.tune

# The keys XSQ's speed depends on (xsq-experiment --list-keys): the threshold and its schedule,
# the clip and the residual iota. Ranges are floats or ints by the key's type; a list is a choice.
SPACE = {
    "xsq.threshold": ["linear", "visits"],
    "xsq.delta": (0.5, 0.95),
    "xsq.clip": (0.1, 0.8),
    "xsq.iota": (1e-6, 1e-2, "log"),
    "xsq.threshold.steps": (1000, 30000),  # linear: steps from delta to 1
    "xsq.threshold.n_conf": (2, 60),  # visits: updates after which a pair's threshold is 1
}


def main() -> int:
    """Runs the study and writes OUT/tuning.md, OUT/history.png and OUT/slices.png."""
    out = sys.argv[1] if len(sys.argv) > 1 else "tuning"
    os.makedirs(out, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    start = time.monotonic()
    result = xsq.tune.tune(
        SPACE,
        envs=xsq.tune.DEFAULT_ENVS,          # scenario:1, scenario:2, scenario:3 (map B)
        seeds=range(0, 50),                  # the search seeds
        objective="steps",                   # mean steps to the first stable maximum
        n_trials=35,                         # finished trials (pruned ones count)
        heldout_seeds=range(100, 200),       # never seen by the search
        heldout_envs=["cliffwalking@40000"],  # and an environment it never saw, its own budget
        compare=["q"],                       # Q-learning on the same held-out runs
        top=2,                               # the two best trials are validated
        threads=2,
        storage=os.path.join(out, "study.db"),
        study_name="xsq-map-b",
        sampler_seed=0,
        progress=lambda m: print(m, flush=True),
    )
    command = "PYTHONPATH=bindings/python XSQ_LIBRARY=build/lib/libxsq.so.1 " \
              "/usr/bin/python3 examples/tune_xsq.py " + out
    for path in xsq.tune.write_report(result, out, command):
        print(path)
    print("wall time %.0f s" % (time.monotonic() - start))
    return 0


if __name__ == "__main__":
    sys.exit(main())
