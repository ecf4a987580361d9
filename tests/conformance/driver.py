"""The Python driver of the conformance suite (README.md here): runs scenarios.txt through the
xsq package (Env, Agent, Config; no private call) and compares each result with the expected one.

    python3 driver.py scenarios.txt      exit 0 when every result matches, 1 otherwise
"""

import os
import re
import sys
import tempfile

import numpy as np

import xsq

STATUS_NAMES = ["OK", "NULL_ARGUMENT", "INVALID_ARGUMENT", "OUT_OF_RANGE", "UNKNOWN_KEY",
                "WRONG_TYPE", "PARSE", "IO", "BUFFER_TOO_SMALL", "CALLBACK", "NUMERIC",
                "UNKNOWN_NAME", "OUT_OF_MEMORY", "INTERNAL", "PLUGIN_NOT_LOADABLE",
                "PLUGIN_NO_ENTRY", "PLUGIN_ABI_MISMATCH", "PLUGIN_STRUCT_SIZE",
                "PLUGIN_MISSING_FUNCTION", "PLUGIN_INVALID_NAME", "PLUGIN_DUPLICATE",
                "PLUGIN_CREATE", "PLUGIN_CONTRACT", "STATE", "CANCELLED"]

INT = re.compile(r"^[+-]?[0-9]+$")


def value(text):
    """A KEY=VALUE value by its spelling: true/false, an integer, another number, a string."""
    if text in ("true", "false"):
        return text == "true"
    if INT.match(text):
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text


def config(tokens):
    return xsq.Config({k: value(v) for k, v in (t.split("=", 1) for t in tokens)})


def number(x):
    return "%.17g" % x


def fnv1a64(data):
    h = 0xcbf29ce484222325
    for b in data:
        h = ((h ^ b) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


class World:
    def __init__(self, ckpt, base):
        self.env = self.agent = None
        self.state = 0
        self.ckpt = ckpt
        self.base = base  # the description's folder, for relative paths

    def corridor(self, n, max_steps):
        # The corridor of README.md: a draw that is a multiple of 5 leaves the state as it is.
        def step(s, a, random):
            t = s if random % 5 == 0 else (s + 1 if a == 1 else max(s - 1, 0))
            return t, (10.0 if t == n - 1 else -1.0), t == n - 1

        return xsq.Env.from_callbacks(np.arange(float(n)).reshape(n, 1), [[-1.0], [1.0]],
                                      lambda random: 0, step, max_steps=max_steps)

    def step(self, a):
        s, r, term, trunc, _ = self.env.step(a)
        self.state = s
        return r, term, trunc

    def run(self, c, t):
        """The result tokens of command c with arguments t."""
        if c == "env":
            self.env = self.agent = None
            self.env = xsq.Env.create(t[0], config(t[1:]))
            return []
        if c == "corridor":
            self.env = self.agent = None
            self.env = self.corridor(int(t[0]), int(t[1]))
            return []
        if c == "reset":
            self.state = self.env.reset(seed=int(t[0]) if t else None)[0]
            return [str(self.state)]
        if c == "step":
            r, term, trunc = self.step(int(t[0]))
            return [str(self.state), number(r), str(int(term)), str(int(trunc))]
        if c in ("walk", "episode"):
            ret, n, term, trunc = 0.0, 0, False, False
            while not (term or trunc):
                a = int(t[0]) if c == "walk" else self.agent.act(self.state)
                r, term, trunc = self.step(a)
                ret += r
                n += 1
            return [str(n), str(self.state), number(ret), str(int(term)), str(int(trunc))]
        if c == "agent":
            self.agent = None
            self.agent = xsq.Agent(t[0], self.env, config(t[1:]))
            return []
        if c == "agent_seed":
            self.agent.seed(int(t[0]))
            return []
        if c == "act":
            return [str(self.agent.act(int(t[0]))) for _ in range(int(t[1]))]
        if c == "update":
            self.agent.update(int(t[0]), int(t[1]), float(t[2]), int(t[3]), t[4] != "0")
            return []
        if c == "update_next":
            self.agent.update(int(t[0]), int(t[1]), float(t[2]), int(t[3]), t[4] != "0",
                              next_action=int(t[5]), next_greedy=t[6] != "0")
            return []
        if c == "q":
            return [number(self.agent.q_value(int(t[0]), int(t[1])))]
        if c == "qsum":
            q = np.ascontiguousarray(self.agent.q(), dtype="<f8")
            return ["%016x" % fnv1a64(q.tobytes())]
        if c == "train":
            o = {k: value(v) for k, v in (x.split("=", 1) for x in t)}
            curve = self.agent.train(self.env, steps=o.get("train.steps", 80000),
                                     eval_every=o.get("train.eval_every", 500),
                                     eval_episodes=o.get("train.eval_episodes", 21),
                                     seed=o.get("train.seed", 0),
                                     eval_at_start=o.get("train.eval_at_start", True))
            return ["%d:%s" % (int(s), number(m)) for s, m in curve]
        if c == "save_load":
            try:
                self.agent.save(self.ckpt)
                self.agent = xsq.Agent.load(self.ckpt, self.env)
            finally:
                if os.path.exists(self.ckpt):
                    os.remove(self.ckpt)
            return []
        if c == "load":
            self.agent = xsq.Agent.load(os.path.join(self.base, t[0]), self.env)
            return []
        raise SyntaxError("unknown command %r" % c)


def same(expected, actual):
    """Token by token: the same text, or the same numbers (step:mean pairs part by part)."""
    if len(expected) != len(actual):
        return False
    for e, a in zip(expected, actual):
        if e == a:
            continue
        ep, ap = e.split(":"), a.split(":")
        try:
            if len(ep) != len(ap) or any(float(x) != float(y) for x, y in zip(ep, ap)):
                return False
        except ValueError:
            return False
    return True


def main(path):
    failures = commands = scenarios = 0
    scenario = "(none)"
    with tempfile.TemporaryDirectory() as tmp:
        world = World(os.path.join(tmp, "agent.ckpt"), os.path.dirname(os.path.abspath(path)))
        with open(path) as f:
            for lineno, line in enumerate(f, 1):
                line = line.strip()
                if not line or line.startswith("#"):
                    continue
                if line.startswith("scenario "):
                    world = World(world.ckpt, world.base)
                    scenario = line[len("scenario "):]
                    scenarios += 1
                    continue
                command, _, expected = line.partition("=>")
                tokens = command.split()
                try:
                    result = world.run(tokens[0], tokens[1:]) or ["ok"]
                except xsq.XsqError as e:
                    result = ["!" + STATUS_NAMES[e.status]]
                commands += 1
                if not same(expected.split(), result):
                    failures += 1
                    print("%s:%d: scenario %s: %s\n  expected: %s\n  got:      %s"
                          % (path, lineno, scenario, command.strip(), expected.strip(),
                             " ".join(result)), file=sys.stderr)
    print("Python driver: %d scenarios, %d commands, %d mismatches"
          % (scenarios, commands, failures))
    return 0 if failures == 0 else 1


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: driver.py scenarios.txt")
    sys.exit(main(sys.argv[1]))
