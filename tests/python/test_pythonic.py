"""The binding as Python users expect it: NumPy arrays and scalars, Gymnasium's API (spaces,
reset/step/render, np_random), learning on the user's own environment objects, and errors
(original callback exceptions, ValueError/IndexError/OverflowError, Ctrl-C)."""

import os
import signal
import subprocess
import sys
import textwrap
import time
import traceback

import numpy as np
import pytest

import xsq
from xsq import _lib, spaces

HERE = os.path.dirname(os.path.abspath(__file__))


# ---- version and package ------------------------------------------------------------------------
def test_version_is_the_library_version():
    assert xsq.__version__ == xsq.version()
    assert xsq._version.VERSION == xsq.version(), "bindings/python/xsq/_version.py is stale"
    pkg = os.path.dirname(xsq.__file__)
    assert os.path.exists(os.path.join(pkg, "py.typed"))


def test_public_names_have_docstrings():
    missing = []
    for name in xsq.__all__:
        obj = getattr(xsq, name)
        if name.startswith("__") or isinstance(obj, str):
            continue
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        if isinstance(obj, type):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                target = member.fget if isinstance(member, property) else member
                target = getattr(target, "__func__", target)
                if callable(target) and not (target.__doc__ or "").strip():
                    missing.append("%s.%s" % (name, attr))
    for attr in dir(spaces.FallbackDiscrete):
        member = getattr(spaces.FallbackDiscrete, attr)
        if not attr.startswith("_") and callable(member) and not (member.__doc__ or "").strip():
            missing.append("spaces.FallbackDiscrete.%s" % attr)
    assert not missing, "public names without a docstring: %s" % missing


# ---- NumPy --------------------------------------------------------------------------------------
def test_arrays_out():
    env = xsq.Env.scenario(1)
    agent = xsq.Agent("q", env)
    q = agent.q()
    assert isinstance(q, np.ndarray) and q.shape == (39, 8) and q.dtype == np.float64
    xs, ms = env.state_features(), env.action_features()
    assert xs.shape == (39, 2) and ms.shape == (8, 2) and xs.dtype == np.float64
    qstar, ret = env.solve()
    assert isinstance(qstar, np.ndarray) and qstar.shape == (39, 8) and ret == 94.0
    curve = agent.train(env, steps=1000, eval_every=500, eval_episodes=2)
    assert isinstance(curve, np.ndarray) and curve.shape == (3, 2) and curve.dtype == np.float64
    assert list(curve[:, 0]) == [0, 500, 1000]
    step, mean = curve[-1]
    assert step == 1000 and -200 <= mean <= 100
    empty = agent.train(env, steps=10, eval_every=0)
    assert empty.shape == (0, 2)


def test_numpy_scalars_in():
    env = xsq.Env.scenario(np.int32(1))
    agent = xsq.Agent("q", env, {"alpha": np.float32(0.5), "epsilon.steps": np.int64(10),
                                 "train.eval_at_start": np.bool_(False)})
    s, _ = env.reset(seed=np.uint64(3))
    a = agent.act(np.int64(s))
    assert agent.act(np.int16(s), greedy=np.bool_(True)) in range(8)
    s2, r, term, _, _ = env.step(np.int64(a))
    agent.update(np.int64(s), np.int32(a), np.float64(r), np.int64(s2), np.bool_(term))
    agent.update(s, a, np.float32(-1.0), s2, False, next_action=np.int8(2))
    assert agent.steps == 2
    assert env.coords(np.int64(s)) == (6, 0)
    assert env.state_id(np.int64(6), np.int64(0)) == s
    assert agent.evaluate(env, episodes=np.int64(2), seed=np.uint64(1)) <= 94.0
    agent.train(env, steps=np.int64(100), eval_every=np.int64(50), eval_episodes=np.int32(1),
                seed=np.uint64(2))
    f = xsq.Registry.default().similarity("inverse_distance")
    out = f((np.zeros(2), np.array([1.0, 0.0])), [(np.array([3.0, 4.0]), np.array([1.0, 0.0]))])
    assert isinstance(out, np.ndarray) and out == pytest.approx([1.0 / 6.0])
    with pytest.raises(TypeError, match="state must be an integer"):
        agent.act(1.0)
    with pytest.raises(TypeError, match="reward must be a number"):
        agent.update(s, a, "bad", s2, False)


