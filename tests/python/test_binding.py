"""pytest suite of the ctypes binding (run by ctest with Debian's /usr/bin/python3)."""

import os
import subprocess
import sys

import numpy as np
import pytest

import xsq


def test_version_and_abi():
    assert xsq.abi_version() == 1
    assert xsq.version().count(".") == 2
    # the package's own release (its pip metadata) is the loaded library's
    assert xsq._version.VERSION == xsq.version()
    assert "q" in xsq.algorithms()


def test_config_types_and_errors():
    c = xsq.Config(alpha=0.5, **{"epsilon.steps": 10, "train.eval_at_start": False})
    assert c["alpha"] == 0.5
    assert c["epsilon.steps"] == 10
    assert c["train.eval_at_start"] is False
    assert c["xsq.threshold"] == "linear"
    with pytest.raises(xsq.XsqKeyError) as e:
        c["alpah"] = 0.1
    assert "'alpah'" in str(e.value)
    assert isinstance(e.value, KeyError) and isinstance(e.value, xsq.XsqError)
    with pytest.raises(xsq.XsqTypeError) as e:
        c["epsilon.steps"] = 0.5
    assert "'epsilon.steps'" in str(e.value)
    names = [k for k, _, _ in xsq.config_keys()]
    assert len(names) == len(set(names)) and "alpha" in names


def test_scenarios_and_gym_step():
    with xsq.Env.scenario(1) as env:
        assert (env.num_states, env.num_actions, env.max_steps) == (39, 8, 200)
        s, info = env.reset(seed=3)
        assert info == {}
        assert env.coords(s) == (6, 0)  # the start, bottom left
        s2, r, term, trunc, _ = env.step(0)  # north
        assert env.coords(s2) == (5, 0) and r == -1.0 and not term and not trunc
    assert xsq.Env.scenario(3).num_states == 351
    assert xsq.Env.scenario(1, {"env.grid.actions": 4}).num_actions == 4


def test_errors_map_to_builtin_exceptions():
    with pytest.raises(xsq.XsqValueError) as e:
        xsq.Env.from_map("S.x\n..G\n")
    assert "line 1, column 3" in str(e.value)
    with pytest.raises(OSError) as e:
        xsq.Env.from_file("/nonexistent/map.txt")
    assert "/nonexistent/map.txt" in str(e.value)
    with pytest.raises(IndexError):
        xsq.Env.scenario(4)
    # A value outside its key's range or choices is refused when it is set, as a ValueError
    # naming the key, and the configuration keeps what it had.
    with pytest.raises(ValueError, match=r"'alpha' must be in \(0, 1\]"):
        xsq.Config({"alpha": 5.0})
    c = xsq.Config(alpha=0.5)
    with pytest.raises(ValueError, match="'alpha'"):
        c["alpha"] = -1
    with pytest.raises(ValueError, match="expected one of: linear, constant"):
        c["epsilon.schedule"] = "cosine"
    assert c["alpha"] == 0.5 and c["epsilon.schedule"] == "linear"
    env = xsq.Env.scenario(1)
    with pytest.raises(xsq.XsqRuntimeError):
        env.step(0)  # before reset
    with pytest.raises(KeyError) as e:
        xsq.Agent("no_such_algorithm", env)
    assert "'no_such_algorithm'" in str(e.value)


def test_train_reaches_optimum_and_is_reproducible():
    env = xsq.Env.scenario(1)
    _, optimum = env.solve()
    assert optimum == 94.0
    a, b = xsq.Agent("q", env), xsq.Agent("q", env)
    curve = a.train(env, seed=1)
    assert len(curve) == 161 and curve[0][0] == 0 and curve[-1][0] == 80000
    assert all(-200.0 <= m <= 100.0 for _, m in curve)
    assert curve[-1][1] == optimum
    b.train(env, seed=1)
    assert np.array_equal(a.q(), b.q())
    assert a.evaluate(env) == optimum
    a.close()
    with pytest.raises(xsq.XsqError):
        a.q()


