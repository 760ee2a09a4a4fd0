"""A canonical encoding of a system's whole state, so that a state reached again can be pruned.

Pruning is sound only when two equal encodings mean two states with the same futures. The
encoding therefore walks everything a future step can read: the kernel (clock, pending events
without their sequence numbers but in their firing order, ready queue, CPU queues, links, every
live process with its generator's frames — code, instruction offset and locals, down the
`yield from` chain), every agent (interpreter, mental state, mail box queues, its random
generator's state) and the property monitor's pending obligations. Objects are encoded by value,
shared objects once (later references name the first). What is known not to affect the future is
left out: the trace recorder (output only), the kernel's sequence counter (only the order it gives
is kept), and static program objects (the AST and compiled agent, named by their span or agent).
An object the encoder does not know how to encode makes the state `None`: not hashable, never
pruned — refusing is the sound default.
"""

from __future__ import annotations

import hashlib
import itertools
import types
from collections import deque
from typing import Any

import numpy as np

_SIMPLE = (type(None), bool, int, float, str, bytes, complex)


class Unencodable(Exception):
    pass


def _skip(obj: Any) -> str | None:
    """A short stand-in for objects that cannot change during a run, or None."""
    from aop.runtime.interpreter import CompiledAgent
    from aop.runtime.trace import Trace
    from aop.runtime.topology import Network
    from aop.runtime.processors import CostTable

    from .control import Controller, _Port

    if isinstance(obj, Trace):
        return "trace"
    if isinstance(obj, (Controller, _Port)):     # the explorer's, not the system's: same in every run
        return "controller"
    if isinstance(obj, np.random.SeedSequence):
        return f"seedseq:{obj.entropy}:{obj.spawn_key}:{obj.n_children_spawned}"
    if isinstance(obj, CompiledAgent):
        return f"compiled:{obj.name}"
    from pathlib import PurePath
    from aop.scenario.system_schema import SystemScenario

    if isinstance(obj, PurePath):
        return f"path:{obj}"
    if isinstance(obj, (Network, CostTable, SystemScenario)):
        return type(obj).__name__
    module = type(obj).__module__
    if module == "aop.lang.ast":
        span = getattr(obj, "span", None)
        return f"ast:{type(obj).__name__}:{span}" if span is not None else None
    if isinstance(obj, (types.ModuleType, type, itertools.count)):
        return f"static:{getattr(obj, '__name__', type(obj).__name__)}"
    return None


