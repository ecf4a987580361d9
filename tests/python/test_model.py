"""The exact model and optima as arrays (Env.model, Env.outcomes, Env.solve(1.0), Env.optimum)
and evaluation on any environment (Agent.evaluate's Evaluation, CsvLogger, progress), against
hand-computed values of Gymnasium's toy-text tasks."""

import csv
import io
import sys

import numpy as np
import pytest

import xsq


def lake(**keys):
    return xsq.Env.create("frozenlake", {"env.frozenlake." + k: v for k, v in keys.items()})


# ---- Env.model ----------------------------------------------------------------------------------
def test_frozenlake_model_by_hand():
    m = lake().model()
    assert isinstance(m, xsq.Model)
    assert m.P.shape == m.R.shape == m.terminates.shape == (16, 4, 16)
    # State 0, LEFT: UP and LEFT stay in 0 (2/3), DOWN reaches 4 (1/3); rewards 0.
    assert m.P[0, 0, 0] == pytest.approx(2 / 3) and m.P[0, 0, 4] == pytest.approx(1 / 3)
    assert m.P[0, 0].sum() == pytest.approx(1.0) and np.count_nonzero(m.P[0, 0]) == 2
    # State 14, RIGHT: the goal 15 with 1/3, reward 1, terminating.
    assert m.P[14, 2, 15] == pytest.approx(1 / 3)
    assert m.R[14, 2, 15] == 1.0 and m.terminates[14, 2, 15] == 1.0
    assert m.R[14, 2, 10] == 0.0 and m.terminates[14, 2, 10] == 0.0
    np.testing.assert_allclose(m.P.sum(axis=2), 1.0, atol=1e-12)
    assert list(np.flatnonzero(m.terminal)) == [5, 7, 11, 12, 15]
    assert m.start[0] == 1.0 and m.start.sum() == 1.0
    # R is 0 where P is 0, and the expected reward of (s, a) is sum P * R.
    assert (m.R[m.P == 0] == 0).all()
    assert (m.P * m.R).sum(axis=2)[14, 2] == pytest.approx(1 / 3)


def test_outcomes_are_gymnasiums_listing():
    env = lake()
    # Gymnasium's order for LEFT (0): (a - 1) mod 4 = UP, LEFT, DOWN.
    assert env.outcomes(0, 0) == [(1 / 3, 0, 0.0, False), (1 / 3, 0, 0.0, False),
                                  (1 / 3, 4, 0.0, False)]
    assert env.outcomes(5, 1) == [(1.0, 5, 0.0, True)]  # a hole: itself, terminating
    taxi = xsq.Env.create("taxi")
    # Taxi at (0, 0), passenger at R, destination G (state 1): pickup -> passenger in the taxi.
    assert taxi.outcomes(1, 4) == [(1.0, 17, -1.0, False)]
    assert taxi.outcomes(1, 5) == [(1.0, 1, -10.0, False)]  # dropoff without a passenger
    with pytest.raises(IndexError, match="state"):
        env.outcomes(16, 0)
    with pytest.raises(IndexError, match="action"):
        env.outcomes(0, 4)


def test_sparse_model_and_rebuild():
    env = xsq.Env.create("cliffwalking")
    sm = env.model(sparse=True)
    assert isinstance(sm, xsq.SparseModel)
    assert len(sm.state) == 48 * 4  # deterministic: one outcome per (s, a)
    i = np.flatnonzero((sm.state == 36) & (sm.action == 1))[0]  # start, right: into the cliff
    assert (sm.next_state[i], sm.reward[i], sm.terminated[i]) == (36, -100.0, False)
    m = env.model()
    again = xsq.Env.from_arrays(m.P, m.R, terminal=m.terminal, start=m.start,
                                max_steps=env.max_steps)
    live = ~m.terminal  # a terminal state's rows are unused (the rebuilt one lists a self-loop)
    np.testing.assert_array_equal(again.model().P[live], m.P[live])
    np.testing.assert_array_equal(again.model().R[live], m.R[live])
    assert again.solve(1.0)[1] == env.solve(1.0)[1] == -13.0


def test_taxi_model_is_dense_and_deterministic():
    m = xsq.Env.create("taxi").model()
    assert m.P.shape == (500, 6, 500)
    assert (np.count_nonzero(m.P, axis=2) == 1).all()
    assert np.count_nonzero(m.start) == 300 and m.start.sum() == pytest.approx(1.0)
    # Deliveries are the only terminating steps, each +20.
    assert set(m.R[m.terminates == 1]) == {20.0}


