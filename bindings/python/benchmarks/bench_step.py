"""The binding's overhead per learning step: act + update through ctypes, without the
environment's own step. Run by hand (not a test):

    XSQ_LIBRARY=build/lib/libxsq.so.1 PYTHONPATH=bindings/python \\
        /usr/bin/python3 bindings/python/benchmarks/bench_step.py [steps]

Prints the best of 5 repetitions, in microseconds per step, of
  act+update      agent.act(s) and agent.update(...) called by hand, Python ints;
  act+update np   the same with NumPy integer states (np.int64) and float64 rewards;
  learn overhead  Agent.learn on a Python environment minus the time of that environment's own
                  reset/step calls (measured alone on the same action sequence);
  C train         Agent.train (the in-library loop) per step, for scale.
The goal is at most 2 us per step for act+update.
"""
import sys
import time

import numpy as np

import xsq

N_STATES = 64


class Ring:
    """A minimal Gymnasium-style environment: states 0..N-1 on a ring, action 1 forward, 0 back;
    never terminates, truncated every 200 steps."""

    def __init__(self, n=N_STATES):
        self.n, self.s, self.t = n, 0, 0

    def reset(self, *, seed=None, options=None):
        self.s, self.t = 0, 0
        return 0, {}

    def step(self, a):
        self.s = (self.s + (1 if a else -1)) % self.n
        self.t += 1
        return self.s, -1.0, False, self.t >= 200, {}


def make_agent():
    feats = np.arange(float(N_STATES)).reshape(N_STATES, 1)
    env = xsq.Env.from_callbacks(feats, [[-1.0], [1.0]], lambda r: 0,
                                 lambda s, a, r: ((s + 1) % N_STATES, -1.0, False), max_steps=200)
    return env, xsq.Agent("q", env)


def best(fn, reps=5):
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 200000
    _, agent = make_agent()
    act, update = agent.act, agent.update

    def by_hand():
        s = 0
        for _ in range(steps):
            a = act(s)
            s2 = (s + 1) % N_STATES
            update(s, a, -1.0, s2, False)
            s = s2

    states = np.arange(N_STATES, dtype=np.int64)

    def by_hand_np():
        s = states[0]
        r = np.float64(-1.0)
        for i in range(steps):
            a = act(s)
            s2 = states[(i + 1) % N_STATES]
            update(s, a, r, s2, False)
            s = s2

    def empty_loop():
        s = 0
        for _ in range(steps):
            s = (s + 1) % N_STATES

    loop = best(empty_loop)
    hand = best(by_hand) - loop
    hand_np = best(by_hand_np) - loop

    # learn(): total minus the environment's own calls on the same kind of sequence.
    def learn():
        agent.learn(Ring(), steps, seed=1)

    actions = [int(a) for a in np.random.default_rng(0).integers(2, size=steps)]

    def env_alone():
        env = Ring()
        env.reset(seed=1)
        step, reset = env.step, env.reset
        for a in actions:
            _, _, term, trunc, _ = step(a)
            if term or trunc:
                reset()

    learn_total = best(learn)
    env_only = best(env_alone)
    overhead = learn_total - env_only

    cenv = xsq.Env.scenario(1)
    cagent = xsq.Agent("q", cenv)
    train = best(lambda: cagent.train(cenv, steps=steps, eval_every=0), reps=3)

    us = 1e6 / steps
    print("steps per repetition: %d (best of 5)" % steps)
    print("act+update      %.3f us/step" % (hand * us))
    print("act+update np   %.3f us/step" % (hand_np * us))
    print("learn overhead  %.3f us/step (learn %.3f, environment alone %.3f)"
          % (overhead * us, learn_total * us, env_only * us))
    print("C train         %.3f us/step" % (train * us))


if __name__ == "__main__":
    main()