class Encoder:
    def __init__(self) -> None:
        self.memo: dict[int, int] = {}
        self.keep: list = []      # keep encoded objects alive so ids are not reused mid-walk
        self.out: list[str] = []

    def encode(self, obj: Any) -> None:
        out = self.out
        t = type(obj)
        if t in _SIMPLE:
            out.append(repr(obj))
            return
        if t is tuple and len(obj) < 8 and all(type(x) in _SIMPLE for x in obj):
            out.append(repr(obj))
            return
        key = id(obj)
        if key in self.memo:
            out.append(f"@{self.memo[key]}")
            return
        self.memo[key] = len(self.memo)
        self.keep.append(obj)
        skip = _skip(obj)
        if skip is not None:
            out.append(skip)
            return
        if t in (list, tuple, deque):
            out.append("[")
            for x in obj:
                self.encode(x)
                out.append(",")
            out.append("]")
        elif t is dict or isinstance(obj, (dict, types.MappingProxyType)):
            out.append("{")
            for k, v in obj.items():
                self.encode(k)
                out.append(":")
                self.encode(v)
                out.append(",")
            out.append("}")
        elif t in (set, frozenset):
            parts = []
            for x in obj:
                sub = Encoder()
                sub.memo, sub.keep = self.memo, self.keep
                sub.encode(x)
                parts.append("".join(sub.out))
            out.append("{" + ",".join(sorted(parts)) + "}")
        elif t is types.GeneratorType:
            self._generator(obj)
        elif t is types.FunctionType:
            out.append(f"fn:{obj.__module__}.{obj.__qualname__}(")
            for cell in obj.__closure__ or ():
                try:
                    self.encode(cell.cell_contents)
                except ValueError:
                    out.append("<empty>")
                out.append(",")
            out.append(")")
        elif t is types.MethodType:
            out.append(f"method:{obj.__func__.__qualname__}(")
            self.encode(obj.__self__)
            out.append(")")
        elif t is types.BuiltinFunctionType or t is types.BuiltinMethodType:
            owner = getattr(obj, "__self__", None)
            out.append(f"builtin:{obj.__qualname__}(")
            if owner is not None and not isinstance(owner, types.ModuleType):
                self.encode(owner)
            out.append(")")
        elif isinstance(obj, np.random.Generator):
            out.append(repr(obj.bit_generator.state))
        elif isinstance(obj, np.ndarray):
            out.append(f"nd:{obj.dtype}:{obj.shape}:{hashlib.sha256(obj.tobytes()).hexdigest()}")
        elif isinstance(obj, np.generic):
            out.append(repr(obj.item()))
        elif isinstance(obj, BaseException):
            out.append(f"exc:{type(obj).__qualname__}:{obj.args!r}")
        else:
            fields = _fields(obj)
            if fields is None:
                raise Unencodable(type(obj).__qualname__)
            out.append(f"<{type(obj).__qualname__}")
            for name, value in fields:
                out.append(f" {name}=")
                self.encode(value)
            out.append(">")

    def _generator(self, gen: types.GeneratorType) -> None:
        frame = gen.gi_frame
        self.out.append(f"gen:{gen.gi_code.co_qualname}")
        if frame is None:
            self.out.append(":done")
            return
        self.out.append(f"@{frame.f_lasti}(")
        for name, value in frame.f_locals.items():
            self.out.append(f"{name}=")
            self.encode(value)
            self.out.append(",")
        self.out.append(")<")
        inner = gen.gi_yieldfrom
        if inner is not None:
            self.encode(inner)
        self.out.append(">")


def _fields(obj: Any) -> list[tuple[str, Any]] | None:
    names: list[str] = []
    for cls in type(obj).__mro__:
        names.extend(s for s in getattr(cls, "__slots__", ()) if s not in ("__dict__", "__weakref__"))
    out = []
    for name in names:
        if name in ("send", "throw"):      # a Process's bound gen.send/gen.throw: the generator is encoded
            continue
        try:
            out.append((name, getattr(obj, name)))
        except AttributeError:
            out.append((name, "<unset>"))
    if hasattr(obj, "__dict__"):
        out.extend(vars(obj).items())
    elif not names:
        return None
    return out


def kernel_part(kernel: Any) -> list:
    """The kernel's state, its pending events in firing order without their sequence numbers."""
    events = [(t, kind, target, value, token) for t, _, kind, target, value, token in sorted(
        kernel._heap, key=lambda e: (e[0], e[1]))]
    live = sorted(kernel._live, key=lambda p: p.order)
    return [kernel.now, events, list(kernel._ready), live, kernel.processors, kernel.links,
            kernel._spawned, kernel._channels]


def state_digest(kernel: Any, system: Any, extra: Any = None) -> str | None:
    """The SHA-256 of the encoded state, or None when some part cannot be encoded."""
    enc = Encoder()
    # the kernel's own attributes hold the trace and counters: encode the parts that matter
    enc.memo[id(kernel)] = -1
    try:
        enc.encode(kernel_part(kernel))
        enc.encode([system.agents, system.bus, getattr(system, "externals", None)])
        enc.encode(extra)
    except Unencodable:
        return None
    except RecursionError:
        return None
    return hashlib.sha256("".join(enc.out).encode("utf-8", "surrogatepass")).hexdigest()


__all__ = ["Encoder", "Unencodable", "state_digest"]
