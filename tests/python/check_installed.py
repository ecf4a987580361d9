"""Run by the install test (tests/plugins/install_test.cmake) with Debian's interpreter, from a
folder outside the source tree, PYTHONPATH = <prefix>/lib/python3/dist-packages and XSQ_LIBRARY
unset: the installed package must load the installed libxsq.so.1 and train a tiny agent."""
import os
import sys

import xsq

pydir = os.environ["PYTHONPATH"]
assert "XSQ_LIBRARY" not in os.environ
assert xsq.__file__.startswith(pydir), xsq.__file__
print("loaded", xsq._lib.lib._name)
env = xsq.Env.from_map("S..G\n")
agent = xsq.Agent("q", env)
curve = agent.train(env, steps=2000, eval_every=1000, eval_episodes=2)
optimum = env.solve()[1]
print("curve", curve.tolist(), "optimum", optimum, "version", xsq.__version__)
sys.exit(0 if curve[-1, 1] == optimum else 1)
