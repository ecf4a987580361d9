"""xsq.gym: libxsq's environments with Gymnasium's behaviour.

Run twice by ctest: in python.binding without Gymnasium (XsqEnv over xsq.gym's own base class;
the registration tests are skipped), and in python.gym with the stand-in Gymnasium of
tests/python/gymnasium_standin on PYTHONPATH (XSQ_TEST_GYMNASIUM_STANDIN=1), where XsqEnv is a
gymnasium.Env and gymnasium.make("xsq/...") works. docs/python.md gives the command that runs the
real Gymnasium's check_env and wrappers by hand."""

import os

import numpy as np
import pytest

import xsq
from xsq import gym as xgym

STANDIN = os.environ.get("XSQ_TEST_GYMNASIUM_STANDIN") == "1"


def test_the_stand_in_is_the_gymnasium_in_use_when_asked():
    if STANDIN:
        import gymnasium
        assert xgym.HAVE_GYMNASIUM and gymnasium.__version__.endswith("standin")
        assert issubclass(xgym.XsqEnv, gymnasium.Env)
        assert issubclass(xgym.EpisodeEndedError, gymnasium.error.ResetNeeded)
        assert xsq.spaces.Discrete is gymnasium.spaces.Discrete
    else:
        assert xgym.HAVE_GYMNASIUM == (xsq.spaces.Discrete is not xsq.spaces.FallbackDiscrete)


# ---- the adapter --------------------------------------------------------------------------------
def test_metadata_spaces_render():
    env = xgym.XsqEnv("frozenlake", render_mode="ansi")
    assert env.metadata == {"render_modes": ["ansi"], "render_fps": 4}
    assert env.observation_space.n == 16 and env.action_space.n == 4
    assert env.unwrapped is env and env.spec is None
    s, _ = env.reset(seed=0)
    assert env.render().splitlines()[0] == "@FFF"
    assert xgym.XsqEnv("taxi").render() is None  # render_mode None: nothing, as Gymnasium's
    with pytest.raises(ValueError, match="render_mode must be None or one of"):
        xgym.XsqEnv("taxi", render_mode="human")


def test_keys_as_keyword_arguments():
    assert xgym.XsqEnv("frozenlake", map="8x8").observation_space.n == 64
    assert xgym.XsqEnv("frozenlake", map_name="8x8").observation_space.n == 64
    dry = xgym.XsqEnv("frozenlake", is_slippery=False)
    dry.reset(seed=1)
    assert dry.step(2)[0] == 1  # RIGHT from 0 is 1, always
    assert xgym.XsqEnv("taxi", max_steps=7).max_steps == 7
    with pytest.raises(TypeError, match=r"'frozenlake' got an unexpected keyword argument "
                                        r"'colour' \(its keys: desc, map, max_steps, "
                                        r"reward_schedule, slippery, success_rate\)"):
        xgym.XsqEnv("frozenlake", colour=1)
    # Gymnasium's toy-text options by their Gymnasium names: desc as a list of rows,
    # success_rate; cliffwalking's is_slippery; Taxi-v4's is_rainy, fickle_passenger.
    lake = xgym.XsqEnv("frozenlake", desc=["SFF", "FHF", "FFG"], success_rate=0.8)
    assert lake.observation_space.n == 9
    assert [(round(p, 12), s) for p, s, _, _ in lake.P[0][2]] == [(0.1, 3), (0.8, 1), (0.1, 0)]
    # Gymnasium's reward_schedule as a tuple (goal, hole, frozen), as the string form does.
    scheduled = xgym.XsqEnv("frozenlake", map_name="4x4", is_slippery=False,
                            reward_schedule=(2, -1, -0.25))
    assert [r for _, _, r, _ in scheduled.P[14][2]] == [2.0]  # RIGHT from 14 is the goal
    assert [r for _, _, r, _ in scheduled.P[4][2]] == [-1.0]  # RIGHT from 4 is the hole 5
    assert [r for _, _, r, _ in scheduled.P[4][1]] == [-0.25]  # DOWN from 4 is frozen 8
    with pytest.raises(ValueError, match="reward_schedule"):
        xgym.XsqEnv("frozenlake", reward_schedule=(1, 0))
    cliff = xgym.XsqEnv("cliffwalking", is_slippery=True)
    assert [s for _, s, _, _ in cliff.P[36][1]] == [24, 36, 36]
    assert [p for p, _, _, _ in xgym.XsqEnv("taxi", is_rainy=True).P[328][0]][0] == 0.8
    assert not xgym.XsqEnv("taxi", fickle_passenger=True).xsq_env.has_model
    with pytest.raises(ValueError, match="unknown xsq environment 'lake'"):
        xgym.XsqEnv("lake")
    with pytest.raises(TypeError, match="apply only when creating by name"):
        xgym.XsqEnv(xsq.Env.create("taxi"), map="4x4")
    with pytest.raises(TypeError, match="needs an xsq.Env or an environment name"):
        xgym.XsqEnv(3)