def test_set_q_takes_arrays():
    env = xsq.Env.scenario(1)
    agent = xsq.Agent("q", env)
    q = np.arange(39 * 8, dtype=np.float32).reshape(39, 8)
    agent.set_q(q)
    assert np.array_equal(agent.q(), q)
    agent.set_q(q.ravel()[::-1].copy())  # flat, and any float dtype
    assert agent.q()[0, 0] == 39 * 8 - 1
    agent.set_q(q.tolist())
    assert agent.q_value(np.int64(38), 7) == 39 * 8 - 1
    with pytest.raises(ValueError, match=r"shape \(39, 8\)"):
        agent.set_q(np.zeros((8, 39)))
    bad = np.zeros((39, 8))
    bad[3, 4] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        agent.set_q(bad)


def test_from_callbacks_takes_arrays():
    env = xsq.Env.from_callbacks(np.arange(5.0).reshape(5, 1), np.array([[-1.0], [1.0]]),
                                 lambda r: np.int64(0),
                                 lambda s, a, r: (np.int64(min(s + 1, 4)), np.float32(1.0),
                                                  np.bool_(s == 3)))
    assert env.reset() == (0, {})
    assert env.step(1)[:3] == (1, 1.0, False)


# ---- Gymnasium's API ----------------------------------------------------------------------------
def test_spaces():
    env = xsq.Env.create("frozenlake")
    obs_space, act_space = env.observation_space, env.action_space
    assert obs_space.n == 16 and act_space.n == 4
    assert env.observation_space is obs_space  # one object per environment
    if not spaces.HAVE_GYMNASIUM:
        assert isinstance(obs_space, spaces.FallbackDiscrete)
        assert repr(act_space) == "Discrete(4)"
    assert act_space.seed(7) == [7]
    draws = [act_space.sample() for _ in range(50)]
    assert all(act_space.contains(a) for a in draws) and set(map(int, draws)) == {0, 1, 2, 3}
    act_space.seed(7)
    assert [act_space.sample() for _ in range(50)] == draws
    assert act_space.contains(3) and act_space.contains(np.int64(0))
    assert not act_space.contains(4) and not act_space.contains(-1) and 2.0 not in act_space
    assert act_space.sample(mask=np.array([0, 0, 1, 0], dtype=np.int8)) == 2
    s, _ = env.reset(seed=0)
    assert obs_space.contains(s)


def test_fallback_space_alone():
    d = spaces.FallbackDiscrete(3, seed=1)
    assert d.n == 3 and d.start == 0 and d.shape == () and d.dtype == np.int64
    assert d == spaces.FallbackDiscrete(3) and d != spaces.FallbackDiscrete(4)
    assert 2 in d and 3 not in d and True not in d
    with pytest.raises(ValueError):
        spaces.FallbackDiscrete(0)


def test_reset_step_render_np_random():
    env = xsq.Env.create("frozenlake")
    assert env.metadata == {"render_modes": ["ansi"]} and env.render_mode == "ansi"
    assert env.render() == "SFFF\nFHFH\nFFFH\nHFFG\n"  # before reset: the bare layout
    s, info = env.reset(seed=5, options={})
    assert (s, info) == (0, {})
    assert env.render() == "@FFF\nFHFH\nFFFH\nHFFG\n"
    r1 = env.np_random.integers(1 << 30, size=3)
    env.reset(seed=5)
    assert np.array_equal(env.np_random.integers(1 << 30, size=3), r1)
    assert isinstance(env.np_random, np.random.Generator)
    with pytest.raises(TypeError):
        env.reset(5)  # keyword-only, as in Gymnasium
    with pytest.raises(TypeError, match="options"):
        env.reset(options=3)
    out = env.step(2)
    assert len(out) == 5 and isinstance(out[4], dict)
    assert env.render().count("@") == 1
    assert env.unwrapped is env
    grid = xsq.Env.from_map("S.#\n..G\n")
    grid.reset()
    assert grid.render() == "@.#\n..G\n"
    assert grid.layout() == "S.#\n..G\n"
    taxi = xsq.Env.create("taxi")
    taxi.reset(seed=1)
    assert taxi.render().count("@") == 1 and taxi.render().startswith("+---------+\n")
    cb = xsq.Env.from_callbacks([[0.0], [1.0]], [[0.0]], lambda r: 1,
                                lambda s, a, r: (0, 0.0, True))
    assert cb.render() == "state -\n"
    cb.reset()
    assert cb.render() == "state 1\n"


