"""Catastrophes and the similarity structure from Python (docs/algorithms.md "Catastrophes",
docs/similarity.md "Similarity structure"): Env.from_arrays(catastrophe=...), callbacks that flag
them, Agent.train_catastrophes, the safe rule's key and Env.similarity_structure."""
import numpy as np
import pytest

import xsq


def chain(flag_last=True):
    """One action: 0 -> 1 -> 2 (terminal), the step into 2 flagged. Episodes of 2 steps."""
    P = np.zeros((3, 1, 3))
    P[0, 0, 1] = P[1, 0, 2] = 1.0
    cat = np.zeros((3, 1, 3), dtype=bool)
    cat[1, 0, 2] = flag_last
    return xsq.Env.from_arrays(P, -np.ones((3, 1)), terminal=[False, False, True], max_steps=10,
                               catastrophe=cat)


def test_from_arrays_writes_version_2_only_with_a_flag():
    assert chain(True).to_mdp().startswith("xsq-mdp 2\n")
    assert chain(False).to_mdp().startswith("xsq-mdp 1\n")
    with pytest.raises(ValueError) as e:
        xsq.Env.from_arrays(np.ones((1, 1, 1)), np.zeros((1, 1)), catastrophe=np.zeros((2, 2)))
    assert "catastrophe must have shape" in str(e.value)


def test_training_counts_the_flagged_steps():
    env = chain(True)
    agent = xsq.Agent("q", env)
    assert agent.train_catastrophes == 0
    agent.train(env, steps=101, eval_every=0)
    assert agent.train_catastrophes == 50  # 50 whole episodes, the 51st at its first step
    agent.train_resume(env, 9)
    assert agent.train_catastrophes == 55


def test_a_step_reports_its_catastrophe_in_info():
    env = chain(True)
    env.reset()
    assert env.step(0) == (1, -1.0, False, False, {})  # 0 -> 1: not flagged
    assert env.step(0) == (2, -1.0, True, False, {"catastrophe": True})  # 1 -> 2: flagged
    plain = chain(False)
    plain.reset()
    plain.step(0)
    assert plain.step(0)[4] == {}
    # The Gymnasium adapter keeps Gymnasium's info (CliffWalking's cliff step: {"prob": 1.0}).
    from xsq.gym import XsqEnv
    g = XsqEnv(chain(True))
    g.reset(seed=0)
    g.step(0)
    assert "catastrophe" not in g.step(0)[4]


def test_callbacks_may_flag_catastrophes():
    # From 0, action 1 is a catastrophe that goes back to 0; action 0 goes to 1, then back.
    def step(s, a, _random):
        if s == 0 and a == 1:
            return 0, -10.0, False, True
        return (1 if s == 0 else 0), -1.0, False  # three values: no catastrophe

    env = xsq.Env.from_callbacks([[0.0], [1.0]], [[0.0], [1.0]], lambda _r: 0, step, max_steps=5)
    env.reset()
    assert env.step(1)[4] == {"catastrophe": True}  # through Python callbacks too
    assert env.step(0)[4] == {}
    agent = xsq.Agent("q", env, {"epsilon.schedule": "constant", "epsilon.start": 1.0})
    agent.train(env, steps=1000, eval_every=0)
    assert 100 < agent.train_catastrophes < 500


def test_the_safe_rule_is_a_key():
    env = xsq.Env.create("cliffwalking")
    off = xsq.Agent("xsq", env)
    on = xsq.Agent("xsq", env, {"xsq.propagation.safe": True})
    off.train(env, steps=3000, eval_every=0)
    on.train(env, steps=3000, eval_every=0)
    assert off.train_catastrophes > 0 and on.train_catastrophes > 0
    assert not np.array_equal(off.q, on.q)


def test_similarity_structure_of_identical_and_opposite_neighbours():
    # States 0 and 1 (features 0 and 0.01) pay 1 for action 0; state 2 (feature 0.02) pays 1 for
    # action 1. One step to the terminal state 3 (far away).
    P = np.zeros((4, 2, 4))
    P[:3, :, 3] = 1.0
    R = np.zeros((4, 2))
    R[0, 0] = R[1, 0] = R[2, 1] = 1.0
    env = xsq.Env.from_arrays(P, R, state_features=[[0.0], [0.01], [0.02], [10.0]],
                              action_features=[[0.0], [10.0]], terminal=[False] * 3 + [True])
    f = xsq.Registry.default().similarity("inverse_distance")
    # 1 / (0.01 + 1) ~ 0.990 links 0-1 and 1-2 (same action); 1 / 1.02 ~ 0.980 links 0-2.
    near = env.similarity_structure(f, 0.985)
    assert near["pairs"] == 6 and near["similar_states"] == 4
    assert near["action_agreement"] == 0.5  # 0-1 agree, 1-2 do not
    both = env.similarity_structure(f, 0.975)
    assert both["similar_states"] == 6
    assert both["action_agreement"] == pytest.approx(2 / 6)
    assert both["value_gap"] == pytest.approx(
        (2 * 0.99009901 * 0 + 2 * 0.99009901 * 1 + 2 * 0.98039216 * 1) * 2
        / ((4 * 0.99009901 + 2 * 0.98039216) * 2), rel=1e-6)
    none = env.similarity_structure(f, 1.0)
    assert none["value_gap"] is None and none["action_agreement"] is None
    assert none["isolated_pairs"] == 6
    with pytest.raises(xsq.XsqError) as e:
        env.similarity_structure(f, 0.0)
    assert "threshold" in str(e.value)
