"""ABCM/1 messaging between agents (the paper's §2.1.3, §3.5 and Fig. 2).

Each agent is a control module (the interpreter's process, written by the caller) plus a *mail box*:
a high-priority daemon process on the agent's processor that buffers incoming messages and sends
outgoing ones, so agents talk asynchronously although every channel is a synchronous rendezvous.
The control module talks to its own mail box over memory channels through an `AgentPort`:

    msg    = yield from port.send("mapper", INFORM, ("altitude", 3.2))            # past: send, go on
    reply  = yield from port.ask("mapper", REQUEST, "search", timeout=0.05)       # now: wait; TIMEOUT
    future = yield from port.ask_later("mapper", REQUEST, "search")               # future: go on
    done   = yield from future.ready()            # has the reply arrived?  (non-blocking)
    reply  = yield from future.result(timeout=0.1)   # read it (wait at most 0.1 s; TIMEOUT)
    msgs   = yield from port.take_all()           # everything buffered: express first, then in order
    yield from port.send("pilot", INFORM, x, express=True)    # express: ahead of ordinary messages
    yield from port.reply(msg, INFORM, result)    # answer a now/future message

Outgoing messages wait in the sender's mail box, one FIFO queue per receiver (express messages in a
second queue served first); one courier process per receiver writes them, one at a time, on the
channel to the receiver's mail box — routed over the links when the two agents are on different
processors (a memory channel with no link cost when they share one). So order is preserved between
each pair of agents, and a slow link to one agent does not hold up messages to another.

A reply (a message whose `reply_to` names a now/future message) is kept for the waiting handle, not
put in the inbox; a reply that arrives after a now-type ask timed out goes to the inbox as an
ordinary message. All agents must be added (`MessageBus.agent`) and connected before the kernel
first runs.

Connections: `MessageBus(kernel)` (`connect="all"`) connects every pair of agents as they are added
(a channel and a courier per ordered pair: n·(n-1) couriers). `MessageBus(kernel, connect="explicit")`
connects only the pairs named with `bus.connect(a, b)` (both ways); a send to an agent the sender is
not connected to raises RuntimeModelError. Order is preserved per connected pair either way.

Arrivals: `port.pending` is the number of messages in the inbox not yet taken (what `take_all`
would return), `port.arrivals` the number ever put there, and `port.on_arrival`, when set, is called
with each message as it lands in the inbox (from the mail box process, in zero virtual time) — so a
control module can skip asking its mail box when nothing has come, or sleep until something does.

Lazy start: a mail box process starts when first needed — the first request from its port, or the
first message another mail box queues for it. An agent that never talks costs no mail box process;
a started one behaves as if it had been waiting since t = 0, except that its first CPU switch is paid
when it starts, not at t = 0. (Couriers start at once: they wait on their sender's mail box.)
"""

from __future__ import annotations

import enum
from collections import deque
from dataclasses import dataclass, replace
from typing import Any, Callable, Generator

from .channels import Input, Timeout, after, alt, halt
from .deadlock import NowWaits
from .errors import RuntimeModelError
from .kernel import Kernel
from .links import payload_bytes
from .processors import HIGH

MESSAGE_HEADER_BYTES = 16   # sender, receiver, performative+mode+express, message id: four words


class Performative(str, enum.Enum):
    """What a message does (AGENT0 / the paper's §5): inform a fact, request or unrequest an action."""

    INFORM = "INFORM"
    REQUEST = "REQUEST"
    UNREQUEST = "UNREQUEST"
    REFRAIN = "REFRAIN"


class Mode(str, enum.Enum):
    """ABCM/1 message-passing type of a send."""

    PAST = "past"      # send and go on
    NOW = "now"        # send and wait for the reply (with a timeout)
    FUTURE = "future"  # send, go on, read the reply later through a Future


INFORM, REQUEST, UNREQUEST, REFRAIN = (Performative.INFORM, Performative.REQUEST,
                                       Performative.UNREQUEST, Performative.REFRAIN)


class _Timeout:
    """The result of a now-type ask (or Future.result) whose reply did not come in time."""

    _instance = None

    def __new__(cls) -> "_Timeout":
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "TIMEOUT"

    def __bool__(self) -> bool:
        return False


TIMEOUT = _Timeout()


