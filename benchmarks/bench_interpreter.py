"""Interpreter speed: 1000 and 10,000 counting agents (against python-agentspeak 0.2.2), a 500-agent token ring.

`interpreter.counting` is the workload of python-agentspeak's examples/counting: each agent holds a
counter belief and increments it by a rule until 5. Both sides build their 1000 agents from source
and run them to the end, in the same run; the row is agents counted per second (build + run).
`interpreter.token_ring` passes one token around a ring of 500 agents (an INFORM to the successor
at each tick that holds the token); messages per CPU second. Its anchor is the same ring in
SimPy: 500 processes, one Store each as the mail box, each hop waiting the virtual time a hop takes
in ours (so both simulate the same timeline), with no interpreter at all: the row says what the
agents' minds and ABCM/1 cost on top of a bare discrete-event message pass.
"""

from __future__ import annotations

import io

from common import best_time, row

from aop.lang import parse_source
from aop.runtime import Kernel, Network
from aop.runtime.bindings import Actions
from aop.runtime.system import AgentSpec, System

COUNTING_AOP = """
agent counter period 1 s
beliefs:
    B(count, 0)
capabilities:
    CAN(increment)
rules:
    COMMIT(true, count < 5, (counter, increment))
action increment()
"""

COUNTING_ASL = """
counter(0).
!count.
+!count : counter(X) & X < 5 <- -+counter(X + 1); !count.
+!count.
"""

RING_AOP = """
agent node period 1 ms
rules:
    COMMIT(INFORM(?from, token, ?n), ?n < limit and B(next, ?s), (node, pass.on(?s, ?n)))
macro pass.on(s, n):
    DO INFORM(s, token, n + 1)
"""

counting_actions = Actions("counter")


@counting_actions.primitive("increment", instructions=50)
def increment(ctx):
    ctx.believe("count", ctx.belief("count") + 1)


def run_counting(n: int) -> list:
    """Build and run `n` counting agents on one transputer; their final counts."""
    agent = parse_source(COUNTING_AOP, "counting.aop").agents[0]
    kernel = Kernel()
    kernel.add_processor("t0")
    system = System(kernel, [AgentSpec(agent, counting_actions, processor="t0", name=f"counter{i}")
                             for i in range(n)])
    system.run(until=5.5)
    return [a.mind.belief("count") for a in system.agents.values()]


def run_agentspeak(n: int) -> list:
    import agentspeak.runtime
    import agentspeak.stdlib
    env = agentspeak.runtime.Environment()
    source = io.StringIO(COUNTING_ASL)
    source.name = "counting.asl"
    agents = env.build_agents(source, n, agentspeak.stdlib.actions)
    env.run()
    return agents


def run_ring(agents: int, passes: int) -> float:
    """Pass a token `passes` times around `agents` agents on 4 transputers; returns the last count."""
    agent = parse_source(RING_AOP, "ring.aop").agents[0]
    names = [f"node{i}" for i in range(agents)]
    kernel = Kernel(Network.from_dict({"processors": {f"t{p}": {} for p in range(4)},
                                       "links": [["t0", "t1"], ["t1", "t2"], ["t2", "t3"], ["t3", "t0"]]}))
    specs = [AgentSpec(agent, None, processor=f"t{i % 4}", name=name,
                       beliefs={"next": names[(i + 1) % agents], "limit": float(passes)},
                       talks_to=[names[(i + 1) % agents]]) for i, name in enumerate(names)]
    system = System(kernel, specs, externals=["starter"])
    system.external("starter").post_inform(names[0], "token", 0.0)
    system.run()
    holder = names[passes % agents]
    _last_ring_time[0] = kernel.now
    return system.agents[holder].mind.belief("token")


_last_ring_time = [0.0]


def run_ring_simpy(agents: int, passes: int, hop_s: float) -> int:
    """The anchor: a SimPy ring of `agents` processes, Stores as mail boxes, `hop_s` per hop."""
    import simpy
    env = simpy.Environment()
    boxes = [simpy.Store(env) for _ in range(agents)]
    last = [0]

    def node(i):
        inbox, out = boxes[i], boxes[(i + 1) % agents]
        while True:
            n = yield inbox.get()
            last[0] = n
            if n >= passes:
                return
            yield env.timeout(hop_s)
            yield out.put(n + 1)

    for i in range(agents):
        env.process(node(i))
    boxes[0].put(0)
    env.run()
    return last[0]


def benchmarks(quick: bool) -> list[dict]:
    """Rows: interpreter.counting (vs python-agentspeak), interpreter.token_ring."""
    n = 1000
    counts = run_counting(n)
    assert counts == [5] * n, counts[:5]
    ours = best_time(lambda: run_counting(n), 3)
    theirs = best_time(lambda: run_agentspeak(n), 3)
    passes = 5_000 if quick else 100_000
    assert run_ring(500, passes) == passes
    ring = best_time(lambda: run_ring(500, passes), 1)
    hop_s = _last_ring_time[0] / passes
    assert run_ring_simpy(500, passes, hop_s) == passes
    ring_simpy = best_time(lambda: run_ring_simpy(500, passes, hop_s), 3)
    big = 10_000
    ours_big = best_time(lambda: run_counting(big), 1 if quick else 2)
    theirs_big = best_time(lambda: run_agentspeak(big), 1 if quick else 2)
    return [row("interpreter.token_ring", passes / ring, "messages/s",
                anchor=f"simpy Store ring, same hop time", anchor_value=passes / ring_simpy),
            row("interpreter.counting", n / ours, "agents counted/s", anchor="python-agentspeak 0.2.2",
                anchor_value=n / theirs),
            row("interpreter.counting_10k", big / ours_big, "agents counted/s",
                anchor="python-agentspeak 0.2.2", anchor_value=big / theirs_big)]