# ---- learn on the user's own environment --------------------------------------------------------
class Corridor:
    """A Gymnasium-style environment in Python: states 0..n-1, action 1 right, 0 left, the goal
    at n-1 (+10), -1 per step, truncated after 50 steps. Stateful."""

    def __init__(self, n=6):
        self.n = n
        self.observation_space = spaces.FallbackDiscrete(n)
        self.action_space = spaces.FallbackDiscrete(2)
        self.s, self.t, self.resets, self.seeds = 0, 0, 0, []

    def reset(self, *, seed=None, options=None):
        self.seeds.append(seed)
        self.s, self.t = 0, 0
        self.resets += 1
        return np.int64(self.s), {}

    def step(self, a):
        assert a in (0, 1)
        self.s = min(self.s + 1, self.n - 1) if a == 1 else max(self.s - 1, 0)
        self.t += 1
        done = self.s == self.n - 1
        return np.int64(self.s), (10.0 if done else -1.0), done, self.t >= 50, {}


def corridor_agent(n=6, algorithm="q", **cfg):
    env = xsq.Env.from_callbacks(np.arange(float(n)).reshape(n, 1), [[-1.0], [1.0]],
                                 lambda r: 0, lambda s, a, r: (0, 0.0, True), max_steps=50)
    return xsq.Agent(algorithm, env, dict({"epsilon.schedule": "constant",
                                           "epsilon.start": 0.3}, **cfg))


def test_learn_on_a_python_environment():
    agent = corridor_agent()
    env, ev = Corridor(), Corridor()
    seen = []
    curve = agent.learn(env, 3000, eval_env=ev, eval_every=500, eval_episodes=3,
                        on_eval=lambda step, mean: seen.append((step, mean)), seed=4)
    assert isinstance(curve, np.ndarray) and curve.shape == (7, 2)
    assert [tuple(p) for p in curve] == seen
    assert list(curve[:, 0]) == [0, 500, 1000, 1500, 2000, 2500, 3000]
    assert curve[-1, 1] == pytest.approx(10.0 - 4.0)  # five steps right
    assert agent.steps == 3000 and env.resets > 1 and env.seeds[0] == 4
    assert [agent.act(s, greedy=True) for s in range(5)] == [1] * 5
    # Reproducible from the seed.
    again = corridor_agent()
    assert np.array_equal(again.learn(Corridor(), 3000, eval_env=Corridor(), eval_every=500,
                                      eval_episodes=3, seed=4), curve)
    assert np.array_equal(again.q(), agent.q())
    # Stopping from on_eval, no evaluation without eval_env, and evaluation on an xsq.Env.
    assert agent.learn(Corridor(), 1000, eval_env=Corridor(), eval_every=100,
                       on_eval=lambda step, mean: step >= 200).shape == (3, 2)
    assert agent.learn(Corridor(), 100).shape == (0, 2)
    small = xsq.Env.from_map("S..G\n")
    a2 = xsq.Agent("q", small)
    c2 = a2.learn(small, 2000, eval_every=1000, eval_episodes=2)
    assert c2.shape == (3, 2) and c2[-1, 1] == small.solve()[1]


