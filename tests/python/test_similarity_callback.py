"""Similarity.from_function: a Python similarity used like a plugin's (evaluate, radius, check, and
agents through Agent(..., similarity=...)); the exceptions of the Python function propagate as
themselves; results of the wrong shape are ValueError; NaN or out-of-range values are the plugins'
numeric error naming the function."""

import gc
import math

import numpy as np
import pytest

import xsq

SIGMA_S, SIGMA_A = 0.5, 2.0
PARAMS = "sigma_s=%r;sigma_a=%r" % (SIGMA_S, SIGMA_A)


def gaussian(p, batch):
    """The gaussian plugin's arithmetic: squared distances summed feature by feature, scaled by
    1/(2 sigma^2), and libm's exp (math.exp), so the values are the plugin's bits."""
    (x, m), (X, M) = p, batch
    cs, ca = 1.0 / (2.0 * SIGMA_S * SIGMA_S), 1.0 / (2.0 * SIGMA_A * SIGMA_A)
    ss = np.zeros(len(X))
    for j in range(len(x)):
        ss = ss + (X[:, j] - x[j]) * (X[:, j] - x[j])
    sa = np.zeros(len(M))
    for j in range(len(m)):
        sa = sa + (M[:, j] - m[j]) * (M[:, j] - m[j])
    return [math.exp(-e) for e in cs * ss + ca * sa]


def gaussian_radius(delta):
    return max(SIGMA_S * math.sqrt(-2.0 * math.log(delta)), 0.0)


PAIR = ([0.0, 0.1], [1.0, 0.0])
BATCH = [([0.2, 0.3], [0.0, 1.0]), ([0.0, 0.1], [1.0, 0.0]), ([1.0, -1.0], [0.5, 0.5])]


@pytest.fixture
def plugin():
    with xsq.Registry.default().similarity("gaussian", PARAMS) as g:
        yield g


def test_from_function_reproduces_the_gaussian_plugin(plugin):
    f = xsq.Similarity.from_function(gaussian, radius=gaussian_radius)
    assert f.name == "gaussian"
    assert np.array_equal(f(PAIR, BATCH), plugin(PAIR, BATCH))
    assert f(PAIR, []).tolist() == []
    for delta in (0.01, 0.3, 0.5, 1.0):
        assert f.radius(delta) == plugin.radius(delta)
    f.check(xsq.Env.scenario(1), samples=300)


def test_the_function_sees_numpy_arrays():
    seen = []

    def probe(p, batch):
        seen.append((p, batch))
        return np.ones(len(batch[0]))

    f = xsq.Similarity.from_function(probe, name="probe")
    assert f(PAIR, BATCH).tolist() == [1.0, 1.0, 1.0]
    (x, m), (X, M) = seen[0]
    assert x.tolist() == PAIR[0] and m.tolist() == PAIR[1]
    assert X.shape == (3, 2) and M.shape == (3, 2)
    assert X.tolist() == [q[0] for q in BATCH] and M.tolist() == [q[1] for q in BATCH]
    assert f.radius(0.5) is None  # no radius function: no bound


@pytest.mark.parametrize("algorithm", ["xsq", "qs"])
def test_agents_train_as_with_the_plugin(algorithm):
    env = xsq.Env.scenario(3)
    f = xsq.Similarity.from_function(gaussian, radius=gaussian_radius)
    by_name = xsq.Agent(algorithm, env, {"seed": 3, "similarity": "gaussian",
                                         "similarity.params": PARAMS})
    by_function = xsq.Agent(algorithm, env, {"seed": 3}, similarity=f)
    f.close()  # the agent keeps the function
    by_name.train(env, steps=1500, eval_every=0, seed=4)
    by_function.train(env, steps=1500, eval_every=0, seed=4)
    q = by_name.q()
    assert np.array_equal(by_function.q(), q)
    assert np.any(q != 0.0)


