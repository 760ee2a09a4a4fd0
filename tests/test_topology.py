"""Network descriptions: routes, and a clear TopologyError for each kind of bad description."""

import pytest

from aop.runtime import Kernel, NoRouteError, Network, TopologyError
from aop.runtime.abcm import INFORM, MessageBus


def procs(*names, **extra):
    return {n: dict(extra) for n in names}


def test_shortest_route_with_deterministic_tiebreak():
    net = Network.from_dict({"processors": procs("a", "b", "c", "d"),
                             "links": [["a", "c"], ["c", "d"], ["a", "b"], ["b", "d"]],
                             "placement": {"pilot": "a", "mapper": "d"}})
    assert net.route("pilot", "mapper") == ["a", "b", "d"]    # a-b-d beats a-c-d by name
    assert net.route("d", "a") == ["d", "b", "a"]
    assert net.route("a", "a") == ["a"]


def test_fifth_link_is_rejected_naming_the_processor():
    with pytest.raises(TopologyError, match=r"link number 5 of processor 'hub'") as info:
        Network.from_dict({"processors": procs("hub", "p1", "p2", "p3", "p4", "p5"),
                           "links": [["hub", f"p{i}"] for i in range(1, 6)]})
    assert info.value.item == ["hub", "p5"]


def test_max_links_is_configurable():
    net = Network.from_dict({"processors": {"hub": {"max_links": 5}, **procs("p1", "p2", "p3", "p4", "p5")},
                             "links": [["hub", f"p{i}"] for i in range(1, 6)]})
    assert len(net.neighbours("hub")) == 5


@pytest.mark.parametrize("data, pattern", [
    ({"processors": procs("a"), "links": [["a", "zz"]]}, r"link \['a', 'zz'\]: unknown processor 'zz'"),
    ({"processors": procs("a"), "placement": {"pilot": "t9"}}, r"placement of 'pilot': unknown processor 't9'"),
    ({"processors": procs("a", "b"), "links": [["a", "b"], ["b", "a"]]}, r"duplicate link between 'a' and 'b'"),
    ({"processors": procs("a"), "links": [["a", "a"]]}, r"joins processor 'a' to itself"),
    ({"processors": {"a": {"mips": 3}}}, r"processor 'a': unknown field 'mips'"),
    ({"processors": procs("a"), "linx": []}, r"unknown field 'linx'"),
    ({"processors": procs("a", "b"), "links": [["a"]]}, r"expected two processor names"),
])
def test_each_bad_description_gets_a_named_error(data, pattern):
    with pytest.raises(TopologyError, match=pattern):
        Network.from_dict(data)


def test_validate_reports_agents_without_a_route():
    net = Network.from_dict({"processors": procs("a", "b", "c"), "links": [["a", "b"]],
                             "placement": {"pilot": "a", "mapper": "b", "sonar": "c"}})
    net.validate([("pilot", "mapper")])
    with pytest.raises(NoRouteError, match=r"no route between 'pilot' \(on 'a'\) and 'sonar' \(on 'c'\)") as info:
        net.validate([("pilot", "mapper"), ("pilot", "sonar")])
    assert (info.value.source, info.value.destination) == ("pilot", "sonar")


def test_requesting_a_channel_without_a_route_raises():
    net = Network.from_dict({"processors": procs("a", "b")})
    with pytest.raises(NoRouteError):
        Kernel(net).channel("x", src="a", dst="b")


def test_sending_between_unconnected_agents_raises_no_route():
    net = Network.from_dict({"processors": procs("a", "b"), "placement": {"pilot": "a", "mapper": "b"}})
    k = Kernel(net)
    bus = MessageBus(k)
    pilot = bus.agent("pilot")
    bus.agent("mapper")

    def control(port):
        yield from port.send("mapper", INFORM, 1)

    k.spawn(control(pilot), "pilot", processor="pilot")
    with pytest.raises(Exception) as info:
        k.run()
    assert isinstance(info.value.__cause__, NoRouteError)


def test_unknown_processor_in_spawn_is_a_topology_error():
    k = Kernel(Network.from_dict({"processors": procs("a")}))

    def p():
        yield

    with pytest.raises(TopologyError, match="'zz' is neither a placed agent nor a processor"):
        k.spawn(p(), "p", processor="zz")