def test_learn_in_sarsa_order_and_cut_evaluations():
    # Q-learning does not need the next action (SARSA does); it takes it and ignores it, so the
    # on-policy loop (SARSA order, update with next_action) forced on it must learn as well.
    agent = corridor_agent()
    assert agent.needs_next_action is False
    agent.needs_next_action = True
    curve = agent.learn(Corridor(), 3000, eval_env=Corridor(), eval_every=1000, eval_episodes=2,
                        seed=2)
    assert curve[-1, 1] == pytest.approx(6.0) and agent.steps == 3000

    class Endless(Corridor):  # never terminates nor truncates
        def step(self, a):
            return np.int64(0), 0.0, False, False, {}

    c = corridor_agent().learn(Corridor(), 10, eval_env=Endless(), eval_every=5,
                               eval_episodes=2, max_eval_steps=7)
    assert c.shape == (3, 2) and (c[:, 1] == 0.0).all()


def test_learn_matches_the_update_rule():
    # learn() is act + update: replaying its transitions through update() gives the same table.
    class Recorder(Corridor):
        def __init__(self):
            super().__init__()
            self.log = []

        def step(self, a):
            before = int(self.s)
            out = super().step(a)
            self.log.append((before, a, out[1], int(out[0]), out[2]))
            return out

    rec = Recorder()
    agent = corridor_agent()
    agent.learn(rec, 500, seed=1)
    replay = corridor_agent()
    for s, a, r, s2, term in rec.log:
        replay.update(s, a, r, s2, term)
    assert np.array_equal(agent.q(), replay.q())


def one_state_agent(algorithm="q"):
    env = xsq.Env.from_callbacks([[0.0]], [[0.0]], lambda r: 0, lambda s, a, r: (0, 1.0, False),
                                 max_steps=50)
    return xsq.Agent(algorithm, env, {"alpha": 1.0, "gamma": 0.5})


def test_learn_bootstraps_through_a_truncation():
    # A truncation is not a terminal state: the update still bootstraps from the next state.
    # One state, one action, reward 1, every step truncated; alpha 1, gamma 0.5: Q = 1 after
    # the first step, 1 + 0.5 * 1 = 1.5 after the second (1.0 if truncated were terminated).
    class Truncating:
        def reset(self, seed=None):
            return 0, {}

        def step(self, a):
            assert a == 0
            return 0, 1.0, False, True, {}

    for algorithm in ("q", "sarsa"):  # the off-policy and the on-policy loops
        agent = one_state_agent(algorithm)
        agent.learn(Truncating(), 2)
        assert agent.q_value(0, 0) == 1.5, algorithm


def test_learn_gives_each_evaluation_its_own_seed():
    # Evaluation k's first reset is seeded from (seed, k): four evaluations, four seeds. The one
    # step's reward is derived from the seed the evaluation environment was reset with.
    class SeedReward:
        def __init__(self):
            self.seed = None

        def reset(self, seed=None):
            if seed is not None:
                self.seed = seed
            return 0, {}

        def step(self, a):
            return 0, float(self.seed % 1000003), True, False, {}

    class Plain(SeedReward):
        def step(self, a):
            return 0, 0.0, False, False, {}

    agent = one_state_agent()
    ev = SeedReward()
    curve = agent.learn(Plain(), 3, eval_env=ev, eval_every=1, eval_episodes=1, seed=7)
    assert list(curve[:, 0]) == [0, 1, 2, 3]
    assert len(set(curve[:, 1])) == 4, curve


def test_learn_errors():
    agent = corridor_agent()

    class Boom(Corridor):
        def step(self, a):
            raise LookupError("user step failed")

    with pytest.raises(LookupError, match="user step failed"):
        agent.learn(Boom(), 10)

    class BadObs(Corridor):
        def step(self, a):
            return 2**40, 0.0, False, False, {}

    with pytest.raises(OverflowError, match="observation"):
        agent.learn(BadObs(), 10)

    class OutOfRange(Corridor):
        def step(self, a):
            return 99, 0.0, False, False, {}

    with pytest.raises(IndexError):
        agent.learn(OutOfRange(), 10)
    with pytest.raises(OverflowError, match="steps"):
        agent.learn(Corridor(), 2**80)
    with pytest.raises(OverflowError, match="seed"):
        agent.learn(Corridor(), 10, seed=-1)
    with pytest.raises(ValueError, match="steps"):
        agent.learn(Corridor(), -1)

    def raising(step, mean):
        raise ZeroDivisionError("from on_eval")

    with pytest.raises(ZeroDivisionError):
        agent.learn(Corridor(), 100, eval_env=Corridor(), eval_every=10, on_eval=raising)
    assert agent.act(0) in (0, 1)


