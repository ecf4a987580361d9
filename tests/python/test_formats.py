"""Old files keep loading: the format fixtures of tests/fixtures/formats (written by
make_fixtures.sh with the version named in each file name) read with today's reader give the
results they were written with. A checkpoint loads to the Q-table it saved (SHA-256 of its bytes)
and resumes to the Q-table the writer's own run reached; an MDP file loads to the model it was
written from. A new format version adds fixtures beside these, and these must keep passing
(docs/compatibility.md)."""

import hashlib
import json
import os

import numpy as np
import pytest

import xsq

FIXTURES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fixtures", "formats")

with open(os.path.join(FIXTURES, "checkpoints.json")) as _f:
    CHECKPOINTS = json.load(_f)


def sha(agent):
    return hashlib.sha256(agent.q().tobytes()).hexdigest()


def test_every_checkpoint_version_has_a_fixture():
    # the writer's versions today: 1 (stateless environments) and 2 (stateful ones)
    assert sorted({c["version"] for c in CHECKPOINTS.values()}) == [1, 2]


@pytest.mark.parametrize("name", sorted(CHECKPOINTS))
def test_checkpoint_fixture_loads_and_resumes(name):
    c = CHECKPOINTS[name]
    path = os.path.join(FIXTURES, name + ".xsqckpt")
    with open(path, "rb") as f:
        head = f.read(12)
    assert int.from_bytes(head[8:12], "little") == c["version"], "the file is not its version"
    env = xsq.Env.create(c["env"], c["env_config"])
    agent = xsq.Agent.load(path, env)
    assert agent.steps == c["steps"]
    assert sha(agent) == c["q_sha256"]
    agent.train_resume(env, c["resume"])
    assert sha(agent) == c["q_sha256_resumed"]


def test_mdp_fixture_loads_to_the_model_it_was_written_from():
    path = os.path.join(FIXTURES, "frozenlake-4x4-v1.mdp")
    with open(path) as f:
        text = f.read()
    assert text.startswith("xsq-mdp 1\n")
    loaded = xsq.Env.from_mdp(path)
    builtin = xsq.Env.create("frozenlake", {"env.frozenlake.map": "4x4"})
    assert loaded.to_mdp() == text  # read and written back: the same bytes
    assert (loaded.num_states, loaded.num_actions, loaded.max_steps) == \
        (builtin.num_states, builtin.num_actions, builtin.max_steps)
    v_loaded, _ = loaded.solve(0.99)
    v_builtin, _ = builtin.solve(0.99)
    assert np.array_equal(v_loaded, v_builtin)


def test_mdp_v2_fixture_has_the_builtin_flags():
    path = os.path.join(FIXTURES, "frozenlake-4x4-v2.mdp")
    with open(path) as f:
        text = f.read()
    assert text.startswith("xsq-mdp 2\n")
    loaded = xsq.Env.from_mdp(path)
    builtin = xsq.Env.create("frozenlake", {"env.frozenlake.map": "4x4"})
    assert loaded.to_mdp() == text == builtin.to_mdp()
    v_loaded, _ = loaded.solve(0.99)
    v_builtin, _ = builtin.solve(0.99)
    assert np.array_equal(v_loaded, v_builtin)