@dataclass(frozen=True)
class Message:
    """An inter-agent message. `msg_id` is "<sender>:<n>", unique per run; `reply_to` is the id of
    the message this one answers; `sent_at` is the virtual send time."""

    sender: str
    receiver: str
    performative: Performative
    content: Any
    mode: Mode = Mode.PAST
    express: bool = False
    msg_id: str = ""
    reply_to: str | None = None
    sent_at: float = 0.0

    @property
    def payload_bytes(self) -> int:
        """Wire size: a 16-byte header plus the size estimate of the content (links.payload_bytes)."""
        return MESSAGE_HEADER_BYTES + payload_bytes(self.content)

    def to_trace(self) -> dict:
        return {"id": self.msg_id, "from": self.sender, "to": self.receiver,
                "performative": self.performative.value, "content": self.content,
                "mode": self.mode.value, "express": self.express, "reply_to": self.reply_to}


class Future:
    """The handle of a future-type message: ask whether its reply has arrived, read it later."""

    def __init__(self, port: "AgentPort", message: Message):
        self.port = port
        self.message = message
        self._reply: Message | None = None

    def ready(self) -> Generator[Any, Any, bool]:
        """`yield from f.ready()`: True once the reply is in the mail box (does not wait)."""
        if self._reply is None:
            self.port._start()
            yield self.port._ctl.write(("poll", self.message.msg_id))
            self._reply = yield self.port._resp.read()
        return self._reply is not None

    def result(self, timeout: float | None = None) -> Generator[Any, Any, Message | _Timeout]:
        """`yield from f.result(timeout)`: the reply, waiting at most `timeout` s (None: forever);
        TIMEOUT if it has not come by then (the future stays valid)."""
        if self._reply is None:
            deadline = None if timeout is None else self.port.kernel.now + timeout
            self.port._start()
            yield self.port._ctl.write(("await", self.message.msg_id, deadline, False))
            reply = yield self.port._resp.read()
            if reply is TIMEOUT:
                return TIMEOUT
            self._reply = reply
        return self._reply


DEFAULT_MAILBOX_CAPACITY = 1000
"""Most messages an agent's inbox holds by default (a scenario sets `limits.mailbox_messages`):
beyond it an arriving message is dropped (the newest, so the order of what is read is kept) and
traced as `mailbox_overflow`. A reply awaited by a now/future send is never dropped."""


