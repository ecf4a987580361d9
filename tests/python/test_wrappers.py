"""xsq.wrappers.Discretize: bins, state ids, features, actions, errors, Agent and learn, and the
cross-check with the built-in mountaincar."""

import math
import time

import numpy as np
import pytest

import xsq
from xsq.wrappers import Discretize


# ---- stand-ins for Gymnasium's spaces and a continuous task -------------------------------------
class Box:
    """A Box-like space: low, high, shape, dtype (what Discretize reads)."""

    def __init__(self, low, high, shape=None, dtype=np.float64):
        self.dtype = np.dtype(dtype)
        shape = np.shape(low) if shape is None else tuple(shape)
        self.shape = shape
        self.low = np.broadcast_to(np.asarray(low, dtype=self.dtype), shape).copy()
        self.high = np.broadcast_to(np.asarray(high, dtype=self.dtype), shape).copy()


class DiscreteSpace:
    """A Discrete-like space: n and start."""

    def __init__(self, n, start=0):
        self.n, self.start = n, start


class MountainCar:
    """MountainCar written from its equations: 3 pushes (0 left, 1 none, 2 right), reward -1 per
    step, terminated at position >= 0.5 with velocity >= 0, truncated after max_steps steps. The
    start is uniform in [-0.6, -0.4] with velocity 0, or `start` (position, velocity). Observations
    are float64 (position, velocity)."""

    force, gravity = 0.001, 0.0025
    min_position, max_position, max_speed, goal = -1.2, 0.6, 0.07, 0.5

    def __init__(self, start=None, max_steps=200):
        self.observation_space = Box([-1.2, -0.07], [0.6, 0.07])
        self.action_space = DiscreteSpace(3)
        self.start, self.max_steps = start, max_steps
        self.rng = np.random.default_rng()
        self.state = None
        self.actions = []  # every action received, as received

    def reset(self, seed=None, options=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        if self.start is None:
            self.state = (float(self.rng.uniform(-0.6, -0.4)), 0.0)
        else:
            self.state = (float(self.start[0]), float(self.start[1]))
        self.t = 0
        return np.array(self.state), {"reset": True}

    def step(self, action):
        self.actions.append(action)
        assert action in (0, 1, 2)
        position, velocity = self.state
        velocity += (action - 1) * self.force + math.cos(3 * position) * (-self.gravity)
        velocity = min(max(velocity, -self.max_speed), self.max_speed)
        position += velocity
        position = min(max(position, self.min_position), self.max_position)
        if position == self.min_position and velocity < 0:
            velocity = 0.0
        self.state = (position, velocity)
        self.t += 1
        terminated = bool(position >= self.goal and velocity >= 0)
        return np.array(self.state), -1.0, terminated, self.t >= self.max_steps, {"t": self.t}


class BoxActions:
    """A task with a Box observation (3 values) and a Box action of `shape`: the observation is
    set by reset(options={"obs": ...}) and stays; each step records the action."""

    def __init__(self, shape=(1,), low=-2.0, high=2.0, dtype=np.float32, obs_low=0.0,
                 obs_high=1.0):
        self.observation_space = Box(np.full(3, obs_low), np.full(3, obs_high))
        self.action_space = Box(low, high, shape, dtype)
        self.obs = np.zeros(3)
        self.received = []

    def reset(self, seed=None, options=None):
        if options is not None:
            self.obs = np.asarray(options["obs"], dtype=float)
        return self.obs.copy(), {}

    def step(self, action):
        self.received.append(action)
        return self.obs.copy(), 0.5, False, False, {}


def box_task(low, high, action_space=None):
    """A BoxActions whose observation Box has the given bounds, with `action_space` (default:
    Discrete(2))."""
    env = BoxActions()
    env.observation_space = Box(low, high)
    env.obs = np.zeros(np.shape(low))
    env.action_space = DiscreteSpace(2) if action_space is None else action_space
    return env


# ---- bins ---------------------------------------------------------------------------------------
def test_bin_boundaries_edges_outside_and_high():
    d = Discretize(box_task([0.0], [1.0]), bins=4)
    cases = {0.0: 0, 0.2499: 0, 0.25: 1, 0.5: 2, 0.7499: 2, 0.75: 3, 0.99: 3,
             1.0: 3,                      # v == high is the last bin
             1.5: 3, 1e300: 3, np.inf: 3,  # above: the last bin
             -0.01: 0, -np.inf: 0}         # below: the first bin
    for v, k in cases.items():
        assert d.observation([v]) == k, v
        assert d.bin_indices(np.array([v])).tolist() == [k]


def test_bin_formula_order_in_float64():
    # low = -1.2, high = 0.6, n = 10: values where the order matters. By (v - low) / (high -
    # low) * n these are bins 3, 6 and 7; (v - low) / ((high - low) / n) gives 2 and 5 for the
    # first two, (v - low) * n / (high - low) 6 for the third.
    d = Discretize(box_task([-1.2], [0.6]), bins=10)
    assert d.observation([-0.66]) == 3
    assert d.observation([-0.12000000000000001]) == 6
    assert d.observation([0.05999999999999983]) == 7
    rng = np.random.default_rng(5)
    vs = np.concatenate([rng.uniform(-1.3, 0.7, 2000), -1.2 + 0.18 * np.arange(11)])
    for v in vs:
        expect = min(max(math.floor((v - (-1.2)) / (0.6 - (-1.2)) * 10), 0), 9)
        assert d.observation([v]) == expect, v


def test_one_bin_and_per_dimension_bins():
    d = Discretize(box_task([0, 0, 0], [1, 1, 1]), bins=[1, 2, 5])
    assert d.bins == (1, 2, 5) and d.num_states == 10
    assert d.bin_indices([0.9, 0.9, 0.9]).tolist() == [0, 1, 4]
    assert d.bin_indices([0.0, 0.49, 0.2]).tolist() == [0, 0, 1]


def test_low_high_override_and_none_entries():
    env = box_task([-np.inf, 0.0], [np.inf, 10.0])
    d = Discretize(env, bins=5, low=[-1, None], high=[1.0, None])
    assert d.low.tolist() == [-1.0, 0.0] and d.high.tolist() == [1.0, 10.0]
    assert d.bin_indices([0.0, 3.0]).tolist() == [2, 1]
    d2 = Discretize(box_task([0.0, 0.0], [1.0, 1.0]), bins=2, low=-1.0, high=3.0)
    assert d2.low.tolist() == [-1.0, -1.0] and d2.high.tolist() == [3.0, 3.0]
    assert d2.bin_indices([0.9, 1.1]).tolist() == [0, 1]


def test_mixed_radix_first_dimension_most_significant():
    d = Discretize(box_task([0, 0, 0], [1, 1, 1]), bins=[2, 3, 4])
    assert d.num_states == 24 and d.observation_space.n == 24
    # bins (1, 2, 3) -> 1 * 12 + 2 * 4 + 3 = 23; (1, 0, 0) -> 12; (0, 1, 0) -> 4; (0, 0, 1) -> 1
    assert d.observation([0.75, 0.9, 0.9]) == 23
    assert d.observation([0.75, 0.0, 0.0]) == 12
    assert d.observation([0.0, 0.5, 0.0]) == 4
    assert d.observation([0.0, 0.0, 0.3]) == 1
    ids = sorted({d.observation([(i + .5) / 2, (j + .5) / 3, (k + .5) / 4])
                  for i in range(2) for j in range(3) for k in range(4)})
    assert ids == list(range(24))
    assert d.state_bins(23).tolist() == [1, 2, 3]
    assert d.state_bins([4, 12]).tolist() == [[0, 1, 0], [1, 0, 0]]


def test_multidimensional_observation_is_flattened_in_c_order():
    env = box_task(np.zeros((2, 2)), np.ones((2, 2)))
    d = Discretize(env, bins=[[2, 3], [4, 5]])
    assert d.bins == (2, 3, 4, 5)
    assert d.bin_indices([[0.9, 0.0], [0.0, 0.9]]).tolist() == [1, 0, 0, 4]


# ---- features -----------------------------------------------------------------------------------
def test_state_features_are_bin_centres_in_id_order():
    d = Discretize(box_task([-5, 0], [5, 1]), bins=[2, 3])
    xs = d.state_features()
    assert xs.shape == (6, 2) and xs.dtype == np.float64
    expect = [[0.25, 1 / 6], [0.25, 0.5], [0.25, 5 / 6], [0.75, 1 / 6], [0.75, 0.5], [0.75, 5 / 6]]
    np.testing.assert_allclose(xs, expect, rtol=0, atol=1e-15)
    assert (xs > 0).all() and (xs < 1).all()
    for s in range(6):  # the centre of a state's cell maps back to that state
        centre = d.low + xs[s] * (d.high - d.low)
        assert d.observation(centre) == s


def test_state_features_of_a_million_states_are_vectorised():
    d = Discretize(box_task([0, 0], [1, 1]), bins=1000)
    t0 = time.perf_counter()
    xs = d.state_features()
    took = time.perf_counter() - t0
    assert xs.shape == (10**6, 2)
    assert xs[0].tolist() == [0.0005, 0.0005] and xs[-1].tolist() == [0.9995, 0.9995]
    assert xs[1234].tolist() == [(1 + 0.5) / 1000, (234 + 0.5) / 1000]
    assert took < 2.0, "a Python loop over states? %.2f s" % took
    agent = xsq.Agent("q", d)
    assert agent.num_states == 10**6 and agent.num_actions == 2


def test_discrete_action_features_default_and_given():
    env = box_task([0], [1], action_space=DiscreteSpace(5))
    d = Discretize(env, bins=2)
    assert d.num_actions == 5 and d.action_space.n == 5
    np.testing.assert_allclose(d.action_features(), [[-1], [-0.5], [0], [0.5], [1]])
    d = Discretize(box_task([0], [1], action_space=DiscreteSpace(1)), bins=2)
    assert d.action_features().tolist() == [[0.0]]
    d = Discretize(box_task([0], [1], action_space=DiscreteSpace(3)), bins=2,
                   actions=[-2.0, 0.0, 0.5])
    np.testing.assert_allclose(d.action_features(), [[-1], [0], [0.25]])
    np.testing.assert_allclose(d.action_values, [[-2], [0], [0.5]])
    d = Discretize(box_task([0], [1], action_space=DiscreteSpace(2)), bins=2,
                   actions=[[1, -4], [2, 0]])
    np.testing.assert_allclose(d.action_features(), [[0.25, -1], [0.5, 0]])


def test_discrete_action_ids_are_passed_with_start():
    env = box_task([0], [1], action_space=DiscreteSpace(3, start=-1))
    d = Discretize(env, bins=2)
    d.reset(options={"obs": [0.7]})
    for a in (0, 1, 2, np.int64(2)):
        d.step(a)
    assert env.received == [-1, 0, 1, 1]
    with pytest.raises(IndexError, match="action 3"):
        d.step(3)
    with pytest.raises(TypeError, match="action"):
        d.step(1.0)


def test_box_actions_evenly_spaced_values_are_passed():
    env = BoxActions(shape=(1,), low=-2.0, high=2.0, dtype=np.float32)
    d = Discretize(env, bins=3, actions=5)
    assert d.num_actions == 5
    np.testing.assert_allclose(d.action_values, [[-2], [-1], [0], [1], [2]])
    np.testing.assert_allclose(d.action_features(), [[-1], [-0.5], [0], [0.5], [1]])
    d.reset()
    for a in range(5):
        d.step(a)
    for a, value in enumerate(env.received):
        assert isinstance(value, np.ndarray) and value.shape == (1,) and value.dtype == np.float32
        assert value[0] == -2.0 + a
    env.received[0][0] = 99.0  # the env got its own array
    d.step(0)
    assert env.received[-1][0] == -2.0


def test_box_actions_explicit_values_of_a_vector_box():
    env = BoxActions(shape=(2,), low=[-1.0, 0.0], high=[1.0, 4.0], dtype=np.float64)
    d = Discretize(env, bins=2, actions=[[-1, 0], [0.5, 4], [0, 2]])
    np.testing.assert_allclose(d.action_features(), [[-0.25, 0], [0.125, 1], [0, 0.5]])
    d.reset()
    d.step(1)
    assert env.received[-1].tolist() == [0.5, 4.0] and env.received[-1].dtype == np.float64
    with pytest.raises(ValueError, match="actions=3 needs a Box action space of one element"):
        Discretize(env, bins=2, actions=3)
    with pytest.raises(ValueError, match=r"actions\[1\] is outside the action Box"):
        Discretize(env, bins=2, actions=[[0, 0], [0, 5]])
    with pytest.raises(ValueError, match="each value must have 2 element"):
        Discretize(env, bins=2, actions=[0.0, 1.0])


def test_reset_and_step_return_ids_and_raw_observation():
    env = MountainCar(start=(-0.5, 0.0))
    d = Discretize(env, bins=10, actions=[-1, 0, 1])
    s, info = d.reset(seed=3)
    assert s.__class__ is int and info["reset"] is True
    assert info["observation"].tolist() == [-0.5, 0.0]
    assert s == 3 * 10 + 5  # position bin 3 ((-0.5 + 1.2) / 1.8 * 10 = 3.9), velocity bin 5
    s2, r, term, trunc, info = d.step(2)
    assert env.actions == [2] and r == -1.0 and not term and not trunc and info["t"] == 1
    assert s2 == d.observation(info["observation"]) and s2.__class__ is int
    assert d.unwrapped is env and env.state == tuple(info["observation"])


# ---- errors -------------------------------------------------------------------------------------
def test_bad_bins():
    env = box_task([0, 0], [1, 1])
    for bins, exc, msg in [(0, ValueError, "bins must be >= 1"),
                           ([2, 0], ValueError, r"bins\[1\] must be >= 1"),
                           ([2, 2, 2], ValueError, "bins has 3 values for 2"),
                           ([2], ValueError, "bins has 1 values for 2"),
                           (2.5, TypeError, "bins must be an integer"),
                           (True, TypeError, "bins must be an integer"),
                           ([2, "3"], TypeError, r"bins\[1\] must be an integer"),
                           ("10", TypeError, "bins must be an int")]:
        with pytest.raises(exc, match=msg):
            Discretize(env, bins=bins)
    with pytest.raises(ValueError, match="more than 2..31 - 1"):
        Discretize(env, bins=[2**16, 2**16])


def test_non_finite_bounds_must_be_given():
    env = box_task([-1.0, -np.inf], [1.0, 1.0])
    with pytest.raises(ValueError, match=r"dimension 1: observation_space.low\[1\] is -inf; give "
                                         r"low"):
        Discretize(env, bins=3)
    with pytest.raises(ValueError, match=r"dimension 1: observation_space.low\[1\]"):
        Discretize(env, bins=3, low=[-2.0, None])
    env = box_task([0.0, 0.0], [np.nan, 1.0])
    with pytest.raises(ValueError, match=r"dimension 0: observation_space.high\[0\] is nan"):
        Discretize(env, bins=3)
    with pytest.raises(ValueError, match=r"high\[1\] is inf: not finite"):
        Discretize(box_task([0, 0], [1, 1]), bins=3, high=[1, np.inf])
    d = Discretize(box_task([-1.0, -np.inf], [1.0, 1.0]), bins=3, low=[None, -5])
    assert d.low.tolist() == [-1.0, -5.0]


def test_low_not_below_high_and_wrong_lengths():
    env = box_task([0, 0], [1, 1])
    with pytest.raises(ValueError, match="dimension 1: low 1.0 must be below high 1.0"):
        Discretize(env, bins=3, low=[0, 1])
    with pytest.raises(ValueError, match="dimension 0: low 2.0 must be below high 1.0"):
        Discretize(env, bins=3, low=2.0)
    with pytest.raises(ValueError, match="low has 3 values for 2"):
        Discretize(env, bins=3, low=[0, 0, 0])
    with pytest.raises(ValueError, match="high has 1 values for 2"):
        Discretize(env, bins=3, high=[5])
    with pytest.raises(TypeError, match=r"low\[0\] must be a number"):
        Discretize(env, bins=3, low=["a", 0])
    d = Discretize(env, bins=3)
    with pytest.raises(ValueError, match="observation has 3 values, not 2"):
        d.observation([0, 0, 0])
    with pytest.raises(ValueError, match=r"observation\[1\] is NaN"):
        d.observation([0, np.nan])


def test_spaces_that_are_not_box_or_discrete():
    env = MountainCar()
    env.observation_space = DiscreteSpace(4)
    with pytest.raises(TypeError, match="observation_space is a Box.*not DiscreteSpace"):
        Discretize(env, bins=3)
    env = MountainCar()
    env.action_space = object()
    with pytest.raises(TypeError, match="action_space is a Discrete.*not object"):
        Discretize(env, bins=3)
    with pytest.raises(TypeError, match="observation_space is a Box.*not NoneType"):
        Discretize(object(), bins=3)


def test_bad_actions():
    with pytest.raises(ValueError, match="actions has 2 values for a Discrete action space of 3"):
        Discretize(MountainCar(), bins=3, actions=[-1, 1])
    with pytest.raises(TypeError, match="actions must be the sequence of the 3 actions"):
        Discretize(MountainCar(), bins=3, actions=3)
    with pytest.raises(ValueError, match=r"actions\[1\] is not finite"):
        Discretize(MountainCar(), bins=3, actions=[-1, np.nan, 1])
    box = BoxActions()
    with pytest.raises(ValueError, match="actions is required for a Box action space"):
        Discretize(box, bins=3)
    with pytest.raises(ValueError, match="actions must be >= 2 evenly spaced values, not 1"):
        Discretize(box, bins=3, actions=1)
    with pytest.raises(ValueError, match="actions=4 needs finite action_space bounds"):
        Discretize(BoxActions(low=-np.inf), bins=3, actions=4)
    with pytest.raises(TypeError, match="actions must be an int or a sequence"):
        Discretize(box, bins=3, actions=2.0)


# ---- with libxsq --------------------------------------------------------------------------------
def test_xsq_env_carries_the_features_only():
    d = Discretize(MountainCar(), bins=[4, 5], actions=[-1, 0, 1])
    e = d.xsq_env
    assert isinstance(e, xsq.Env) and e is d.xsq_env
    assert e.num_states == 20 and e.num_actions == 3
    np.testing.assert_array_equal(e.state_features(), d.state_features())
    np.testing.assert_array_equal(e.action_features(), [[-1], [0], [1]])
    with pytest.raises(RuntimeError, match="step the Discretize itself"):
        e.reset()


def test_agent_accepts_the_wrapper_and_not_other_objects():
    d = Discretize(MountainCar(), bins=[4, 5], actions=[-1, 0, 1])
    agent = xsq.Agent("xsq", d, {"xsq.delta": 0.8})
    assert (agent.num_states, agent.num_actions) == (20, 3)

    class Fake:
        xsq_env = "not an Env"

    for other in (object(), Fake()):
        with pytest.raises(TypeError, match="Agent needs an xsq.Env"):
            xsq.Agent("q", other)


def test_agent_save_and_load_with_the_wrapper(tmp_path):
    d = Discretize(MountainCar(), bins=[4, 5], actions=[-1, 0, 1])
    agent = xsq.Agent("q", d)
    agent.learn(d, 300, seed=2)
    agent.save(tmp_path / "a.ckpt")
    again = xsq.Agent.load(tmp_path / "a.ckpt", Discretize(MountainCar(), bins=[4, 5],
                                                           actions=[-1, 0, 1]))
    np.testing.assert_array_equal(again.q(), agent.q())
    with pytest.raises(xsq.XsqValueError):
        xsq.Agent.load(tmp_path / "a.ckpt", Discretize(MountainCar(), bins=[5, 4],
                                                       actions=[-1, 0, 1]))


class Recording(Discretize):
    """A Discretize that records the (state, action) pairs it is stepped from."""

    def reset(self, **kwargs):
        self.s, info = super().reset(**kwargs)
        return self.s, info

    def step(self, action):
        self.pairs.add((self.s, action))
        self.s, *rest = super().step(action)
        return (self.s, *rest)


def learn_mountaincar(algorithm, seed, steps=3000):
    """(Q-table, curve, the MountainCar, the (state, action) pairs stepped) of `algorithm`
    learning on a discretised MountainCar, evaluated on another one."""
    env = Recording(MountainCar(), bins=[8, 16], actions=[-1, 0, 1])
    env.pairs = set()
    evaluation = Discretize(MountainCar(), bins=[8, 16], actions=[-1, 0, 1])
    agent = xsq.Agent(algorithm, env, {"alpha": 0.5})
    curve = agent.learn(env, steps, eval_env=evaluation, eval_every=1000, eval_episodes=2,
                        seed=seed)
    return agent.q(), curve, env.env, env.pairs


@pytest.mark.parametrize("algorithm", ["q", "sarsa"])
def test_learn_on_a_python_mountaincar(algorithm):
    t0 = time.perf_counter()
    q1, curve1, car, pairs = learn_mountaincar(algorithm, seed=7)
    q2, curve2, _, _ = learn_mountaincar(algorithm, seed=7)
    q3, _, _, _ = learn_mountaincar(algorithm, seed=8)
    assert time.perf_counter() - t0 < 5.0
    assert len(car.actions) == 3000 and set(car.actions) == {0, 1, 2}
    np.testing.assert_array_equal(q1, q2)  # the same seed, the same run
    np.testing.assert_array_equal(curve1, curve2)
    assert not np.array_equal(q1, q3)
    assert curve1[:, 0].tolist() == [0, 1000, 2000, 3000]
    # every greedy episode pays -1 a step and is cut at 200 steps at the latest
    assert ((curve1[:, 1] >= -200) & (curve1[:, 1] <= -1)).all()
    # reward -1 from Q = 0: exactly the values of the pairs stepped from are negative, the
    # others stay 0 (the agent learned on the wrapper's state and action ids)
    assert q1.max() == 0.0 and len(pairs) >= 10
    assert {(int(s), int(a)) for s, a in np.argwhere(q1 < 0)} == pairs


def test_learn_without_eval_env_does_not_evaluate():
    env = Discretize(MountainCar(), bins=6, actions=[-1, 0, 1])
    agent = xsq.Agent("q", env)
    curve = agent.learn(env, 500, eval_every=100, seed=1)
    assert curve.shape == (0, 2)
    assert len(env.env.actions) == 500 and agent.steps == 500


# ---- the built-in mountaincar follows the same conventions --------------------------------------
def test_matches_builtin_mountaincar():
    builtin = xsq.Env.create("mountaincar", {"env.mountaincar.bins": "10",
                                             "env.mountaincar.start": "-0.5,0"})
    car = MountainCar(start=(-0.5, 0.0))
    wrapped = Discretize(car, bins=10, actions=[-1, 0, 1])
    assert (builtin.num_states, builtin.num_actions) == (wrapped.num_states, 3) == (100, 3)
    np.testing.assert_allclose(builtin.state_features(), wrapped.state_features(),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(builtin.action_features(), wrapped.action_features(),
                               rtol=0, atol=1e-12)
    s_b, _ = builtin.reset(seed=0)
    s_w, info = wrapped.reset(seed=0)
    assert s_b == s_w
    states, ends = {s_w}, 0
    for t in range(300):
        # push with the velocity, every fifth step no push: two episodes reach the goal
        a = 1 if t % 5 == 4 else (2 if info["observation"][1] >= 0 else 0)
        got_b = builtin.step(a)[:4]
        s_w, r, term, trunc, info = wrapped.step(a)
        assert got_b == (s_w, r, term, trunc), "step %d, action %d" % (t, a)
        states.add(s_w)
        if term or trunc:
            ends += term
            s_w, info = wrapped.reset()
            assert builtin.reset()[0] == s_w
    assert ends == 2 and len(states) >= 15
