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
second queue served first), and cross to the receiver one at a time per pair: a message leaves when
the pair's previous one has landed, books each link of the route in turn (store and forward, the
transfer time of links.py) and lands straight in the receiver's inbox when the last hop ends — at
once, with no link cost, when the two agents share a processor. No process carries it: the kernel
calls the next hop at the time the link frees (`Kernel.call_at`). So order is preserved between each
pair of agents, and a slow link to one agent does not hold up messages to another.

A reply (a message whose `reply_to` names a now/future message) is kept for the waiting handle, not
put in the inbox; a reply that arrives after a now-type ask timed out goes to the inbox as an
ordinary message. All agents must be added (`MessageBus.agent`) and connected before the kernel
first runs.

Connections: `MessageBus(kernel)` (`connect="all"`) connects every pair of agents as they are added
(a route and a queue per ordered pair). `MessageBus(kernel, connect="explicit")`
connects only the pairs named with `bus.connect(a, b)` (both ways); a send to an agent the sender is
not connected to raises RuntimeModelError. Order is preserved per connected pair either way.

Arrivals: `port.pending` is the number of messages in the inbox not yet taken (what `take_all`
would return), `port.arrivals` the number ever put there, and `port.on_arrival`, when set, is called
with each message as it lands in the inbox (when its last hop ends, in zero virtual time) — so a
control module can skip asking its mail box when nothing has come, or sleep until something does.