def test_callback_environment_and_step_by_step():
    # A corridor of 5 states; action 1 moves right, 0 left; state 4 is the goal.
    feats = [[float(i)] for i in range(5)]

    def step(s, a, _random):
        n = min(s + 1, 4) if a == 1 else max(s - 1, 0)
        return n, (10.0 if n == 4 else -1.0), n == 4

    env = xsq.Env.from_callbacks(feats, [[-1.0], [1.0]], lambda _r: 0, step, max_steps=20)
    agent = xsq.Agent("q", env, {"epsilon.schedule": "constant", "epsilon.start": 0.3})
    s, _ = env.reset(seed=0)
    for _ in range(3000):
        a = agent.act(s)
        s2, r, term, trunc, _ = env.step(a)
        agent.update(s, a, r, s2, term)
        s = env.reset()[0] if term or trunc else s2
    assert agent.steps == 3000
    assert [agent.act(i, greedy=True) for i in range(4)] == [1, 1, 1, 1]
    assert agent.evaluate(env, episodes=3) == pytest.approx(10.0 - 3.0)

    def bad_step(s, a, _random):
        raise RuntimeError("boom")

    broken = xsq.Env.from_callbacks(feats, [[-1.0], [1.0]], lambda _r: 0, bad_step)
    broken.reset()
    with pytest.raises(RuntimeError, match="boom") as e:
        broken.step(0)  # the callback's own exception, re-raised (test_pythonic.py)
    assert not isinstance(e.value, xsq.XsqError)


def test_update_with_the_next_action():
    env = xsq.Env.scenario(1)
    a, b = xsq.Agent("q", env), xsq.Agent("q", env)
    a.update(0, 1, -1.0, 2, False)
    b.update(0, 1, -1.0, 2, False, next_action=3, next_greedy=True)  # Q-learning ignores it
    assert np.array_equal(a.q(), b.q())
    with pytest.raises(xsq.XsqIndexError) as e:
        b.update(0, 1, -1.0, 2, False, next_action=8)
    assert "next_action" in str(e.value)


def test_environments_by_name():
    assert "grid" in xsq.environments()
    a = xsq.Env.create("grid", {"env.grid.cell_size": 2})
    b = xsq.Env.scenario(2)
    assert (a.num_states, a.num_actions) == (b.num_states, b.num_actions) == (156, 8)
    assert a.solve()[1] == b.solve()[1]
    with pytest.raises(xsq.XsqKeyError) as e:
        xsq.Env.create("no_such_env")
    assert "'no_such_env'" in str(e.value) and "grid" in str(e.value)
    with pytest.raises(xsq.XsqValueError):  # a value out of its key's range
        xsq.Env.create("grid", {"env.grid.cell_size": 0})


def test_load_error_lists_paths_tried(tmp_path):
    # A copy of the package outside the source tree, so that its own candidates (the package
    # folder) are known: the test does not depend on where the build is.
    import shutil
    pkg = tmp_path / "site" / "xsq"
    shutil.copytree(os.path.dirname(xsq.__file__), pkg,
                    ignore=shutil.ignore_patterns("__pycache__", "_paths.py"))
    real = os.environ["XSQ_LIBRARY"] if "XSQ_LIBRARY" in os.environ else xsq._lib.lib._name
    env = dict(os.environ, XSQ_LIBRARY="/nonexistent/libxsq.so.1",
               PYTHONPATH=str(tmp_path / "site"), LD_LIBRARY_PATH="")
    code = "import xsq._lib as L\nprint(L.lib._name)\nprint([w for w, _ in L._candidates()])"
    # XSQ_LIBRARY is tried first; the next candidate, the package folder (lib/, where pip's build
    # puts its copy), loads after it.
    bundled = pkg / "lib" / xsq._lib._SONAME
    os.makedirs(pkg / "lib")
    os.symlink(os.path.realpath(real), bundled)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    name, order = out.stdout.splitlines()
    assert name == str(bundled)
    assert order == str(["XSQ_LIBRARY", "package folder", "system"])
    # With no candidate loadable (unless a system copy is installed), one message lists them all.
    os.remove(bundled)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    if out.returncode == 0:
        assert out.stdout.splitlines()[0] == xsq._lib._SONAME  # the system's loader found one
    else:
        assert "libxsq could not be loaded; tried:" in out.stderr
        assert "XSQ_LIBRARY: /nonexistent/libxsq.so.1 (no such file)" in out.stderr
        assert "package folder: %s (no such file)" % bundled in out.stderr
        assert "pip install --no-build-isolation ./bindings/python" in out.stderr
        assert "system: " in out.stderr and "build tree" not in out.stderr
    # An installed package (cmake --install writes _paths.py) also tries the recorded folder.
    (pkg / "_paths.py").write_text('LIBDIR = "../../lib"\n')
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        assert "install prefix: %s (no such file)" % (tmp_path / "lib" / xsq._lib._SONAME) \
            in out.stderr
    os.makedirs(tmp_path / "lib")
    os.symlink(os.path.realpath(real), tmp_path / "lib" / xsq._lib._SONAME)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == [str(tmp_path / "lib" / xsq._lib._SONAME), str(
        ["XSQ_LIBRARY", "package folder", "install prefix", "system"])]