def test_model_refuses_what_it_cannot_give():
    with pytest.raises(xsq.XsqValueError, match="no exact model"):
        xsq.Env.create("cartpole").model()
    with pytest.raises(MemoryError, match=r"16 x 4 x 16 = 1024 entries exceed max_entries = 1000.*"
                                          r"sparse=True"):
        lake().model(max_entries=1000)
    assert len(lake().model(sparse=True, max_entries=10).state) == 11 * 4 * 3 + 5 * 4
    env = xsq.Env.create("taxi")
    env.close()
    with pytest.raises(xsq.XsqRuntimeError, match="closed"):
        env.model()


# ---- optima -------------------------------------------------------------------------------------
def test_optimum_reproduces_the_runners_figures():
    assert round(lake().optimum(), 4) == 0.7442
    assert round(lake(map="8x8").optimum(), 4) == 0.9132
    assert lake(slippery=False).optimum(6) == 1.0
    assert lake(slippery=False).optimum(5) == 0.0
    assert xsq.Env.create("cliffwalking").optimum() == -13.0
    assert lake().optimum(0) == 0.0
    with pytest.raises(xsq.XsqValueError, match="horizon must be >= 0, got -1"):
        lake().optimum(-1)
    with pytest.raises(xsq.XsqValueError, match="no exact model"):
        xsq.Env.create("mountaincar").optimum(10)
    never = xsq.Env.from_arrays(np.ones((1, 1, 1)), np.zeros((1, 1)), max_steps=0)
    with pytest.raises(ValueError, match="never truncates.*give a horizon"):
        never.optimum()
    assert never.optimum(5) == 0.0


def test_solve_undiscounted_where_proper():
    assert xsq.Env.create("cliffwalking").solve(1.0)[1] == -13.0
    assert xsq.Env.create("taxi").solve(1.0)[1] == pytest.approx(2379 / 300, abs=1e-9)
    assert xsq.Env.scenario(1).solve(1.0)[1] == 94.0
    q, ret = lake().solve(1.0)
    # Undiscounted FrozenLake: Q* is the probability of ever reaching the goal.
    assert (q >= 0).all() and (q <= 1 + 1e-12).all() and 0.7 < ret <= 1.0


def test_solve_refuses_improper_undiscounted_problems():
    # A loop paying +1 for ever (state 0, action 0) next to an exit.
    P = np.zeros((2, 2, 2))
    P[0, 0, 0] = P[0, 1, 1] = 1.0
    P[1, :, 1] = 1.0
    R = np.zeros((2, 2, 2))
    R[0, 0, 0] = 1.0
    env = xsq.Env.from_arrays(P, R, terminal=[False, True], max_steps=10)
    with pytest.raises(xsq.XsqValueError, match=r"gamma = 1 needs a proper problem, but state 0, "
                                                r"action 0 pays reward 1"):
        env.solve(1.0)
    assert env.solve(0.5)[1] == 10.0  # discounted it is fine: the greedy policy loops
    with pytest.raises(xsq.XsqValueError, match="gamma"):
        env.solve(1.5)


# ---- evaluate on any environment ----------------------------------------------------------------
class Chain:
    """States 0..3 in a row, start 0; action 1 moves right (reward 1 on reaching 3, which
    terminates), action 0 stays (reward 0). Gymnasium's API, no libxsq."""

    def __init__(self, limit=None):
        self.limit = limit
        self.observation_space = xsq.spaces.FallbackDiscrete(4)
        self.action_space = xsq.spaces.FallbackDiscrete(2)

    def reset(self, *, seed=None, options=None):
        self.s, self.t = 0, 0
        return 0, {}

    def step(self, a):
        self.t += 1
        if a == 1:
            self.s += 1
        done = self.s == 3
        truncated = self.limit is not None and self.t >= self.limit and not done
        return self.s, 1.0 if done else 0.0, done, truncated, {}


def chain_agent(right):
    P = np.zeros((4, 2, 4))
    for s in range(4):
        P[s, 0, s] = 1.0
        P[s, 1, min(s + 1, 3)] = 1.0
    agent = xsq.Agent("q", xsq.Env.from_arrays(P, np.zeros((4, 2)), terminal=[0, 0, 0, 1]))
    q = np.zeros((4, 2))
    q[:, 1 if right else 0] = 1.0
    agent.set_q(q)
    return agent


