"""Every shipped network rebuilds from its plain-XML sources to an equivalent network."""

import pytest

from platoon.backends.sumo import networks
from platoon.errors import NetworkError


@pytest.mark.parametrize("name", ["highway", "ring", "onramp"])
def test_network_rebuilds_equivalently(tmp_path, name):
    assert name in networks.available()
    net = networks.network(name)
    rebuilt = networks.rebuild(name, tmp_path / f"{name}.net.xml")
    assert networks.topology_signature(rebuilt) == networks.topology_signature(net.net_file)
    assert net.routes["main"], "every network has a main route"


def test_highway_is_long_enough_for_ten_minutes_at_30_mps():
    sig = networks.topology_signature(networks.network("highway").net_file)
    length = sum(float(v[0]) for k, v in sig["lanes"].items() if k.endswith("_0"))
    assert length >= 600 * 30


def test_unknown_network_names_are_refused():
    with pytest.raises(NetworkError, match=r"unknown network '\.\./etc'"):
        networks.network("../etc")