# ---- errors -------------------------------------------------------------------------------------
def test_values_out_of_range_are_value_errors():
    # A Config holds any value of the key's type; the range is checked where it is used.
    env = xsq.Env.scenario(1)
    with pytest.raises(ValueError, match="alpha") as e:
        xsq.Agent("q", env, xsq.Config({"alpha": 5.0}))
    assert isinstance(e.value, xsq.XsqValueError) and e.value.status == 3
    assert not isinstance(e.value, IndexError)
    with pytest.raises(ValueError, match="env.grid.cell_size"):
        xsq.Env.create("grid", {"env.grid.cell_size": 0})
    with pytest.raises(ValueError, match="env.grid.cell_size"):
        xsq.Env.scenario(1, {"env.grid.cell_size": 0})
    with pytest.raises(IndexError):
        xsq.Env.scenario(4)
    agent = xsq.Agent("q", env)
    with pytest.raises(ValueError, match="train.steps"):
        agent.train(env, steps=-1)
    with pytest.raises(ValueError, match="episodes"):
        agent.evaluate(env, episodes=0)
    # Ids stay IndexError.
    with pytest.raises(IndexError, match="state"):
        agent.act(39)
    with pytest.raises(IndexError):
        env.coords(-5)


@pytest.mark.parametrize("call, name", [
    (lambda agent, env: agent.act(2**40), "state"),
    (lambda agent, env: agent.act(-2**31 - 1, greedy=True), "state"),
    (lambda agent, env: agent.update(0, 2**32, 0.0, 1, False), "action"),
    (lambda agent, env: agent.update(0, 1, 0.0, 1, False, next_action=2**31), "next_action"),
    (lambda agent, env: agent.train(env, steps=2**80), "steps"),
    (lambda agent, env: agent.train(env, steps=10, eval_every=2**63), "eval_every"),
    (lambda agent, env: agent.train(env, steps=10, seed=-1), "seed"),
    (lambda agent, env: agent.train(env, steps=10, seed=2**64), "seed"),
    (lambda agent, env: agent.evaluate(env, seed=-1), "seed"),
    (lambda agent, env: agent.evaluate(env, episodes=2**31), "episodes"),
    (lambda agent, env: agent.seed(2**64), "seed"),
    (lambda agent, env: env.reset(seed=-1), "seed"),
    (lambda agent, env: env.reset(seed=2**64), "seed"),
    (lambda agent, env: env.step(np.int64(2**40)), "action"),
    (lambda agent, env: env.coords(2**31), "state"),
    (lambda agent, env: xsq.Config({"epsilon.steps": 2**63}), "epsilon.steps"),
    (lambda agent, env: xsq.Env.scenario(2**32 + 1), "k"),
])
def test_integers_out_of_the_c_range_overflow(call, name):
    env = xsq.Env.scenario(1)
    agent = xsq.Agent("q", env)
    with pytest.raises(OverflowError, match=name):
        call(agent, env)


def test_seeds_use_the_whole_uint64_range():
    env = xsq.Env.scenario(1)
    agent = xsq.Agent("q", env)
    env.reset(seed=2**64 - 1)
    a = agent.train(env, steps=200, eval_every=100, eval_episodes=1, seed=2**64 - 1)
    b = xsq.Agent("q", env).train(env, steps=200, eval_every=100, eval_episodes=1, seed=2**64 - 1)
    assert np.array_equal(a, b)
    agent.evaluate(env, seed=2**64 - 1)


def bad_reset_env():
    def reset(_random):
        raise LookupError("the user's reset")

    return xsq.Env.from_callbacks([[0.0], [1.0]], [[0.0]], reset,
                                  lambda s, a, r: (0, 0.0, False), max_steps=5)