class AgentPort:
    """The control module's side of an agent's mail box. All methods are generators: `yield from`."""

    def __init__(self, bus: "MessageBus", name: str, processor: str | None):
        self.bus = bus
        self.kernel = bus.kernel
        self.name = name
        self.processor = processor
        self._ctl = self.kernel.channel(f"{name}.ctl")
        self._resp = self.kernel.channel(f"{name}.resp")
        self._count = 0
        self.pending = 0           # messages in the inbox, not yet taken
        self.arrivals = 0          # messages ever put in the inbox
        self.on_arrival: Callable[[Message], None] | None = None   # called as each one lands there
        self.started = False       # whether the mail box process runs (it starts when first needed)
        self._expected: set[str] = set()   # ids of sent now/future messages whose replies are held
        self.capacity = DEFAULT_MAILBOX_CAPACITY   # most messages waiting in the inbox; None: no bound
        self.overflowed = 0        # messages dropped because the inbox was full

    def _start(self) -> None:
        """Start the mail box process if it has not started yet (before the first request to it)."""
        if not self.started:
            self.started = True
            self.bus._start_mailbox(self)

    def _message(self, receiver: str, performative: Performative, content: Any, mode: Mode,
                 express: bool, reply_to: str | None) -> Message:
        if receiver not in self.bus.ports:
            raise RuntimeModelError(f"agent {self.name!r} sends to unknown agent {receiver!r} "
                                    f"(agents: {', '.join(sorted(self.bus.ports))})")
        self.bus.check_route(self.name, receiver)
        if receiver != self.name and receiver not in self.bus._outgoing[self.name]:
            raise RuntimeModelError(
                f"agent {self.name!r} sends to {receiver!r} but is not connected to it: "
                f"call bus.connect({self.name!r}, {receiver!r}) before the first run "
                f"(or use MessageBus(kernel, connect='all'))")
        self._count += 1
        return Message(self.name, receiver, Performative(performative), content, mode, express,
                       f"{self.name}:{self._count}", reply_to, self.kernel.now)

    def _post(self, msg: Message) -> Generator:
        self.bus.messages_sent += 1
        if self.kernel.trace is not None:
            self.kernel.trace.emit("send", msg=msg)
        self._start()
        if msg.receiver == self.name:
            yield self._ctl.write(("send", msg))
            return
        # To another agent: straight into the mail box's outgoing queue for that receiver, or to
        # its courier when that one is idle (the queues are the mail box's, on this transputer).
        if msg.mode is not Mode.PAST:
            self._expected.add(msg.msg_id)
        idle, give, express_out, ordinary_out, receiver = self.bus._outgoing[self.name][msg.receiver]
        receiver._start()          # the receiver's mail box will be needed
        if idle[0]:
            idle[0] = False
            yield give.write(msg)
        else:
            (express_out if msg.express else ordinary_out).append(msg)

    def send(self, receiver: str, performative: Performative, content: Any, *,
             express: bool = False) -> Generator[Any, Any, Message]:
        """Past type: hand the message to the mail box and go on. Returns the sent Message."""
        msg = self._message(receiver, performative, content, Mode.PAST, express, None)
        yield from self._post(msg)
        return msg

    def ask(self, receiver: str, performative: Performative, content: Any, timeout: float, *,
            express: bool = False) -> Generator[Any, Any, Message | _Timeout]:
        """Now type: send, then wait for the reply at most `timeout` s; the reply or TIMEOUT.
        A reply arriving after the timeout lands in the inbox as an ordinary message."""
        msg = self._message(receiver, performative, content, Mode.NOW, express, None)
        waits = self.bus.now_waits            # mutual waits are reported (aop.runtime.deadlock)
        waits.begin(self.name, receiver, msg.msg_id)
        try:
            yield from self._post(msg)
            if waits.check(self.name, self.kernel.now + timeout) is not None:
                yield halt("mutual wait")
            yield self._ctl.write(("await", msg.msg_id, self.kernel.now + timeout, True))
            return (yield self._resp.read())
        finally:
            waits.end(self.name)

    def ask_later(self, receiver: str, performative: Performative, content: Any, *,
                  express: bool = False) -> Generator[Any, Any, Future]:
        """Future type: send and go on; the returned Future gives the reply later."""
        msg = self._message(receiver, performative, content, Mode.FUTURE, express, None)
        yield from self._post(msg)
        return Future(self, msg)

    def reply(self, to: Message, performative: Performative, content: Any, *,
              express: bool = False) -> Generator[Any, Any, Message]:
        """Send `content` back to `to.sender` as the answer to `to` (past type)."""
        msg = self._message(to.sender, performative, content, Mode.PAST, express, to.msg_id)
        self.bus.now_waits.answered(to.msg_id)
        yield from self._post(msg)
        return msg

    def take_all(self) -> Generator[Any, Any, list[Message]]:
        """Every buffered incoming message, express ones first, each group in arrival order."""
        self._start()
        yield self._ctl.write(("take",))
        return (yield self._resp.read())


