"""Every xsq_status and the Python exception it raises: the documented mapping, and one real case
per status that Python can reach (each through the library, not by calling check() directly)."""

import ctypes
import math
import os
import re

import pytest

import xsq
from xsq import _lib

HERE = os.path.dirname(os.path.abspath(__file__))
INCLUDE = os.environ.get("XSQ_INCLUDE_DIR", os.path.join(HERE, "..", "..", "capi", "include"))
FIXTURES = os.environ.get("XSQ_TEST_FIXTURE_DIR")

# The mapping as documented (docs/python.md, "Errors"): a changed entry is a user-visible change.
DOCUMENTED = {
    1: xsq.XsqValueError, 2: xsq.XsqValueError, 3: xsq.XsqIndexError, 4: xsq.XsqKeyError,
    5: xsq.XsqTypeError, 6: xsq.XsqValueError, 7: xsq.XsqOSError, 8: xsq.XsqValueError,
    9: xsq.XsqRuntimeError, 10: xsq.XsqValueError, 11: xsq.XsqKeyError, 12: xsq.XsqMemoryError,
    13: xsq.XsqRuntimeError, 14: xsq.XsqOSError, 15: xsq.XsqOSError, 16: xsq.XsqOSError,
    17: xsq.XsqOSError, 18: xsq.XsqOSError, 19: xsq.XsqOSError, 20: xsq.XsqOSError,
    21: xsq.XsqValueError, 22: xsq.XsqValueError, 23: xsq.XsqRuntimeError,
    24: xsq.XsqRuntimeError,
}
# Statuses no Python call can provoke on purpose.
UNREACHABLE = {
    12: "out of memory: not provoked in a test",
    13: "an internal error is a libxsq bug",
}


def header_statuses():
    with open(os.path.join(INCLUDE, "xsq", "common.h"), encoding="utf-8") as f:
        text = f.read()
    return {int(v): k for k, v in re.findall(r"\b(XSQ_ERR_\w+)\s*=\s*(\d+)", text)}


def test_every_status_of_the_header_has_its_documented_class():
    statuses = header_statuses()
    assert set(statuses) == set(DOCUMENTED), "header statuses %s" % sorted(statuses)
    for code, cls in DOCUMENTED.items():
        assert _lib._ERRORS[code] is cls, "%s (%d) maps to %s" % (
            statuses[code], code, _lib._ERRORS[code].__name__)


def fixture(*parts):
    if not FIXTURES:
        pytest.skip("XSQ_TEST_FIXTURE_DIR is not set (ctest sets it)")
    return os.path.join(FIXTURES, *parts)


def load(*paths):
    r = xsq.Registry()
    for p in paths:
        r.load(p)
    return r


def cases():
    env = xsq.Env.scenario(1)
    small = xsq.Env.from_map("S.G\n")
    agent = xsq.Agent("q", env)
    bad_reset = xsq.Env.from_callbacks([[0.0], [1.0]], [[0.0]], lambda r: 7,
                                       lambda s, a, r: (0, 0.0, False), max_steps=5)
    out_len = ctypes.c_size_t()
    cancel = _lib.PROGRESS_FN(lambda _user, _step: 1)
    return {
        1: lambda: _lib.check(_lib.lib.xsq_env_num_states(None, ctypes.byref(ctypes.c_int32()))),
        2: lambda: agent.train(small, steps=10),  # the table does not fit the environment
        3: lambda: agent.act(999),
        4: lambda: xsq.Config({"alpah": 0.1}),
        5: lambda: xsq.Config({"epsilon.steps": 0.5}),
        6: lambda: xsq.Env.from_map("S.x\n"),
        7: lambda: xsq.Env.from_file("/nonexistent/folder/m.map"),
        8: lambda: _lib.check(_lib.lib.xsq_agent_get_q(agent.handle, (ctypes.c_double * 1)(), 1,
                                                       ctypes.byref(out_len))),
        9: lambda: bad_reset.reset(),
        10: lambda: xsq.Config({"alpha": math.nan}),
        11: lambda: xsq.Agent("no_such_algorithm", env),
        14: lambda: load(fixture("refused", "libxsq_garbage.so")),
        15: lambda: load(fixture("refused", "libxsq_noentry.so")),
        16: lambda: load(fixture("refused", "libxsq_abi.so")),
        17: lambda: load(fixture("refused", "libxsq_size.so")),
        18: lambda: load(fixture("refused", "libxsq_missing.so")),
        19: lambda: load(fixture("refused", "libxsq_badname.so")),
        20: lambda: load(fixture("dup_a", "libxsq_dup.so"), fixture("dup_b", "libxsq_dup.so")),
        21: lambda: xsq.Registry.default().similarity("gaussian", "sigma=1"),
        22: lambda: load(fixture("behave", "libxsq_over.so")).similarity("over_fixture").check(env),
        23: lambda: xsq.Env.scenario(1).step(0),
        24: lambda: _lib.check(_lib.lib.xsq_agent_train_progress(
            agent.handle, env.handle, None, _lib.EVAL_FN(0), cancel, 1, None)),
    }, (env, small, agent, bad_reset, cancel)


@pytest.mark.parametrize("code", sorted(DOCUMENTED))
def test_each_status_raises_its_class(code):
    if code in UNREACHABLE:
        pytest.skip(UNREACHABLE[code])
    table, keep = cases()
    with pytest.raises(xsq.XsqError) as e:
        table[code]()
    assert e.value.status == code, "expected %d, got %d: %s" % (code, e.value.status, e.value)
    assert type(e.value) is DOCUMENTED[code]
    assert e.value.message  # libxsq's message, never empty
    del keep


def test_a_64_bit_seed_is_not_cut():
    # With slip, the dynamics depend on the seed: 3 and 2**32 + 3 must give different episodes.
    def trajectory(seed):
        env = xsq.Env.scenario(1, {"env.grid.slip": 0.5})
        s, _ = env.reset(seed=seed)
        states = [s]
        for _ in range(60):
            s, _, term, trunc, _ = env.step(1)
            states.append(s)
            if term or trunc:
                break
        return states

    assert trajectory(3) == trajectory(3)
    assert trajectory(3) != trajectory(2**32 + 3)
    assert trajectory(2**64 - 1) == trajectory(2**64 - 1)


def test_embedded_nul_is_refused_not_cut(tmp_path):
    # C reads a string up to its first NUL: without the check, the call would run on a shorter
    # string (a different path, key, value or name). ValueError naming the function and the
    # argument, as Python's own open() raises.
    env = xsq.Env.scenario(1)
    agent = xsq.Agent("q", env)

    def refused(call, *names):
        with pytest.raises(ValueError) as e:
            call()
        for name in names + ("NUL",):
            assert name in str(e.value)

    target = tmp_path / "run.xsqckpt"
    refused(lambda: agent.save(str(target) + "\0.bak"), "Agent.save", "path")
    assert not target.exists()
    agent.save(target)
    refused(lambda: xsq.Agent.load(str(target) + "\0x", env), "Agent.load", "path")
    text = xsq.Env.create("frozenlake").to_mdp()
    refused(lambda: xsq.Env.from_mdp(text + "\0garbage"), "Env.from_mdp", "text")
    refused(lambda: xsq.Config({"alpha\0x": 0.5}), "Config", "key")
    c = xsq.Config()
    refused(lambda: c.__setitem__("xsq.threshold", "linear\0x"), "Config", "xsq.threshold")
    assert c["xsq.threshold"] == "linear"
    refused(lambda: xsq.Agent("q\0x", env), "Agent", "algorithm")
    refused(lambda: xsq.Env.create("grid\0x"), "Env.create", "name")