def test_an_exception_in_f_propagates_as_itself():
    class Boom(Exception):
        pass

    def broken(p, batch):
        raise Boom("the model is not loaded")

    f = xsq.Similarity.from_function(broken)
    with pytest.raises(Boom, match="the model is not loaded") as e:
        f(PAIR, BATCH)
    assert any("similarity callback 'broken'" in n for n in getattr(e.value, "__notes__", []))
    # Through an agent's step and its training loop, too; the table is not written.
    env = xsq.Env.scenario(1)
    agent = xsq.Agent("xsq", env, {"neighbours.mode": "brute"}, similarity=f)
    with pytest.raises(Boom):
        agent.update(3, 1, -1.0, 4, False)
    with pytest.raises(Boom):
        agent.train(env, steps=100, eval_every=0)
    assert agent.steps == 0
    assert all(v == 0.0 for row in agent.q() for v in row)
    with pytest.raises(Boom):
        f.check(env)
    # Afterwards the binding raises libxsq's own errors again.
    with pytest.raises(xsq.XsqKeyError):
        xsq.Config(alpah=1.0)


def test_an_exception_in_radius_propagates():
    def radius(delta):
        raise ZeroDivisionError("no bound")

    with pytest.raises(ZeroDivisionError, match="no bound"):
        xsq.Similarity.from_function(gaussian, radius=radius)


@pytest.mark.parametrize("result", [[1.0, 1.0], [[1.0], [1.0], [1.0]], 1.0, None,
                                    np.ones((3, 1)), "abc"])
def test_bad_return_shapes_are_value_errors(result):
    f = xsq.Similarity.from_function(lambda p, batch: result, name="shapeless")
    with pytest.raises(ValueError):
        f(PAIR, BATCH)


def test_a_wrong_shape_names_the_function_and_the_shapes():
    f = xsq.Similarity.from_function(lambda p, batch: [1.0], name="short")
    with pytest.raises(ValueError, match=r"'short' returned an array of shape \(1,\) for a batch "
                                         r"of 3 pairs; expected shape \(3,\)"):
        f(PAIR, BATCH)


@pytest.mark.parametrize("bad", [float("nan"), 1.5, -0.1, float("inf")])
def test_nan_and_out_of_range_values_are_numeric_errors(bad):
    f = xsq.Similarity.from_function(lambda p, batch: [1.0, bad] + [0.5] * (len(batch[0]) - 2),
                                     name="wild")
    with pytest.raises(xsq.XsqValueError) as e:
        f(PAIR, BATCH)
    assert e.value.status == 10  # XSQ_ERR_NUMERIC
    assert "similarity callback 'wild' returned" in e.value.message
    assert "pair 1 of a batch of 3" in e.value.message
    assert "q = (state [0, 0.1], action [1, 0])" in e.value.message
    with pytest.raises(xsq.XsqValueError) as e:
        f.check(xsq.Env.scenario(1))
    assert e.value.status == 22  # XSQ_ERR_PLUGIN_CONTRACT: the checker reports the range
    assert "'wild'" in e.value.message and "range" in e.value.message


def test_pairs_of_different_lengths_are_refused():
    f = xsq.Similarity.from_function(gaussian)
    with pytest.raises(ValueError, match="batch pair 1 has 1 state"):
        f(PAIR, [BATCH[0], ([0.0], [1.0, 0.0])])


def test_arguments_are_checked():
    with pytest.raises(TypeError):
        xsq.Similarity.from_function(3)
    with pytest.raises(TypeError):
        xsq.Similarity.from_function(gaussian, radius=2.0)
    with pytest.raises(xsq.XsqValueError, match="'name'"):
        xsq.Similarity.from_function(gaussian, name="n" * 65)
    f = xsq.Similarity.from_function(gaussian)
    env = xsq.Env.scenario(1)
    with pytest.raises(xsq.XsqValueError, match="'similarity'"):
        xsq.Agent("xsq", env, {"similarity": "gaussian"}, similarity=f)
    with pytest.raises(ValueError):
        xsq.Agent("xsq", env, similarity=f, registry=xsq.Registry.default())


def test_the_function_is_released_with_the_last_owner():
    from xsq import core

    gc.collect()
    before = len(core._callback_similarities)
    f = xsq.Similarity.from_function(gaussian)
    env = xsq.Env.scenario(1)
    agent = xsq.Agent("qs", env, similarity=f)
    assert len(core._callback_similarities) == before + 1
    f.close()
    assert len(core._callback_similarities) == before + 1  # the agent still uses it
    agent.close()
    assert len(core._callback_similarities) == before
    # A creation that fails releases it at once.
    with pytest.raises(xsq.XsqValueError):
        xsq.Similarity.from_function(gaussian, name="n" * 65)
    gc.collect()
    assert len(core._callback_similarities) == before