class MessageBus:
    """Creates agents' mail boxes and the channels between them on one kernel.

    `agent(name)` places the mail box on the agent's processor (from the kernel's network placement,
    or `processor=`) and returns its AgentPort; spawn the control module yourself on
    `port.processor`. `connect="all"` (default) connects every pair of agents as they are added;
    `connect="explicit"` connects only the pairs given to `connect(a, b)`.
    """

    def __init__(self, kernel: Kernel, connect: str = "all"):
        if connect not in ("all", "explicit"):
            raise ValueError(f"connect must be 'all' or 'explicit', not {connect!r}")
        self.kernel = kernel
        self.connect_mode = connect
        self.ports: dict[str, AgentPort] = {}
        self.messages_sent = 0
        self._incoming: dict[str, list] = {}
        self._outgoing: dict[str, dict[str, tuple]] = {}
        self._routes_ok: set[tuple[str, str]] = set()
        self._taps: dict[tuple[str, str], Callable[[Message], float | None]] = {}
        self.now_waits = NowWaits(kernel)     # who waits on whom in now-type sends

    def agent(self, name: str, processor: str | None = None) -> AgentPort:
        """Register agent `name` and create its mail box process; with `connect="all"` also its
        channels to and from every agent already on the bus."""
        if name in self.ports:
            raise RuntimeModelError(f"agent {name!r} is already on the bus")
        if self.kernel.started:
            raise RuntimeModelError(f"agent {name!r} added after the kernel started running; "
                                    f"add every agent before the first Kernel.run")
        net = self.kernel.network
        if processor is None and net is not None and name in net.placement:
            processor = net.placement[name]
        port = AgentPort(self, name, processor)
        self.ports[name] = port
        self._incoming[name] = []
        self._outgoing[name] = {}
        if self.connect_mode == "all":
            for other in list(self.ports):
                if other != name:
                    self._connect(other, name)
                    self._connect(name, other)
        return port

    def _start_mailbox(self, port: AgentPort) -> None:
        self.kernel.spawn(self._mailbox(port), name=f"{port.name}.mailbox", processor=port.processor,
                          priority=HIGH, daemon=True, channels=())

    def connect(self, a: str, b: str, *, both: bool = True) -> None:
        """Connect agent `a` to agent `b` (and `b` to `a` unless `both=False`): a channel to the
        receiver's mail box and a courier on the sender's side, once per ordered pair (connecting
        again is a no-op). A pair with no route over the links gets no channel; sending between
        them raises NoRouteError. Connect before the kernel first runs."""
        for name in (a, b):
            if name not in self.ports:
                raise RuntimeModelError(f"connect: unknown agent {name!r} "
                                        f"(agents: {', '.join(sorted(self.ports))})")
        if self.kernel.started:
            raise RuntimeModelError(f"connect({a!r}, {b!r}) after the kernel started running; "
                                    f"connect every pair before the first Kernel.run")
        for sender, receiver in ((a, b), (b, a)) if both else ((a, b),):
            if sender != receiver and receiver not in self._outgoing[sender]:
                self._connect(sender, receiver)

    def connected(self, a: str, b: str) -> bool:
        """Whether agent `a` can send to agent `b` (itself always)."""
        return a == b or b in self._outgoing[a]

    def peers(self, name: str) -> set[str]:
        """The agents `name` is connected to (a new set)."""
        return set(self._outgoing[name])

    def check_route(self, a: str, b: str) -> None:
        """Raise NoRouteError if agents `a` and `b` cannot reach each other over the links."""
        if (a, b) in self._routes_ok:
            return
        pa, pb = self.ports[a].processor, self.ports[b].processor
        if self.kernel.network is not None and pa is not None and pb is not None:
            self.kernel.network.route(pa, pb)
        self._routes_ok.add((a, b))

    # ----- faults (aop.scenario.faults) ---------------------------------------------------------------

    def tap(self, sender: str, receiver: str, verdict: Callable[[Message], float | None]) -> None:
        """Pass every message from `sender` to `receiver` through `verdict(msg)` in the sender's
        courier: None loses it, a time holds it until then (a delay); order per pair is kept."""
        self._taps[(sender, receiver)] = verdict

    def lose_messages_to(self, name: str) -> None:
        """Agent `name` is dead (its processor killed): from now on every message to it is lost on
        arrival — a sink reads each channel into its mail box — and its mail box never restarts."""
        port = self.ports[name]
        port.started = True
        for wire in self._incoming[name]:
            if wire._reader is None or wire._reader.state != "live":
                wire._reader = None
                self.kernel.spawn(_sink(wire), name=f"{wire.name}.lost", daemon=True, channels=(wire,))

    def _connect(self, sender: str, receiver: str) -> None:
        """Channel sender → receiver's mail box, and the courier on the sender's side that writes it.
        Pairs with no route get no channel; sending between them raises NoRouteError."""
        src, dst = self.ports[sender].processor, self.ports[receiver].processor
        try:
            wire = self.kernel.channel(f"{sender}->{receiver}", src=src, dst=dst)
        except RuntimeModelError:
            return
        give = self.kernel.channel(f"{sender}->{receiver}.give")
        idle = [False]            # the courier waits reading `give` (its queues are empty)
        express_out, ordinary_out = deque(), deque()
        self._incoming[receiver].append(wire)
        self._outgoing[sender][receiver] = (idle, give, express_out, ordinary_out, self.ports[receiver])
        self.kernel.spawn(_courier(idle, give, wire, express_out, ordinary_out, self._taps),
                          name=f"{sender}->{receiver}.courier", processor=src, priority=HIGH,
                          daemon=True, channels=(give, wire))

    def _mailbox(self, port: AgentPort) -> Generator:
        """The mail box of Fig. 2: buffer incoming messages, queue outgoing ones, answer the control module."""
        kernel, trace = self.kernel, self.kernel.trace
        ctl, resp = port._ctl, port._resp
        incoming = self._incoming[port.name]
        outgoing = self._outgoing[port.name]
        express_in: deque[Message] = deque()
        ordinary_in: deque[Message] = deque()
        expected = port._expected             # ids of now/future messages whose replies are held
        replies: dict[str, Message] = {}
        waiting: tuple[str, float | None, bool] | None = None   # (id, deadline, drop on timeout)

        def deliver(msg: Message) -> None:
            if trace is not None:
                trace.emit("receive", msg=msg)
            if msg.reply_to is not None and msg.reply_to in expected:
                expected.discard(msg.reply_to)
                replies[msg.reply_to] = msg
            elif port.capacity is not None and port.pending >= port.capacity:
                # full: drop the newest, so the agent still reads what came first, in order
                port.overflowed += 1
                if trace is not None:
                    trace.emit("mailbox_overflow", agent=port.name, msg=msg.msg_id, sender=msg.sender,
                               capacity=port.capacity, dropped=port.overflowed)
            else:
                (express_in if msg.express else ordinary_in).append(msg)
                port.pending += 1
                port.arrivals += 1
                if port.on_arrival is not None:
                    port.on_arrival(msg)

        # The guards are built once and updated in place (ctl, every incoming wire, the reply
        # timeout); rebuilt only if the connections changed. The kernel reads them only while this
        # process waits in the ALT. Outgoing messages to other agents do not pass through here:
        # AgentPort._post puts them in this mail box's queue for the receiver (or hands them to its
        # idle courier); the courier empties that queue, express first, before it waits again.
        shape = None
        while True:
            if shape != len(incoming):
                shape = len(incoming)
                timeout_guard = Timeout(0.0, when=False)
                guards = [Input(ctl)]
                guards += [Input(ch) for ch in incoming]
                guards.append(timeout_guard)
                command = alt(*guards)
            deadline = waiting[1] if waiting is not None else None
            if deadline is not None:
                timeout_guard.time = deadline
                timeout_guard.when = True
            else:
                timeout_guard.time = 0.0
                timeout_guard.when = False
            i, value = yield command
            if i == 0:
                request = value
                if request[0] == "send":
                    msg = request[1]
                    if msg.mode is not Mode.PAST:
                        expected.add(msg.msg_id)
                    if msg.receiver == port.name:
                        deliver(msg)
                    else:
                        queues = outgoing[msg.receiver]
                        queues[4]._start()          # the receiver's mail box will be needed
                        idle = queues[0]
                        if idle[0]:
                            idle[0] = False
                            yield queues[1].write(msg)
                        else:
                            (queues[2] if msg.express else queues[3]).append(msg)
                elif request[0] == "take":
                    batch = list(express_in) + list(ordinary_in)
                    express_in.clear()
                    ordinary_in.clear()
                    port.pending = 0
                    yield resp.write(batch)
                elif request[0] == "poll":
                    yield resp.write(replies.pop(request[1], None))
                else:   # ("await", id, deadline, drop_on_timeout)
                    waiting = (request[1], request[2], request[3])
            elif i <= len(incoming):
                deliver(value)
            if waiting is not None:
                msg_id, deadline, drop = waiting
                if msg_id in replies:
                    waiting = None
                    yield resp.write(replies.pop(msg_id))
                elif deadline is not None and kernel.now >= deadline:
                    waiting = None
                    if drop:
                        expected.discard(msg_id)
                    yield resp.write(TIMEOUT)


def _courier(idle: list, give: Any, wire: Any, express_out: deque, ordinary_out: deque,
             taps: dict | None = None) -> Generator:
    """Write one receiver's messages on the wire (blocking), express first: take the next from the
    queues the mail box fills while this courier is busy (they share the sender's transputer), or,
    with both empty, mark itself idle and wait for the mail box to hand one over on `give`.
    With a tap on the pair (`MessageBus.tap`, fault injection) the message may be lost or held."""
    while True:
        if express_out:
            msg = express_out.popleft()
        elif ordinary_out:
            msg = ordinary_out.popleft()
        else:
            idle[0] = True
            msg = yield give.read()
        if taps:
            due = _tapped(taps, msg)
            if due is None:
                continue
            if due > msg.sent_at:
                yield after(due)
        yield wire.write(msg)


def _sink(wire: Any) -> Generator:
    """Read and forget every message on `wire`: the far end of a dead link."""
    while True:
        yield wire.read()


def _tapped(taps: dict, msg: Message) -> float | None:
    """The tap's verdict on `msg`: None (lost) or the time it may go on the wire (its send time
    when the pair has no tap)."""
    tap = taps.get((msg.sender, msg.receiver))
    return msg.sent_at if tap is None else tap(msg)