def test_registry_similarity_and_xsq_agent():
    reg = xsq.Registry.default()
    names = [n for n, _, _, _ in reg.loaded()]
    for shipped in ("inverse_distance", "gaussian", "jaccard", "mixed"):
        assert shipped in names
    f = reg.similarity("inverse_distance")
    # 1 / (||x - u|| + ||m - b|| + 1) = 1 / (5 + 0 + 1)
    assert f(([0.0, 0.0], [1.0, 0.0]), [([0.0, 0.0], [1.0, 0.0]), ([3.0, 4.0], [1.0, 0.0])]) == \
        pytest.approx([1.0, 1.0 / 6.0])
    assert f.radius(0.5) == pytest.approx(1.0)
    assert f.jaccard_bound(0.5) is None
    js = reg.similarity("jaccard", "parts=state")
    assert js.jaccard_bound(0.5) == 0.5 - 1e-9
    assert js.radius(0.5) is None
    with pytest.raises(xsq.XsqValueError) as e:
        js.jaccard_bound(0.0)
    assert "'delta'" in str(e.value)
    f.check(xsq.Env.scenario(1))
    with pytest.raises(xsq.XsqValueError) as e:
        reg.similarity("gaussian", "sigma=1")
    assert "'sigma'" in str(e.value)
    with pytest.raises(KeyError):
        reg.similarity("cosine")
    env = xsq.Env.scenario(1)
    agent = xsq.Agent("xsq", env, {"similarity": "gaussian", "similarity.params": "sigma_s=0.05"},
                      registry=reg)
    curve = agent.train(env, steps=20000, eval_every=1000, eval_episodes=3)
    assert len(curve) == 21 and agent.steps == 20000
    # It learned: the last points and a fresh greedy evaluation are at 95 % of the optimum or more
    # (a return of -200 means the goal is never reached).
    _, optimum = env.solve()
    assert all(m >= 0.95 * optimum for _, m in curve[-3:]), curve[-3:]
    assert agent.evaluate(env) >= 0.95 * optimum
    empty = xsq.Registry()
    assert empty.loaded() == []
    with pytest.raises(KeyError):
        xsq.Agent("xsq", env, registry=empty)  # inverse_distance is not in an empty registry
    with pytest.raises(OSError) as e:
        empty.load("/nonexistent/libxsq_none.so")
    assert "/nonexistent/libxsq_none.so" in str(e.value)


def test_td_algorithms_by_name():
    env = xsq.Env.scenario(1)
    for name in ("sarsa", "expected_sarsa", "double_q", "xsq_sarsa", "xsq_expected_sarsa",
                 "xsq_double_q"):
        a, b = xsq.Agent(name, env), xsq.Agent(name, env)
        curve = a.train(env, steps=3000, eval_every=1000, eval_episodes=3, seed=2)
        assert len(curve) == 4 and a.steps == 3000, name
        b.train(env, steps=3000, eval_every=1000, eval_episodes=3, seed=2)
        assert np.array_equal(a.q(), b.q()), name
        assert np.any(a.q() != 0.0), name
        a.close()
        b.close()


def test_evaluate_refuses_an_environment_of_another_shape():
    # Refused up front, as train is, naming both shapes: a smaller environment used to give a
    # return (-200.0, 0.0), a larger one failed mid-episode on a state outside the table.
    s1, s3 = xsq.Env.scenario(1), xsq.Env.scenario(3)
    cases = [(xsq.Agent("q", s3), s1, "351 x 8", "39 states and 8 actions"),
             (xsq.Agent("q", s1), s3, "39 x 8", "351 states and 8 actions"),
             (xsq.Agent("q", xsq.Env.create("cliffwalking")), xsq.Env.create("frozenlake"),
              "48 x 4", "16 states and 4 actions")]
    for agent, env, mine, theirs in cases:
        with pytest.raises(ValueError) as e:
            agent.evaluate(env)
        assert isinstance(e.value, xsq.XsqError)
        for part in ("xsq_agent_evaluate", mine, theirs):
            assert part in str(e.value)
    assert isinstance(xsq.Agent("q", s1).evaluate(s1, episodes=2), float)