def test_callback_exceptions_are_the_original_objects():
    env = bad_reset_env()
    with pytest.raises(LookupError, match="the user's reset") as e:
        env.reset()
    names = [f.name for f in traceback.extract_tb(e.value.__traceback__)]
    assert "reset" in names and "c_reset" in names  # the user's frame is in the traceback

    class Mine(Exception):
        pass

    raised = Mine("step")
    feats = [[0.0], [1.0]]

    def step(s, a, r):
        raise raised

    env = xsq.Env.from_callbacks(feats, [[0.0]], lambda r: 0, step, max_steps=5)
    env.reset()
    with pytest.raises(Mine) as e:
        env.step(0)
    assert e.value is raised
    agent = xsq.Agent("q", env)
    with pytest.raises(Mine) as e:
        agent.train(env, steps=10)
    assert e.value is raised
    with pytest.raises(Mine):
        agent.evaluate(env)
    # The agent is fine afterwards, and no stale exception is left behind.
    assert agent.act(0) == 0
    assert _lib.take() is None
    bad_state = xsq.Env.from_callbacks(feats, [[0.0]], lambda r: 2**40, step)
    with pytest.raises(OverflowError, match="reset"):
        bad_state.reset()


def test_on_eval_exceptions_propagate():
    env = xsq.Env.scenario(1)
    agent = xsq.Agent("q", env)
    calls = []

    def on_eval(step, mean):
        calls.append(step)
        if step == 1000:
            raise ValueError("stop here")

    with pytest.raises(ValueError, match="stop here") as e:
        agent.train(env, steps=5000, eval_every=500, eval_episodes=1, on_eval=on_eval)
    assert calls == [0, 500, 1000] and agent.steps == 1000
    assert "on_eval" in [f.name for f in traceback.extract_tb(e.value.__traceback__)]
    curve = agent.train(env, steps=500, eval_every=500, eval_episodes=1)
    assert curve.shape == (2, 2)
    # A true return still stops normally.
    assert agent.train(env, steps=5000, eval_every=500, eval_episodes=1,
                       on_eval=lambda s, m: s >= 500).shape == (2, 2)


def test_cancelled_status():
    env = xsq.Env.scenario(1)
    agent = xsq.Agent("q", env)
    fn = _lib.PROGRESS_FN(lambda _u, step: 1)
    with pytest.raises(xsq.XsqRuntimeError, match="cancelled after 10 steps") as e:
        _lib.check(_lib.lib.xsq_agent_train_progress(agent.handle, env.handle, None,
                                                     _lib.EVAL_FN(0), fn, 10, None))
    assert e.value.status == 24
    assert agent.steps == 10


def test_closed_handles_raise():
    env = xsq.Env.scenario(1)
    agent = xsq.Agent("q", env)
    agent.close()
    for call in (lambda: agent.act(0), lambda: agent.update(0, 0, 0.0, 1, False),
                 lambda: agent.q(), lambda: agent.learn(Corridor(), 1)):
        with pytest.raises(xsq.XsqRuntimeError, match="closed"):
            call()
    env.close()
    with pytest.raises(xsq.XsqRuntimeError, match="closed"):
        env.step(0)
    with pytest.raises(xsq.XsqRuntimeError, match="closed"):
        env.reset()


# ---- Ctrl-C -------------------------------------------------------------------------------------
CHILD = textwrap.dedent("""
    import sys, time
    import xsq
    sys.path.insert(0, {here!r})
    from test_pythonic import Corridor, corridor_agent
    mode = sys.argv[1]
    if mode == "train":
        env = xsq.Env.scenario(3)
        agent = xsq.Agent("xsq", env)
        run = lambda: agent.train(env, steps=10**12, eval_every=0)
    elif mode == "callbacks":  # train() on an environment whose reset and step are Python
        env = xsq.Env.from_callbacks([[0.0], [1.0], [2.0]], [[-1.0], [1.0]], lambda r: 0,
                                     lambda s, a, r: (min(s + a, 2), -1.0, s + a >= 2),
                                     max_steps=20)
        agent = xsq.Agent("q", env)
        # 10**8 steps, not more: train() reserves its curve (steps / eval_every points) up front.
        run = lambda: agent.train(env, steps=10**8, eval_every=1000, eval_episodes=1)
    else:
        agent = corridor_agent()
        run = lambda: agent.learn(Corridor(), 10**12)
    print("ready", flush=True)
    try:
        run()
    except KeyboardInterrupt:
        print("interrupted %.6f" % time.monotonic(), flush=True)
    else:
        print("not interrupted", flush=True)
        sys.exit(1)
    # The agent is usable afterwards.
    steps = agent.steps
    assert steps > 0
    if mode != "learn":
        agent.act(0)
        agent.train(env, steps=100, eval_every=0)
    else:
        agent.learn(Corridor(), 100)
    assert agent.steps == steps + 100
    print("usable", flush=True)
""")


