"""xsq.experimental: libxsq's metric and environment-spec parser (xsq/experimental.h), against
hand-computed curves, the environments they make, and their errors."""

import math

import numpy as np
import pytest

import xsq
from xsq import experimental as X


def test_first_stable_maximum_by_hand():
    # H = suffix minima [-200, 50, 80, 80, 94, 94]: M = 94 first held from point 4.
    assert X.first_stable_maximum([-200, 50, 94, 80, 94, 94], 500) == (94.0, 4, 2000)
    # H = [-200, 90, 90, 90]: the last dip caps M at 90, held from point 1.
    assert X.first_stable_maximum([-200, 94, 94, 90], 500) == (90.0, 1, 500)
    assert X.first_stable_maximum([5, 5, 5], 500) == (5.0, 0, 0)
    assert X.first_stable_maximum(np.array([-3.5])) == (-3.5, 0, 0)


def test_first_stable_maximum_windows():
    r = [0, 10, 9, 1, 5]
    assert X.first_stable_maximum(r, 250) == (5.0, 4, 1000)  # H = [0, 1, 1, 1, 5]
    assert X.first_stable_maximum(r, 250, window=2) == (9.0, 1, 250)  # H = [0, 9, 1, 1, 5]
    assert X.first_stable_maximum(r, 250, window=1) == (10.0, 1, 250)  # the first maximum
    assert X.first_stable_maximum(r, 250, window=3) == (5.0, 4, 1000)
    assert X.first_stable_maximum(r, 250, window=50) == (5.0, 4, 1000)
    assert X.first_stable_maximum(r) == (5.0, 4, 0)  # eval_every 0


def test_first_stable_maximum_is_the_runners_on_a_training_curve():
    env = xsq.Env.scenario(1)
    curve = xsq.Agent("q", env).train(env, 3000, 500, 3, seed=2)
    m, index, step = X.first_stable_maximum(curve[:, 1], 500)
    held = [min(curve[k:, 1]) for k in range(len(curve))]
    assert m == max(held) and index == held.index(m) and step == curve[index, 0]


def test_first_stable_maximum_errors():
    with pytest.raises(xsq.XsqValueError, match="returns\\[2\\].*not finite"):
        X.first_stable_maximum([1.0, 2.0, math.nan, 4.0])
    with pytest.raises(ValueError, match="returns\\[1\\]"):
        X.first_stable_maximum([1.0, math.inf])
    with pytest.raises(ValueError, match="empty"):
        X.first_stable_maximum([])
    with pytest.raises(ValueError, match="eval_every = -5"):
        X.first_stable_maximum([1.0, 2.0], -5)
    with pytest.raises(ValueError, match="1-D"):
        X.first_stable_maximum([[1.0, 2.0]])
    with pytest.raises(OverflowError, match="window"):
        X.first_stable_maximum([1.0], 500, -1)


def test_parse_env_spec():
    assert X.parse_env_spec("taxi") == ("taxi", {})
    name, values = X.parse_env_spec("frozenlake:slippery=false,env.frozenlake.max_steps=60")
    assert name == "frozenlake"
    assert list(values.items()) == [("env.frozenlake.slippery", "false"),
                                    ("env.frozenlake.max_steps", "60")]
    # The grid's key, whatever its prefix, sets the cell size of scenario 2's map.
    name, values = X.parse_env_spec("grid:cell_size=2")
    assert name == "grid" and list(values.values()) == ["2"]
    assert xsq.Env.create("grid", {k: int(v) for k, v in values.items()}).num_states == 156


def test_parse_env_spec_errors():
    with pytest.raises(xsq.XsqKeyError, match="spec 'nowhere'.*unknown environment 'nowhere'"):
        X.parse_env_spec("nowhere")
    with pytest.raises(KeyError, match="spec 'taxi:speed=3'.*speed"):
        X.parse_env_spec("taxi:speed=3")
    with pytest.raises(ValueError, match="PARAM=VALUE"):
        X.parse_env_spec("taxi:max_steps")
    with pytest.raises(ValueError, match="twice"):
        X.parse_env_spec("taxi:max_steps=5,max_steps=6")
    with pytest.raises(TypeError, match="env.taxi.max_steps.*abc"):
        X.parse_env_spec("taxi:max_steps=abc")


def test_env_from_spec():
    e = X.env_from_spec("cliffwalking:max_steps=50")
    assert e.max_steps == 50 and e.failure_return == -50.0
    # The config's own keys apply; an agreeing value is fine; a disagreeing one is refused.
    assert X.env_from_spec("cliffwalking", {"env.cliffwalking.max_steps": 40}).max_steps == 40
    assert X.env_from_spec("cliffwalking:max_steps=50",
                           xsq.Config({"env.cliffwalking.max_steps": 50})).max_steps == 50
    with pytest.raises(ValueError, match="env.cliffwalking.max_steps = 60 but base sets it to 50"):
        X.env_from_spec("cliffwalking:max_steps=60", {"env.cliffwalking.max_steps": 50})
    with pytest.raises(KeyError, match="spec 'cliffwalking:speed=1'"):
        X.env_from_spec("cliffwalking:speed=1")
    with pytest.raises(ValueError, match="env.mdp.file"):
        X.env_from_spec("mdp")