def test_seeding_follows_gymnasium():
    env = xgym.XsqEnv("frozenlake")
    env.reset(seed=123)
    assert env.np_random_seed == 123
    want = np.random.Generator(np.random.PCG64(np.random.SeedSequence(123)))
    assert env.np_random.bit_generator.state == want.bit_generator.state
    # The same seed gives the same episode, and the one of xsq.Env.reset(seed=...).

    def walk(e, seed):
        out = [e.reset(seed=seed)[0]]
        for a in [1, 2, 1, 2, 1, 2, 0, 3] * 3:
            s, r, term, trunc, _ = e.step(a)
            out.append(s)
            if term or trunc:
                break
        return out
    assert walk(env, 7) == walk(env, 7) == walk(xsq.Env.create("frozenlake"), 7)
    # A reset without a seed does not reseed; the first one seeds from np_random.
    fresh = xgym.XsqEnv("taxi")
    fresh.np_random = np.random.default_rng(5)
    assert fresh.np_random_seed == -1
    a = fresh.reset()[0]
    other = xgym.XsqEnv("taxi")
    other.np_random = np.random.default_rng(5)
    assert other.reset()[0] == a
    state = fresh.np_random.bit_generator.state
    fresh.reset()
    assert fresh.np_random.bit_generator.state == state
    big = xgym.XsqEnv("taxi")
    assert big.reset(seed=2**64 + 9)[0] == xgym.XsqEnv("taxi").reset(seed=9)[0]


def test_info_prob_and_reward_types():
    env = xgym.XsqEnv("frozenlake")
    s, info = env.reset(seed=0)
    assert info == {"prob": 1} and type(info["prob"]) is int
    _, r, _, _, info = env.step(1)
    assert info["prob"] == pytest.approx(1 / 3) and type(r) is int
    dry = xgym.XsqEnv("frozenlake", slippery=False)
    dry.reset(seed=0)
    assert dry.step(1)[4] == {"prob": 1.0}
    cliff = xgym.XsqEnv("cliffwalking")
    assert cliff.reset(seed=0) == (36, {"prob": 1})
    s, r, term, trunc, info = cliff.step(1)  # into the cliff: back to the start, -100
    assert (s, r, term, trunc, info) == (36, -100, False, False, {"prob": 1.0})
    assert type(r) is int
    grid = xgym.XsqEnv("grid")
    s, info = grid.reset(seed=0)
    assert info == {"prob": 1.0}  # the start state's probability
    assert type(grid.step(0)[1]) is float  # not a toy-text task: floats
    car = xgym.XsqEnv("mountaincar")
    assert car.reset(seed=0)[1] == {}
    s, r, term, trunc, info = car.step(1)
    assert info == {} and type(r) is float and r == -1.0


def test_taxi_action_mask_is_gymnasiums_rule():
    env = xgym.XsqEnv("taxi")
    s, info = env.reset(seed=3)
    assert info["prob"] == 1.0 and info["action_mask"].dtype == np.int8
    # Gymnasium's rule, checked against the dry model: a move is allowed where it changes the
    # cell, pickup where it picks up, dropoff with the passenger aboard at one of the four
    # locations, i.e. an action is unmasked exactly when it is not a no-op or an illegal -10.
    base = env.xsq_env
    for state in range(500):
        mask = env._taxi.mask(state)
        for a in range(6):
            (p, nxt, r, term), = base.outcomes(state, a)
            useful = (nxt != state or term) and r != -10.0
            assert mask[a] == (1 if useful else 0), (state, a)
    _, _, _, _, info = env.step(int(np.flatnonzero(info["action_mask"])[0]))
    assert set(info) == {"prob", "action_mask"} and info["prob"] == 1.0


