"""MDP files from Python (docs/mdp-format.md): Env.from_mdp, Env.from_arrays, Env.to_mdp."""
import os

import pytest

import xsq

FIXTURE = os.path.join(os.path.dirname(__file__), "..", "fixtures", "mdps", "frozenlake-4x4.mdp")


def test_frozenlake_round_trip():
    builtin = xsq.Env.create("frozenlake")
    text = builtin.to_mdp()
    assert text.startswith("xsq-mdp 2\n")  # its holes are catastrophes (version 2's flags)
    back = xsq.Env.from_mdp(text)
    assert back.to_mdp() == text
    q1, r1 = builtin.solve(0.99)
    q2, r2 = back.solve(0.99)
    assert r1 == r2
    assert (q1 == q2).all()
    from_file = xsq.Env.from_mdp(FIXTURE)
    assert from_file.to_mdp() == text
    assert from_file.solve(0.99)[1] == r1


def test_from_mdp_errors():
    with pytest.raises(xsq.XsqError) as e:
        xsq.Env.from_mdp("xsq-mdp 3\n")
    assert "<string>: line 1: header: unsupported version '3'" in str(e.value)
    with pytest.raises(xsq.XsqError) as e:
        xsq.Env.from_mdp("/nonexistent-dir/none.mdp")
    assert "/nonexistent-dir/none.mdp" in str(e.value)


def test_from_arrays_matches_frozenlake():
    np = pytest.importorskip("numpy")
    builtin = xsq.Env.create("frozenlake")
    lake = "SFFFFHFHFFFHHFFG"
    n, m = 16, 4
    P = np.zeros((n, m, n))
    R = np.zeros((n, m, n))
    moves = [(0, -1), (1, 0), (0, 1), (-1, 0)]
    for s in range(n):
        for a in range(m):
            for k in range(3):
                dr, dc = moves[(a + 3 + k) % 4]
                r = min(max(s // 4 + dr, 0), 3)
                c = min(max(s % 4 + dc, 0), 3)
                P[s, a, r * 4 + c] += 1 / 3
                R[s, a, r * 4 + c] = 1.0 if lake[r * 4 + c] == "G" else 0.0
    terminal = np.array([ch in "HG" for ch in lake])
    env = xsq.Env.from_arrays(P, R, terminal=terminal, max_steps=100)
    _, r1 = builtin.solve(0.99)
    _, r2 = env.solve(0.99)
    assert r2 == pytest.approx(r1, abs=1e-9)
    state, _ = env.reset(seed=1)
    assert state == 0


def test_from_arrays_bad_arrays():
    np = pytest.importorskip("numpy")
    P = np.zeros((2, 1, 2))
    P[0, 0, 1] = 1.0
    P[1, 0, 1] = 1.0
    R = np.zeros((2, 1))
    xsq.Env.from_arrays(P, R)  # fine
    with pytest.raises(ValueError, match=r"P must have shape \(S, A, S\)"):
        xsq.Env.from_arrays(np.zeros((2, 2)), R)
    with pytest.raises(ValueError, match=r"R must have shape"):
        xsq.Env.from_arrays(P, np.zeros((3, 1)))
    bad = P.copy()
    bad[0, 0, 1] = 0.9
    with pytest.raises(ValueError, match=r"P\[0, 0, :\] sums to 0.9"):
        xsq.Env.from_arrays(bad, R)
    bad[0, 0, 0] = -0.1
    with pytest.raises(ValueError, match=r"P\[0, 0, 0\] is -0.1: negative"):
        xsq.Env.from_arrays(bad, R)
    with pytest.raises(ValueError, match=r"R\[0, 0, 0\] is nan: not finite"):
        xsq.Env.from_arrays(P, np.array([[np.nan], [0.0]]))
    with pytest.raises(ValueError, match=r"terminal must have shape \(2,\)"):
        xsq.Env.from_arrays(P, R, terminal=[True])
    with pytest.raises(ValueError, match=r"start state 5 outside"):
        xsq.Env.from_arrays(P, R, start=5)
    with pytest.raises(ValueError, match=r"state_features must have shape \(2, d\)"):
        xsq.Env.from_arrays(P, R, state_features=np.zeros((3, 1)))
