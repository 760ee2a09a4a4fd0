"""The transputer network as plain data: processors, links and the placement of agents.

`Network.from_dict` reads the dict a scenario TOML gives, for example::

    {"defaults": {"max_links": 4, "bandwidth_bps": 20e6, "latency_s": 2e-6},
     "processors": {"t0": {}, "t1": {"instructions_per_s": 5e6}, "t2": {}},
     "links": [["t0", "t1"], {"between": ["t1", "t2"], "bandwidth_bps": 10e6}],
     "placement": {"pilot": "t0", "mapper": "t2"}}

and rejects, with a `TopologyError` naming the item: an unknown field, an unknown processor in a link
or placement, a self link, a duplicate link, a link beyond a processor's `max_links` (4 by default,
as the T800 has four links). Routes are shortest paths in hops; ties are broken by comparing the
node-name sequences, so the route never depends on dict order. `validate(pairs)` raises
`NoRouteError` for the first pair (of agents or processors) with no route.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

from .errors import NoRouteError, TopologyError
from .links import DEFAULT_BANDWIDTH_BPS, DEFAULT_LATENCY_S
from .processors import CostTable

_COST_FIELDS = ("instructions_per_s", "flops_per_s", "switch_s")
_PROCESSOR_FIELDS = _COST_FIELDS + ("max_links",)
_LINK_FIELDS = ("bandwidth_bps", "latency_s")
_DEFAULT_FIELDS = _PROCESSOR_FIELDS + _LINK_FIELDS
_TOP_FIELDS = ("defaults", "processors", "links", "placement")


@dataclass(frozen=True)
class ProcessorSpec:
    """A processor of the description: its name, cost table and link limit."""

    name: str
    cost: CostTable = CostTable()
    max_links: int = 4


@dataclass(frozen=True)
class LinkSpec:
    """An undirected link between processors `a` and `b` (stored with a < b)."""

    a: str
    b: str
    bandwidth_bps: float = DEFAULT_BANDWIDTH_BPS
    latency_s: float = DEFAULT_LATENCY_S


@dataclass
class Network:
    """Processors, links and placement, checked; answers routes between processors and agents."""

    processors: dict[str, ProcessorSpec] = field(default_factory=dict)
    links: list[LinkSpec] = field(default_factory=list)
    placement: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._neighbours: dict[str, list[str]] = {name: [] for name in self.processors}
        self._link_by_pair: dict[tuple[str, str], LinkSpec] = {}
        self._route_cache: dict[tuple[str, str], list[str]] = {}
        links, self.links = self.links, []
        for link in links:
            self.add_link(link)
        for agent, node in self.placement.items():
            if node not in self.processors:
                raise TopologyError(f"placement of {agent!r}: unknown processor {node!r} "
                                    f"(known: {', '.join(sorted(self.processors)) or 'none'})",
                                    item=agent)

    # ----- building -------------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Network":
        """Build and check a network from its plain-data description (see the module docstring)."""
        _check_fields("network description", data, _TOP_FIELDS)
        defaults = dict(data.get("defaults", {}))
        _check_fields("defaults", defaults, _DEFAULT_FIELDS)
        processors: dict[str, ProcessorSpec] = {}
        for name, spec in dict(data.get("processors", {})).items():
            spec = dict(spec or {})
            _check_fields(f"processor {name!r}", spec, _PROCESSOR_FIELDS)
            merged = {k: defaults[k] for k in _PROCESSOR_FIELDS if k in defaults} | spec
            try:
                cost = CostTable(**{k: float(merged[k]) for k in _COST_FIELDS if k in merged})
            except ValueError as exc:
                raise TopologyError(f"processor {name!r}: {exc}", item=name) from None
            processors[str(name)] = ProcessorSpec(str(name), cost, int(merged.get("max_links", 4)))
        link_defaults = {k: float(defaults[k]) for k in _LINK_FIELDS if k in defaults}
        links = [_parse_link(entry, link_defaults) for entry in data.get("links", [])]
        placement = {str(a): str(p) for a, p in dict(data.get("placement", {})).items()}
        return cls(processors, links, placement)

    def add_link(self, link: LinkSpec) -> None:
        """Add one link, checking both ends exist, it is not a self or duplicate link, and the limits."""
        a, b = link.a, link.b
        for end in (a, b):
            if end not in self.processors:
                raise TopologyError(f"link [{a!r}, {b!r}]: unknown processor {end!r} "
                                    f"(known: {', '.join(sorted(self.processors)) or 'none'})",
                                    item=[a, b])
        if a == b:
            raise TopologyError(f"link [{a!r}, {b!r}] joins processor {a!r} to itself", item=[a, b])
        key = (min(a, b), max(a, b))
        if key in self._link_by_pair:
            raise TopologyError(f"duplicate link between {key[0]!r} and {key[1]!r}", item=[a, b])
        for end in (a, b):
            limit = self.processors[end].max_links
            if len(self._neighbours[end]) >= limit:
                raise TopologyError(
                    f"link [{a!r}, {b!r}] would be link number {limit + 1} of processor {end!r}, "
                    f"which has at most {limit} (already linked to "
                    f"{', '.join(repr(n) for n in self._neighbours[end])}); "
                    f"raise processors.{end}.max_links to allow more", item=[a, b])
        stored = LinkSpec(key[0], key[1], link.bandwidth_bps, link.latency_s)
        self.links.append(stored)
        self._link_by_pair[key] = stored
        self._neighbours[a].append(b)
        self._neighbours[b].append(a)
        self._route_cache.clear()

    # ----- queries --------------------------------------------------------------------------------

    def link_between(self, a: str, b: str) -> LinkSpec:
        """The link joining neighbours `a` and `b` (KeyError if they are not neighbours)."""
        return self._link_by_pair[(min(a, b), max(a, b))]

    def neighbours(self, node: str) -> list[str]:
        """The processors linked to `node`, sorted by name."""
        return sorted(self._neighbours[node])

    def node_of(self, name: str) -> str:
        """The processor of an agent (by placement) or a processor name itself."""
        if name in self.placement:
            return self.placement[name]
        if name in self.processors:
            return name
        raise TopologyError(f"{name!r} is neither a placed agent nor a processor "
                            f"(agents: {', '.join(sorted(self.placement)) or 'none'})", item=name)

    def route(self, source: str, destination: str) -> list[str]:
        """Processors from `source` to `destination` inclusive, fewest hops (agents or processors).

        Ties between equally short paths go to the lexicographically smallest name sequence.
        Raises NoRouteError when no chain of links joins them.
        """
        src, dst = self.node_of(source), self.node_of(destination)
        key = (src, dst)
        cached = self._route_cache.get(key)
        if cached is not None:
            return list(cached)
        path = self._shortest_path(src, dst)
        if path is None:
            who = f"{source!r} (on {src!r}) and {destination!r} (on {dst!r})"
            raise NoRouteError(f"no route between {who}: no chain of links joins {src!r} to {dst!r}; "
                               f"add a link or place them on connected processors", source, destination)
        self._route_cache[key] = path
        return list(path)

    def _shortest_path(self, src: str, dst: str) -> list[str] | None:
        # BFS over neighbours in name order gives, for each node, the lexicographically smallest
        # shortest path from src: the first discovery comes through the smallest parent path.
        parent: dict[str, str | None] = {src: None}
        frontier = deque([src])
        while frontier:
            node = frontier.popleft()
            if node == dst:
                break
            for nxt in self.neighbours(node):
                if nxt not in parent:
                    parent[nxt] = node
                    frontier.append(nxt)
        if dst not in parent:
            return None
        path = [dst]
        while parent[path[-1]] is not None:
            path.append(parent[path[-1]])
        return path[::-1]

    def validate(self, required_pairs: Iterable[tuple[str, str]]) -> None:
        """Check every (a, b) pair — agents or processors — has a route; raise for the first that has not."""
        for a, b in required_pairs:
            self.route(a, b)


def _check_fields(what: str, data: Mapping[str, Any], allowed: tuple[str, ...]) -> None:
    for key in data:
        if key not in allowed:
            raise TopologyError(f"{what}: unknown field {key!r} (allowed: {', '.join(allowed)})", item=key)


def _parse_link(entry: Any, defaults: dict[str, float]) -> LinkSpec:
    if isinstance(entry, Mapping):
        _check_fields(f"link {dict(entry)!r}", entry, ("between",) + _LINK_FIELDS)
        ends = entry.get("between")
        extra = {k: float(entry[k]) for k in _LINK_FIELDS if k in entry}
    else:
        ends, extra = entry, {}
    if not isinstance(ends, (list, tuple)) or len(ends) != 2:
        raise TopologyError(f"link {entry!r}: expected two processor names", item=entry)
    params = defaults | extra
    if params.get("bandwidth_bps", 1.0) <= 0 or params.get("latency_s", 0.0) < 0:
        raise TopologyError(f"link {list(ends)!r}: bandwidth must be > 0 and latency >= 0", item=entry)
    return LinkSpec(str(ends[0]), str(ends[1]), **params)