Lazy start: a mail box process (which answers its own control module: take, poll, await) starts
with the first request from its port. Messages land in the inbox without it, so an agent that never
asks costs no mail box process; a started one behaves as if it had been waiting since t = 0, except
that its first CPU switch is paid when it starts, not at t = 0.
"""

from __future__ import annotations

import enum
from collections import deque
from dataclasses import dataclass, replace
from typing import Any, Callable, Generator

from .channels import Input, Timeout, alt, halt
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
        self._ctl = self._resp = self._bell = None    # made with the mail box process (_start)
        self._express_in: list[Message] = []     # the inbox (lists: a deque per agent is 600 bytes)
        self._ordinary_in: list[Message] = []
        self._replies: dict[str, Message] = {}             # replies held for a now/future handle
        self._waiting: tuple[str, float | None, bool] | None = None   # (id, deadline, drop on timeout)
        self.dead = False          # its processor was killed: what lands here is lost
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
            kernel, name = self.kernel, self.name
            self._ctl = kernel.channel(f"{name}.ctl")
            self._resp = kernel.channel(f"{name}.resp")
            self._bell = kernel.channel(f"{name}.bell")   # rung when the awaited reply lands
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

    def _post(self, msg: Message) -> None:
        self.bus.messages_sent += 1
        if self.kernel.trace is not None:
            self.kernel.trace.emit("send", msg=msg)
        if msg.mode is not Mode.PAST:
            self._expected.add(msg.msg_id)
        if msg.receiver == self.name:
            self._deliver(msg)
            return
        # To another agent: on its way now if the pair's previous message has landed, else into the
        # pair's queue (express first), which the landing of that one empties.
        pair = self.bus._outgoing[self.name][msg.receiver]
        if pair.busy:
            (pair.express if msg.express else pair.ordinary).append(msg)
        else:
            pair.busy = True
            self.bus._launch(pair, msg)

    def _deliver(self, msg: Message) -> None:
        """A message lands in this mail box: held for the handle waiting for it (a reply), else put
        in the inbox (express or ordinary queue) unless the inbox is full."""
        if self.dead:
            return
        trace = self.kernel.trace
        if trace is not None:
            trace.emit("receive", msg=msg)
        reply_to = msg.reply_to
        if reply_to is not None and reply_to in self._expected:
            self._expected.discard(reply_to)
            self._replies[reply_to] = msg
            waiting = self._waiting
            if waiting is not None and waiting[0] == reply_to:
                self.kernel.post(self._bell, None)    # the mail box answers the waiting handle
        elif self.capacity is not None and self.pending >= self.capacity:
            # full: drop the newest, so the agent still reads what came first, in order
            self.overflowed += 1
            if trace is not None:
                trace.emit("mailbox_overflow", agent=self.name, msg=msg.msg_id, sender=msg.sender,
                           capacity=self.capacity, dropped=self.overflowed)
        else:
            (self._express_in if msg.express else self._ordinary_in).append(msg)
            self.pending += 1
            self.arrivals += 1
            if self.on_arrival is not None:
                self.on_arrival(msg)

    def send(self, receiver: str, performative: Performative, content: Any, *,
             express: bool = False) -> Generator[Any, Any, Message]:
        """Past type: hand the message to the mail box and go on. Returns the sent Message."""
        msg = self._message(receiver, performative, content, Mode.PAST, express, None)
        self._post(msg)
        return msg
        yield   # a generator, like every port method: `yield from port.send(...)`

    def ask(self, receiver: str, performative: Performative, content: Any, timeout: float, *,
            express: bool = False) -> Generator[Any, Any, Message | _Timeout]:
        """Now type: send, then wait for the reply at most `timeout` s; the reply or TIMEOUT.
        A reply arriving after the timeout lands in the inbox as an ordinary message."""
        msg = self._message(receiver, performative, content, Mode.NOW, express, None)
        waits = self.bus.now_waits            # mutual waits are reported (aop.runtime.deadlock)
        waits.begin(self.name, receiver, msg.msg_id, self)
        try:
            self._post(msg)
            self._start()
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
        self._post(msg)
        return Future(self, msg)
        yield

    def reply(self, to: Message, performative: Performative, content: Any, *,
              express: bool = False) -> Generator[Any, Any, Message]:
        """Send `content` back to `to.sender` as the answer to `to` (past type)."""
        msg = self._message(to.sender, performative, content, Mode.PAST, express, to.msg_id)
        self.bus.now_waits.answered(to.msg_id)
        self._post(msg)
        return msg
        yield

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
        """Connect agent `a` to agent `b` (and `b` to `a` unless `both=False`): the route to the
        receiver's mail box and the pair's queue, once per ordered pair (connecting again is a
        no-op). A pair with no route over the links is not connected; sending between them raises
        NoRouteError. Connect before the kernel first runs."""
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
        pair's queue as it leaves: None loses it, a time holds it until then (a delay, the pair's
        later messages wait behind it); order per pair is kept."""
        self._taps[(sender, receiver)] = verdict

    def lose_messages_to(self, name: str) -> None:
        """Agent `name` is dead (its processor killed): from now on every message to it is lost on
        arrival, its mail box never restarts, and what it had queued but not yet sent is lost with
        its transputer (a message already on a link still lands)."""
        port = self.ports[name]
        port.started = True
        port.dead = True
        for pair in self._outgoing[name].values():
            pair.express.clear()
            pair.ordinary.clear()

    def _connect(self, sender: str, receiver: str) -> None:
        """The route sender → receiver and the pair's queue. Pairs with no route get none; sending
        between them raises NoRouteError."""
        src, dst = self.ports[sender].processor, self.ports[receiver].processor
        try:
            wire = self.kernel.channel(f"{sender}->{receiver}", src=src, dst=dst)
        except RuntimeModelError:
            return
        self._outgoing[sender][receiver] = _Pair(wire.name, getattr(wire, "route", ()), self.ports[receiver])

    # ----- a message in transit: no process, the kernel calls each step at its time -------------------

    def _launch(self, pair: "_Pair", msg: Message) -> None:
        """Send `msg`, the pair's next message (the pair is busy): through the tap if any, then over
        each hop of the route, or into the receiver's inbox at once when there are none."""
        if self._taps:
            due = _tapped(self._taps, msg)
            if due is None:                        # lost: the next one goes
                self._next(pair)
                return
            if due > self.kernel.now:              # held until then; the pair waits behind it
                self.kernel.call_at(due, self._depart, (pair, msg))
                return
        self._depart((pair, msg))

    def _depart(self, item: tuple) -> None:
        pair, msg = item
        if self.ports[msg.sender].dead:            # held by a tap on a transputer killed since
            self._next(pair)
            return
        if pair.route:
            self._hop([pair, msg, msg.payload_bytes, 0])
        else:
            pair.receiver._deliver(msg)
            self._next(pair)

    def _hop(self, transit: list) -> None:
        """Book the next link of the route (store and forward), or land the message after the last."""
        pair, msg, nbytes, k = transit
        route = pair.route
        if k == len(route):
            pair.receiver._deliver(msg)
            self._next(pair)
            return
        kernel = self.kernel
        link = route[k]
        start, end = link.book(kernel.now, nbytes)
        ktrace = kernel._ktrace
        if ktrace is not None:
            ktrace.record(kernel.now, "link", {"chan": pair.name, "from": link.source, "to": link.target,
                                              "bytes": nbytes, "start": start, "end": end})
        transit[3] = k + 1
        kernel.call_at(end, self._hop, transit)

    def _next(self, pair: "_Pair") -> None:
        """The pair's message has landed (or was lost): send its next, express first; idle if none."""
        if pair.express:
            self._launch(pair, pair.express.popleft())
        elif pair.ordinary:
            self._launch(pair, pair.ordinary.popleft())
        else:
            pair.busy = False

    def _mailbox(self, port: AgentPort) -> Generator:
        """The mail box of Fig. 2, answering its control module: hand over the inbox, say whether a
        future's reply is in, wait for a reply until its deadline. Messages land without it."""
        ctl, resp = port._ctl, port._resp
        expected, replies = port._expected, port._replies
        express_in, ordinary_in = port._express_in, port._ordinary_in
        timeout_guard = Timeout(0.0, when=False)
        command = alt(Input(ctl), Input(port._bell), timeout_guard)
        while True:
            waiting = port._waiting
            if waiting is not None and waiting[1] is not None:
                timeout_guard.time = waiting[1]
                timeout_guard.when = True
            else:
                timeout_guard.time = 0.0
                timeout_guard.when = False
            i, request = yield command
            if i == 0:
                kind = request[0]
                if kind == "take":
                    batch = express_in + ordinary_in      # a new list
                    express_in.clear()
                    ordinary_in.clear()
                    port.pending = 0
                    yield resp.write(batch)
                elif kind == "poll":
                    yield resp.write(replies.pop(request[1], None))
                else:   # ("await", id, deadline, drop_on_timeout)
                    port._waiting = (request[1], request[2], request[3])
            # i == 1: the bell, the awaited reply has landed; i == 2: its deadline
            waiting = port._waiting
            if waiting is not None:
                msg_id, deadline, drop = waiting
                if msg_id in replies:
                    port._waiting = None
                    yield resp.write(replies.pop(msg_id))
                elif deadline is not None and port.kernel.now >= deadline:
                    port._waiting = None
                    if drop:
                        expected.discard(msg_id)
                    yield resp.write(TIMEOUT)


class _Pair:
    """One connected ordered pair: the route's link directions (empty on one processor), the
    receiving port, and the messages waiting for the one in transit to land."""

    __slots__ = ("name", "route", "receiver", "busy", "express", "ordinary")

    def __init__(self, name: str, route: tuple, receiver: AgentPort):
        self.name = name
        self.route = route
        self.receiver = receiver
        self.busy = False                  # a message of this pair is in transit (or held by a tap)
        self.express: deque[Message] = deque()
        self.ordinary: deque[Message] = deque()


def _tapped(taps: dict, msg: Message) -> float | None:
    """The tap's verdict on `msg`: None (lost) or the time it may leave (its send time when the pair
    has no tap)."""
    tap = taps.get((msg.sender, msg.receiver))
    return msg.sent_at if tap is None else tap(msg)
