"""Transputers: the CPU cost table and the processor state the kernel schedules on.

A processor is one CPU shared by the processes placed on it: a single server with two priority levels
(high = 0 over low = 1, as on the T800). The kernel (kernel.py) drives it; this module holds the data
and the arithmetic.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

HIGH = 0
LOW = 1

# Inmos T800-20 figures, rounded: ~10 MIPS sustained, ~1.5 MFLOPS (REAL64), and a process switch of
# about 1 µs (the T800 data sheet gives sub-microsecond switch and ~1 µs high-priority interrupt latency).
T800_INSTRUCTIONS_PER_S = 10e6
T800_FLOPS_PER_S = 1.5e6
T800_SWITCH_S = 1e-6


@dataclass(frozen=True)
class CostTable:
    """How much virtual CPU time work costs on one processor.

    `compute(instructions=i, flops=f, seconds=s)` costs s + i/instructions_per_s + f/flops_per_s;
    every resumption of a blocked process costs `switch_s` (the process switch).
    """

    instructions_per_s: float = T800_INSTRUCTIONS_PER_S
    flops_per_s: float = T800_FLOPS_PER_S
    switch_s: float = T800_SWITCH_S

    def __post_init__(self) -> None:
        if not (self.instructions_per_s > 0 and self.flops_per_s > 0 and self.switch_s >= 0):
            raise ValueError(f"bad cost table {self}: rates must be > 0 and switch_s >= 0")

    def seconds(self, instructions: float = 0.0, flops: float = 0.0) -> float:
        """CPU seconds for `instructions` integer instructions plus `flops` floating-point operations."""
        return instructions / self.instructions_per_s + flops / self.flops_per_s


class Processor:
    """One transputer's CPU as the kernel sees it.

    `running` is the process that holds the CPU (from the moment it is granted until it blocks or
    ends); `queues[HIGH]` / `queues[LOW]` hold (process, resume value) pairs waiting for it.
    `busy_s` is the CPU time spent on process switches and compute bursts.
    """

    __slots__ = ("name", "cost", "max_links", "running", "queues", "busy_s", "compute_end", "switches")

    def __init__(self, name: str, cost: CostTable | None = None, max_links: int = 4):
        self.name = name
        self.cost = cost or CostTable()
        self.max_links = max_links
        self.running = None
        self.queues: tuple[deque, deque] = (deque(), deque())
        self.busy_s = 0.0
        self.compute_end = float("-inf")   # > now exactly while a preemptible compute burst runs
        self.switches = 0

    def utilisation(self, elapsed_s: float) -> float:
        """Busy time / elapsed virtual time (0 when no time has elapsed)."""
        return self.busy_s / elapsed_s if elapsed_s > 0 else 0.0

    def __repr__(self) -> str:
        return f"Processor({self.name!r})"
