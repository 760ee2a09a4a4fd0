"""Links between transputers and the size estimate of what travels over them.

A link joins two transputers and is two one-way channels; each direction (`LinkDirection`) is a FIFO
server: a message occupies it for `payload_bytes * 8 / bandwidth_bps + latency_s` seconds, and a
message that finds it busy waits. Routed messages are stored and forwarded: hop k+1 starts only when
hop k has delivered the whole message.
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np

DEFAULT_BANDWIDTH_BPS = 20e6     # T800 link speed, 20 Mbit/s
DEFAULT_LATENCY_S = 2e-6         # per-message start-up: link DMA set-up plus the process switch at each end

# Size estimate, in bytes, of values on the wire. T800 words are 32 bit; REAL64 is 8 bytes.
WORD_BYTES = 4
FLOAT_BYTES = 8
LENGTH_PREFIX_BYTES = 4          # occam counted arrays ("len::data") carry their length


def payload_bytes(value: object) -> int:
    """Estimated wire size of `value` in bytes.

    An object with an int `payload_bytes` attribute (or method) says its own size. Otherwise: None 0,
    bool 1, int 4, float 8, complex 16, str/bytes its length + 4, numpy array nbytes + 4 per
    dimension, list/tuple/set the sum of the items + 4, dict the sum of keys and values + 4, enum 4,
    dataclass the sum of its fields. Anything else is counted as one word.
    """
    cls = value.__class__          # the exact built-ins first: no attribute lookup, no isinstance chain
    if cls is float:
        return FLOAT_BYTES
    if cls is str:
        return (len(value) if value.isascii() else len(value.encode("utf-8"))) + LENGTH_PREFIX_BYTES
    if cls is int:
        return WORD_BYTES
    if cls is bool:
        return 1
    if cls is tuple or cls is list:
        return LENGTH_PREFIX_BYTES + sum(payload_bytes(v) for v in value)
    own = getattr(value, "payload_bytes", None)
    if own is not None:
        return int(own() if callable(own) else own)
    if value is None:
        return 0
    if isinstance(value, bool):
        return 1
    if isinstance(value, (int, np.integer)):
        return WORD_BYTES
    if isinstance(value, (float, np.floating)):
        return FLOAT_BYTES
    if isinstance(value, complex):
        return 2 * FLOAT_BYTES
    if isinstance(value, str):
        return len(value.encode("utf-8")) + LENGTH_PREFIX_BYTES
    if isinstance(value, (bytes, bytearray)):
        return len(value) + LENGTH_PREFIX_BYTES
    if isinstance(value, np.ndarray):
        return int(value.nbytes) + LENGTH_PREFIX_BYTES * max(value.ndim, 1)
    if isinstance(value, (list, tuple, set, frozenset)):
        return LENGTH_PREFIX_BYTES + sum(payload_bytes(v) for v in value)
    if isinstance(value, dict):
        return LENGTH_PREFIX_BYTES + sum(payload_bytes(k) + payload_bytes(v) for k, v in value.items())
    if isinstance(value, enum.Enum):
        return WORD_BYTES
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return sum(payload_bytes(getattr(value, f.name)) for f in dataclasses.fields(value))
    return WORD_BYTES


class LinkDirection:
    """One direction of a link, `source` → `target`: a FIFO server with utilisation counters."""

    __slots__ = ("source", "target", "bandwidth_bps", "latency_s", "free_at", "busy_s", "messages",
                 "bytes_sent")

    def __init__(self, source: str, target: str, bandwidth_bps: float = DEFAULT_BANDWIDTH_BPS,
                 latency_s: float = DEFAULT_LATENCY_S):
        self.source = source
        self.target = target
        self.bandwidth_bps = bandwidth_bps
        self.latency_s = latency_s
        self.free_at = 0.0
        self.busy_s = 0.0
        self.messages = 0
        self.bytes_sent = 0

    def transfer_s(self, nbytes: int) -> float:
        """Time a message of `nbytes` occupies this direction: nbytes*8/bandwidth + latency."""
        return nbytes * 8.0 / self.bandwidth_bps + self.latency_s

    def book(self, now: float, nbytes: int) -> tuple[float, float]:
        """Reserve the direction for a message offered at `now`; returns its (start, end) times."""
        start = now if now > self.free_at else self.free_at
        duration = nbytes * 8.0 / self.bandwidth_bps + self.latency_s
        end = start + duration
        self.free_at = end
        self.busy_s += duration
        self.messages += 1
        self.bytes_sent += nbytes
        return start, end

    def utilisation(self, elapsed_s: float) -> float:
        """Busy time / elapsed virtual time (0 when no time has elapsed)."""
        return self.busy_s / elapsed_s if elapsed_s > 0 else 0.0

    def __repr__(self) -> str:
        return f"LinkDirection({self.source!r} -> {self.target!r})"
