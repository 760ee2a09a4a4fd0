"""aop.runtime: the simulated transputer network (kernel), ABCM/1 messaging and tracing.

See docs/runtime.md for the model and a worked example. The names most code needs:

    from aop.runtime import Kernel, Network, alt, pri_alt, Input, Timeout, Skip, after, delay, \\
        compute, par, join, halt, HIGH, LOW, Trace
"""

from .channels import (Channel, Input, RoutedChannel, Skip, Timeout, after, alt, compute, compute_then_after,
                       delay, halt, join, par, pri_alt)
from .errors import (ChannelMisuse, ChannelPoisoned, DeadlockError, NoRouteError, ProcessFailed,
                     RuntimeModelError, TopologyError)
from .kernel import BlockedProcess, Deadlock, Kernel, Process, RunResult, StopReason
from .links import DEFAULT_BANDWIDTH_BPS, DEFAULT_LATENCY_S, LinkDirection, payload_bytes
from .processors import HIGH, LOW, CostTable, Processor
from .topology import LinkSpec, Network, ProcessorSpec
from .trace import Trace, to_jsonable

__all__ = [
    "Channel", "RoutedChannel", "Input", "Timeout", "Skip", "alt", "pri_alt", "after", "delay",
    "compute", "compute_then_after", "par", "join", "halt",
    "ChannelMisuse", "ChannelPoisoned", "DeadlockError", "NoRouteError", "ProcessFailed",
    "RuntimeModelError", "TopologyError",
    "Kernel", "Process", "RunResult", "StopReason", "Deadlock", "BlockedProcess",
    "LinkDirection", "payload_bytes", "DEFAULT_BANDWIDTH_BPS", "DEFAULT_LATENCY_S",
    "HIGH", "LOW", "CostTable", "Processor",
    "Network", "ProcessorSpec", "LinkSpec",
    "Trace", "to_jsonable",
]