@pytest.mark.parametrize("mode", ["train", "callbacks", "learn"])
def test_ctrl_c_stops_within_half_a_second(mode, tmp_path):
    err = open(tmp_path / "stderr", "w+")
    child = subprocess.Popen([sys.executable, "-c", CHILD.format(here=HERE), mode],
                             stdout=subprocess.PIPE, stderr=err, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"
        time.sleep(0.3)
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        line = child.stdout.readline().split()
        err.seek(0)
        assert line and line[0] == "interrupted", (line, err.read())
        delay = float(line[1]) - sent
        print("%s: KeyboardInterrupt %.1f ms after SIGINT" % (mode, delay * 1000))
        assert delay < 0.5, "KeyboardInterrupt %.3f s after SIGINT" % delay
        rest = child.stdout.read()  # the same buffered reader: nothing is lost
        child.wait(timeout=120)
        err.seek(0)
        assert child.returncode == 0 and rest.strip() == "usable", err.read()
    finally:
        err.close()
        if child.poll() is None:
            child.kill()
            child.wait()


def test_seed_keys_take_the_whole_uint64_range():
    # One rule with the C library: a seed key holds [0, 2**64) (as the int64 with the same bits);
    # outside it OverflowError naming the key, as for every seed argument.
    env = xsq.Env.scenario(1)
    for key in ("seed", "train.seed"):
        for seed in (0, 2**63, 2**64 - 1):
            c = xsq.Config({key: seed})
            assert c[key] == seed
        c = xsq.Config({key: 5})
        for bad in (-1, 2**64):
            with pytest.raises(OverflowError, match="'%s'" % key):
                c[key] = bad
            assert c[key] == 5
    # The same stream as the seed argument.
    a = xsq.Agent("q", env, xsq.Config({"seed": 2**64 - 1}))
    b = xsq.Agent("q", env)
    b.seed(2**64 - 1)
    assert [a.act(0) for _ in range(100)] == [b.act(0) for _ in range(100)]


class _Space:
    def __init__(self, n):
        self.n = n


def test_learn_refuses_an_environment_of_another_size_up_front():
    # A taxi agent on a 16-state, 4-action environment: refused before any step, naming both
    # shapes (it used to fail inside the loop, or in Gymnasium with KeyError 4).
    agent = xsq.Agent("q", xsq.Env.create("taxi"))
    other = Corridor()
    other.observation_space, other.action_space = _Space(16), _Space(4)
    with pytest.raises(ValueError, match="env has 16 states and 4 actions, the agent 500 "
                                         "states and 6 actions"):
        agent.learn(other, 100)
    assert agent.steps == 0
    with pytest.raises(ValueError, match="env has 48 states and 4 actions"):
        agent.learn(xsq.Env.create("cliffwalking"), 100)
    small = corridor_agent()  # 6 states, 2 actions
    ev = Corridor()
    ev.observation_space, ev.action_space = _Space(7), _Space(2)
    with pytest.raises(ValueError, match="eval_env has 7 states and 2 actions"):
        small.learn(Corridor(), 100, eval_env=ev, eval_every=50)
    # An environment that states its size, rightly, is accepted; one that states nothing is
    # checked observation by observation as before.
    ok = Corridor()
    ok.observation_space, ok.action_space = _Space(6), _Space(2)
    assert small.learn(ok, 100).shape == (0, 2)
    assert small.learn(Corridor(), 100).shape == (0, 2)
