#!/usr/bin/env python3
"""MDP files with a controlled similarity structure (docs/study/structure.md).

    python3 docs/study/gen_structured_mdp.py OUTDIR [SEED]

Writes OUTDIR/copies-noise-N.mdp ("xsq-mdp 1") for N in 0, 0.05, 0.1, 0.2, 0.5, 1: K = 8 groups
of C = 4 copies of a state, 4 actions, and a terminal goal. The copies of a group have nearly the
same features (x = [g, 0.1 c / C]: inverse_distance puts them above 0.8, other groups below 0.5)
and, at noise 0, the same dynamics: action a from group g goes to a uniformly drawn copy of group
next[g][a] with reward r[g][a] (the group's base, drawn once from SEED), or into the goal (+10)
for the one action of the groups next to it. At noise N each copy redraws its own next group with
probability N and adds N times a standard normal to its rewards, so its optimal values and actions
move away from its group's: the score falls as N grows. Start: group K-1's copy 0; 100 steps.
"""

import os
import random
import sys

K, C, A = 8, 4, 4
NOISES = [0.0, 0.05, 0.1, 0.2, 0.5, 1.0]


def write(path, noise, seed):
    base = random.Random(seed)
    nxt = [[base.randrange(K) for _ in range(A)] for _ in range(K)]
    rew = [[-base.uniform(0.5, 1.5) for _ in range(A)] for _ in range(K)]
    goal_action = [base.randrange(A) for _ in range(K)]
    near_goal = {0, 1}  # these groups reach the goal with their goal action
    rng = random.Random(seed * 1000 + int(noise * 1000))
    n = K * C
    lines = ["xsq-mdp 1", "# docs/study/gen_structured_mdp.py noise %r seed %d" % (noise, seed),
             "states %d 2" % (n + 1), "actions %d 1" % A, "max_steps 100"]
    for g in range(K):
        for c in range(C):
            lines.append("state %d %r %r" % (g * C + c, float(g), 0.1 * c / C))
    lines.append("state %d %r 0" % (n, float(K + 10)))
    lines += ["action %d %r" % (a, 10.0 * a) for a in range(A)]
    lines += ["terminal %d" % n, "start %d 1" % ((K - 1) * C)]
    for g in range(K):
        for c in range(C):
            s = g * C + c
            for a in range(A):
                r = rew[g][a] + noise * rng.gauss(0.0, 1.0)
                if g in near_goal and a == goal_action[g]:
                    lines.append("t %d %d 1 %d %r 1" % (s, a, n, 10.0 + noise * rng.gauss(0, 1)))
                    continue
                to = nxt[g][a] if rng.random() >= noise else rng.randrange(K)
                p = repr(1.0 / C)
                lines.append("t %d %d " % (s, a) + "  ".join(
                    "%s %d %r 0" % (p, to * C + k, r) for k in range(C)))
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")


def main(argv):
    if len(argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    out = argv[1]
    seed = int(argv[2]) if len(argv) == 3 else 1
    os.makedirs(out, exist_ok=True)
    for noise in NOISES:
        write(os.path.join(out, "copies-noise-%g.mdp" % noise), noise, seed)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
