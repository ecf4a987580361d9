"""The toy-text options (docs/environments-toytext.md, docs/environments-taxi.md) through the
Python binding: the keys in a config dict, their errors, the taxi rendering, an unlimited
cliffwalking episode."""

import pytest

import xsq


def test_frozenlake_desc_and_schedule_from_a_dict():
    env = xsq.Env.create("frozenlake", {"env.frozenlake.desc": "SHF/FFG",
                                        "env.frozenlake.slippery": False,
                                        "env.frozenlake.reward_schedule": "2/-1/-0.5"})
    assert env.num_states == 6 and env.layout() == "SHF\nFFG\n"
    s, _ = env.reset(seed=0)
    assert s == 0
    assert env.step(1)[:3] == (3, -0.5, False)  # down: frozen
    assert env.step(2)[:3] == (4, -0.5, False)  # right: frozen
    assert env.step(2)[:3] == (5, 2.0, True)    # right: the goal
    with pytest.raises(ValueError,
                       match=r"env\.frozenlake\.desc.*row 2 has 2 cells but row 1 has 3"):
        xsq.Env.create("frozenlake", {"env.frozenlake.desc": "SHF/FG"})
    with pytest.raises(ValueError, match=r"env\.frozenlake\.desc.*no goal cell 'G'"):
        xsq.Env.create("frozenlake", {"env.frozenlake.desc": "SHF/FFF"})
    with pytest.raises(ValueError, match=r"env\.frozenlake\.reward_schedule"):
        xsq.Env.create("frozenlake", {"env.frozenlake.reward_schedule": "1,0,0"})
    with pytest.raises(ValueError, match=r"env\.frozenlake\.success_rate' must be in \[0, 1\]"):
        xsq.Env.create("frozenlake", {"env.frozenlake.success_rate": 1.5})


def test_taxi_render_names_passenger_and_destination():
    taxi = xsq.Env.create("taxi")
    assert taxi.layout(328).splitlines()[4:] == [
        "| |@: | : |", "|Y| : |B: |", "+---------+", "passenger at Y, destination R"]
    s, _ = taxi.reset(seed=3)
    last = taxi.render().splitlines()[-1]
    letters = "RGYB"
    dest, passenger = letters[s % 4], (s // 4) % 5
    assert last == "passenger at %s, destination %s" % (letters[passenger], dest)
    assert taxi.render().count("@") == 1


def test_fickle_taxi_is_stateful_without_a_model():
    env = xsq.Env.create("taxi", {"env.taxi.fickle_passenger": True, "env.taxi.rainy": True})
    with pytest.raises(Exception, match="no exact model"):
        env.to_mdp()
    s, _ = env.reset(seed=1)
    for a in [0, 1, 2, 3, 4, 5] * 5:
        s, r, term, trunc, _ = env.step(a)
        if term or trunc:
            break
    assert 0 <= s < 500


def test_cliffwalking_without_a_step_limit():
    env = xsq.Env.create("cliffwalking", {"env.cliffwalking.max_steps": 0,
                                          "env.cliffwalking.slippery": True})
    assert env.max_steps == 0
    env.reset(seed=0)
    for _ in range(500):
        _, _, term, trunc, _ = env.step(3)  # left, from the start: never the cliff, never the goal
        assert not term and not trunc
    # Greedy evaluation needs a step limit, and says so.
    with pytest.raises(ValueError, match=r"max_steps > 0"):
        xsq.Agent("q", env).evaluate(env)