def test_evaluate_foreign_gives_mean_sd_lengths_success():
    ev = chain_agent(right=True).evaluate(Chain(), episodes=5, seed=3)
    assert isinstance(ev, xsq.Evaluation) and isinstance(ev, float)
    assert ev == 1.0 and ev.mean == 1.0 and ev.sd == 0.0
    assert list(ev.lengths) == [3] * 5 and ev.terminated.all()
    assert ev.success_rate == 1.0  # no failure return known: terminated counts as success
    stuck = chain_agent(right=False).evaluate(Chain(limit=7), episodes=4, seed=0)
    assert stuck == 0.0 and list(stuck.lengths) == [7] * 4 and stuck.success_rate == 0.0
    cut = chain_agent(right=False).evaluate(Chain(), episodes=2, max_steps=5)
    assert list(cut.lengths) == [5, 5] and not cut.terminated.any() and cut.success_rate == 0.0
    # success as a threshold and as a function
    assert chain_agent(True).evaluate(Chain(), 2, success=1.0).success_rate == 0.0
    assert chain_agent(True).evaluate(Chain(), 2, success=0.5).success_rate == 1.0
    assert chain_agent(True).evaluate(
        Chain(), 2, success=lambda ret, n, term, trunc: n < 3).success_rate == 0.0
    assert "success_rate=1.0" in repr(ev)


def test_evaluate_foreign_sd_and_failure_return():
    class Alternating(Chain):
        """Every other episode pays 1 more at the end (returns 1, 2, 1, 2, ...)."""
        episodes = 0

        def reset(self, *, seed=None, options=None):
            Alternating.episodes += 1
            return super().reset(seed=seed)

        def step(self, a):
            s, r, d, tr, i = super().step(a)
            return s, r + (1.0 if d and self.episodes % 2 == 0 else 0.0), d, tr, i

    ev = chain_agent(True).evaluate(Alternating(), episodes=4)
    assert list(ev.returns) == [1.0, 2.0, 1.0, 2.0]
    assert ev.sd == pytest.approx(np.std([1, 2, 1, 2], ddof=1))
    # The environment's failure_return decides success by default.
    env = Chain()
    env.failure_return = 1.5
    assert chain_agent(True).evaluate(env, 2).success_rate == 0.0


def test_evaluate_foreign_checks_sizes_and_arguments():
    agent = xsq.Agent("q", xsq.Env.create("taxi"))
    with pytest.raises(ValueError, match="env has 4 states and 2 actions, the agent 500 states"):
        agent.evaluate(Chain(), 3)
    with pytest.raises(ValueError, match="episodes must be >= 1"):
        chain_agent(True).evaluate(Chain(), 0)
    with pytest.raises(ValueError, match="max_steps must be >= 1"):
        chain_agent(True).evaluate(Chain(), 1, max_steps=0)
    # An xsq.Env still gives the library's mean (a float), as before.
    env = xsq.Env.create("cliffwalking")
    assert type(xsq.Agent("q", env).evaluate(env, 3)) is float


def test_progress_bar_is_optional(monkeypatch):
    tqdm = pytest.importorskip("tqdm")
    agent = chain_agent(True)
    out = io.StringIO()
    curve = agent.learn(Chain(), 3000, eval_env=Chain(), eval_every=1500, eval_episodes=2,
                        progress={"file": out, "mininterval": 0})
    assert curve.shape == (3, 2) and "3000" in out.getvalue()
    out = io.StringIO()
    agent.evaluate(Chain(), 4, progress={"file": out, "mininterval": 0})
    assert "4/4" in out.getvalue()
    # Without tqdm, progress is ignored.
    monkeypatch.setitem(sys.modules, "tqdm", None)
    assert agent.learn(Chain(), 10, progress=True).shape == (0, 2)
    assert tqdm is not None


def test_csv_logger_writes_the_curve(tmp_path):
    env = xsq.Env.create("cliffwalking")
    agent = xsq.Agent("q", env)
    path = tmp_path / "curve.csv"
    with xsq.CsvLogger(path) as log:
        curve = agent.train(env, steps=2000, eval_every=500, eval_episodes=2, on_eval=log)
    rows = list(csv.reader(open(path)))
    assert rows[0] == ["step", "mean_return"]
    assert [(int(a), float(b)) for a, b in rows[1:]] == [(int(s), m) for s, m in curve]
    # Appends (no second header); `then` is called and can stop training.
    seen = []
    with xsq.CsvLogger(path, then=lambda s, m: seen.append(s) or s >= 500) as log:
        agent.learn(env, 2000, eval_every=500, eval_episodes=2, on_eval=log)
    rows = list(csv.reader(open(path)))
    assert rows.count(["step", "mean_return"]) == 1 and seen == [0, 500]
    assert len(rows) == 1 + 5 + 2
    log.close()
    with pytest.raises(ValueError, match="closed"):
        log(0, 1.0)
    with xsq.CsvLogger(path, append=False) as log:
        pass
    assert open(path).read() == "step,mean_return\n"