def test_time_limit_rule_on_the_last_step():
    # The dry 4x4 lake is solved in exactly 6 steps (down, down, right, down, right, right... the
    # path below); with max_steps 6 the goal is reached on the last allowed step.
    path = [1, 1, 2, 1, 2, 2]  # 0 -> 4 -> 8 -> 9 -> 13 -> 14 -> 15
    env = xgym.XsqEnv("frozenlake", slippery=False, max_steps=6)
    env.reset(seed=0)
    out = [env.step(a) for a in path]
    assert [o[0] for o in out] == [4, 8, 9, 13, 14, 15]
    assert out[-1][1:4] == (1, True, True)  # TimeLimit's rule: truncated too
    assert all(o[2:4] == (False, False) for o in out[:-1])
    raw = xsq.Env.create("frozenlake", {"env.frozenlake.slippery": False,
                                        "env.frozenlake.max_steps": 6})
    raw.reset(seed=0)
    assert [raw.step(a) for a in path][-1][2:4] == (True, False)  # xsq.Env's own rule
    # A plain truncation.
    env.reset(seed=0)
    out = [env.step(0) for _ in range(6)]
    assert out[-1][2:4] == (False, True) and all(not o[3] for o in out[:-1])


def test_step_outside_an_episode_raises():
    env = xgym.XsqEnv("cliffwalking")
    with pytest.raises(xgym.EpisodeEndedError, match="never reset"):
        env.step(0)
    env.reset(seed=0)
    for a in [0] + [1] * 11 + [2]:
        _, _, term, _, _ = env.step(a)
    assert term
    with pytest.raises(xsq.XsqRuntimeError, match="the episode has ended.*call reset"):
        env.step(0)
    env.reset()
    env.step(0)  # a new episode steps again
    with pytest.raises(IndexError, match="action"):
        env.step(9)


def test_transition_table_P():
    env = xgym.XsqEnv("frozenlake")
    assert env.P[0][0] == [(1 / 3, 0, 0, False), (1 / 3, 0, 0, False), (1 / 3, 4, 0, False)]
    assert env.P[5][2] == [(1.0, 5, 0, True)]
    assert all(type(r) is int for s in env.P for a in env.P[s] for _, _, r, _ in env.P[s][a])
    assert env.P is env.P  # built once
    with pytest.raises(AttributeError, match="no exact model"):
        xgym.XsqEnv("cartpole").P


def test_agents_learn_and_evaluate_on_the_adapter():
    env = xgym.XsqEnv("cliffwalking")
    agent = xsq.Agent("q", env)  # features through env.xsq_env
    curve = agent.learn(env, 20000, eval_env=xgym.XsqEnv("cliffwalking"), eval_every=10000,
                        eval_episodes=1, seed=1)
    assert curve.shape == (3, 2)
    ev = agent.evaluate(xgym.XsqEnv("cliffwalking"), episodes=3, seed=0)
    assert isinstance(ev, xsq.Evaluation) and len(ev.lengths) == 3
    # success: return above cliffwalking's failure return (-200 with its 200-step limit)
    assert list(ev.succeeded) == list(ev.returns > -200.0)
    with pytest.raises(ValueError, match="env has 500 states and 6 actions, the agent 48"):
        agent.learn(xgym.XsqEnv("taxi"), 10)


def test_an_environment_without_a_model_or_name():
    # A callback environment: no model (info {}), no name (float rewards), features kept.
    env = xgym.XsqEnv(xsq.Env.from_callbacks(np.eye(3), np.eye(2), lambda r: 0,
                                             lambda s, a, r: (min(s + a, 2), 1.0, s + a >= 2),
                                             max_steps=5))
    assert env.reset(seed=0) == (0, {})
    assert env.step(1) == (1, 1.0, False, False, {})
    assert env.step(1) == (2, 1.0, True, False, {})
    m = env._taxi
    assert m is None
    taxi = xgym.XsqEnv("taxi")
    _, info = taxi.reset(seed=0)
    info["action_mask"][:] = 9  # a fresh array each time: changing it changes nothing
    assert set(taxi._taxi.mask(taxi._state)) <= {0, 1}


