"""Agent checkpoints from Python: agent.save(path), xsq.Agent.load(path, env) and
agent.train_resume(env, steps). For every algorithm, train(40,000) + save + load +
train_resume(40,000) equals train(80,000) bit for bit (Q-table and curve), on a slippery
environment; bad files and other environments raise with the path and the reason."""

import os

import numpy as np
import pytest

import xsq
from xsq import _lib


def slippery():
    return xsq.Env.create("frozenlake")  # slippery by default


@pytest.mark.parametrize("algorithm", xsq.algorithms())
def test_resume_across_a_checkpoint_equals_one_run(tmp_path, algorithm):
    env = slippery()
    kw = dict(eval_every=2000, eval_episodes=3, seed=4)
    whole = xsq.Agent(algorithm, env, {"seed": 6})
    whole_curve = whole.train(env, steps=80000, **kw)
    first = xsq.Agent(algorithm, env, {"seed": 6})
    curve = first.train(env, steps=40000, **kw)
    path = tmp_path / "agent.xsqckpt"
    first.save(path)
    first.close()
    loaded = xsq.Agent.load(path, env)
    assert loaded.algorithm == algorithm
    assert loaded.steps == 40000
    assert loaded.needs_next_action == whole.needs_next_action
    rest = loaded.train_resume(env, 40000)
    assert rest[0, 0] == 42000  # no point at the start of the resumed part
    joined = np.vstack([curve, rest])
    assert joined.shape == whole_curve.shape == (41, 2)
    assert joined.tobytes() == whole_curve.tobytes()
    assert loaded.q().tobytes() == whole.q().tobytes()


def test_second_train_call_starts_over(tmp_path):
    env = slippery()
    a, b = xsq.Agent("q", env), xsq.Agent("q", env)
    a.train(env, steps=2000, eval_every=0)
    a.train(env, steps=2000, eval_every=0)
    b.train(env, steps=2000, eval_every=0)
    b.train_resume(env, 2000)
    c = xsq.Agent("q", env)
    c.train(env, steps=4000, eval_every=0)
    assert b.q().tobytes() == c.q().tobytes()
    assert a.q().tobytes() != c.q().tobytes()


def test_errors_name_the_file_and_the_fault(tmp_path):
    env = slippery()
    agent = xsq.Agent("xsq", env)
    with pytest.raises(_lib.XsqRuntimeError, match="no training run to resume"):
        agent.train_resume(env, 10)
    agent.train(env, steps=500, eval_every=0)
    path = tmp_path / "a.xsqckpt"
    agent.save(str(path))
    data = path.read_bytes()

    with pytest.raises(_lib.XsqOSError, match="cannot open checkpoint .*No such file"):
        xsq.Agent.load(tmp_path / "missing", env)
    with pytest.raises(_lib.XsqOSError, match="cannot write checkpoint"):
        agent.save(tmp_path / "no" / "such" / "folder")
    with pytest.raises(TypeError, match="needs an xsq.Env"):
        xsq.Agent.load(path, object())
    bad = tmp_path / "bad.xsqckpt"
    for content, reason in [(data[:len(data) // 2], "truncated"),
                            (data[:40] + bytes([data[40] ^ 1]) + data[41:], "checksum mismatch"),
                            (b"not a checkpoint", "not an xsq agent checkpoint"),
                            (data[:8] + b"\x07" + data[9:], "format version 7")]:
        bad.write_bytes(content)
        with pytest.raises(_lib.XsqValueError, match=reason) as info:
            xsq.Agent.load(bad, env)
        assert str(bad) in str(info.value)
    other = xsq.Env.create("frozenlake", {"env.frozenlake.map": "8x8"})
    with pytest.raises(_lib.XsqValueError, match="saved for another environment: it has 16 states"):
        xsq.Agent.load(path, other)
    with pytest.raises(_lib.XsqValueError, match="ran on another environment"):
        agent.train_resume(other, 10)


def test_similarity_given_as_a_function(tmp_path):
    env = slippery()

    def near(p, rows):
        x, _ = p
        xs, _ = rows
        return 1.0 / (1.0 + np.abs(xs - x).sum(axis=1))

    sim = xsq.Similarity.from_function(near, name="near")
    agent = xsq.Agent("xsq", env, similarity=sim)
    agent.train(env, steps=3000, eval_every=0)
    path = tmp_path / "s.xsqckpt"
    agent.save(path)
    with pytest.raises(_lib.XsqValueError, match="similarity handle 'near'"):
        xsq.Agent.load(path, env)
    with pytest.raises(ValueError, match="registry or a similarity"):
        xsq.Agent.load(path, env, registry=xsq.Registry.default(), similarity=sim)
    loaded = xsq.Agent.load(path, env, similarity=sim)
    agent.train_resume(env, 1000)
    loaded.train_resume(env, 1000)
    assert loaded.q().tobytes() == agent.q().tobytes()
    assert os.path.getsize(path) > 0


def test_save_refuses_a_path_that_is_not_a_regular_file(tmp_path):
    """agent.save replaces only a regular file: a FIFO, /dev/null, a folder or a symbolic link is
    refused naming its kind, and left as it was (the link's target too)."""
    agent = xsq.Agent("q", slippery())
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(_lib.XsqOSError, match="it is a FIFO"):
        agent.save(fifo)
    assert fifo.is_fifo()
    with pytest.raises(_lib.XsqOSError, match="'/dev/null': it is a character device"):
        agent.save("/dev/null")
    assert os.path.exists("/dev/null") and not os.path.isfile("/dev/null")
    with pytest.raises(_lib.XsqOSError, match="it is a directory"):
        agent.save(tmp_path)
    target = tmp_path / "target.xsqckpt"
    agent.save(target)
    before = target.read_bytes()
    link = tmp_path / "link.xsqckpt"
    link.symlink_to(target)
    with pytest.raises(_lib.XsqOSError, match="it is a symbolic link; saving replaces the link"):
        agent.save(link)
    assert link.is_symlink() and target.read_bytes() == before