def test_close_owns_only_what_it_created():
    base = xsq.Env.create("taxi")
    env = xgym.XsqEnv(base)
    env.close()
    assert base.num_states == 500  # still open
    made = xgym.XsqEnv("taxi")
    inner = made.xsq_env
    made.close()
    made.close()
    with pytest.raises(xsq.XsqRuntimeError, match="closed"):
        inner.num_states
    with xgym.XsqEnv(base, close_env=True):
        pass
    with pytest.raises(xsq.XsqRuntimeError, match="closed"):
        base.num_states


# ---- registration (needs a Gymnasium: the stand-in in CI) ---------------------------------------
def test_every_builtin_environment_is_registered():
    gymnasium = pytest.importorskip("gymnasium")
    names = {name for name, _, _, _ in xgym.ENV_IDS.values()}
    assert names == set(xsq.environments())
    for env_id in xgym.ENV_IDS:
        assert env_id in gymnasium.registry
    assert xgym.register_envs() == []  # already there: nothing registered twice


def test_make_applies_gymnasiums_wrappers_and_spec():
    gymnasium = pytest.importorskip("gymnasium")
    env = gymnasium.make("xsq/FrozenLake-v1")
    assert isinstance(env, gymnasium.wrappers.TimeLimit)
    assert isinstance(env.unwrapped, xgym.XsqEnv)
    assert env.unwrapped.spec.id == "xsq/FrozenLake-v1"
    assert env.unwrapped.max_steps == xgym.NO_LIMIT  # TimeLimit alone truncates
    env.reset(seed=0)
    n = 0
    while True:
        _, _, term, trunc, info = env.step(3)  # UP from the top row: never ends by itself
        n += 1
        if term or trunc:
            break
    assert (n, term, trunc) == (100, False, True) and "prob" in info
    long = gymnasium.make("xsq/FrozenLake-v1", max_episode_steps=150)
    long.reset(seed=0)
    steps = 0
    while not long.step(3)[3]:
        steps += 1
    assert steps + 1 == 150
    big = gymnasium.make("xsq/FrozenLake8x8-v1")
    assert big.observation_space.n == 64 and big.spec.max_episode_steps in (None, 200)
    assert gymnasium.make("xsq/FrozenLake-v1", map_name="8x8").observation_space.n == 64
    taxi = gymnasium.make("xsq/Taxi-v4")
    _, info = taxi.reset(seed=0)
    assert "action_mask" in info
    with pytest.raises(gymnasium.error.ResetNeeded):
        gymnasium.make("xsq/CliffWalking-v1").step(0)
    with pytest.raises(TypeError, match="unexpected keyword argument 'colour'"):
        gymnasium.make("xsq/Taxi-v4", colour=2)
    grid = gymnasium.make("xsq/GridWorld-v0", scenario=2)
    assert grid.observation_space.n == 156
    stats = gymnasium.wrappers.RecordEpisodeStatistics(gymnasium.make("xsq/CliffWalking-v1"))
    stats.reset(seed=0)
    for a in [0] + [1] * 11 + [2]:
        _, _, term, trunc, info = stats.step(a)
    assert term and info["episode"]["r"] == -13 and info["episode"]["l"] == 13
    # Learning on the made environment: the agent reads the features through unwrapped.
    agent = xsq.Agent("q", taxi)
    assert agent.learn(taxi, 500, eval_every=0).shape == (0, 2)


def test_make_mdp_file():
    gymnasium = pytest.importorskip("gymnasium")
    fixture = os.path.join(os.path.dirname(__file__), "..", "fixtures", "mdps",
                           "frozenlake-4x4.mdp")
    env = gymnasium.make("xsq/MDP-v0", file=fixture)
    assert env.observation_space.n == 16
    assert env.unwrapped.max_steps == 100  # the file's own limit
    s, info = env.reset(seed=0)
    assert info == {"prob": 1.0}
