"""Named platoon topologies (Fig. 6.3 was lost; ERRATA says what each one is).

Vehicle 0 is the leader and vehicle k is follower k, behind follower k-1.
Each preset returns ``(sender, receiver)`` pairs with unit weight.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

Links = list[tuple[str, str]]


def predecessor_following(ids: Sequence[str]) -> Links:
    """PF, Topology 1: every follower hears the vehicle ahead of it."""
    return [(ids[k - 1], ids[k]) for k in range(1, len(ids))]


def two_predecessor_following(ids: Sequence[str]) -> Links:
    """TPF, Topology 2: every follower hears the two vehicles ahead (the leader counts)."""
    return predecessor_following(ids) + [(ids[k - 2], ids[k]) for k in range(2, len(ids))]


def bidirectional(ids: Sequence[str]) -> Links:
    """BD: the first follower hears the leader; consecutive followers hear each other."""
    back = [(ids[k + 1], ids[k]) for k in range(1, len(ids) - 1)]
    return predecessor_following(ids) + back


def predecessor_leader_following(ids: Sequence[str]) -> Links:
    """PLF: every follower hears its predecessor and the leader."""
    return predecessor_following(ids) + [(ids[0], ids[k]) for k in range(2, len(ids))]


TOPOLOGIES: dict[str, Callable[[Sequence[str]], Links]] = {}


def register_topology(name: str, builder: Callable[[Sequence[str]], Links]) -> None:
    """Add a named topology; a name can be registered once."""
    if name in TOPOLOGIES:
        raise ValueError(f"topology {name!r} is already registered")
    TOPOLOGIES[name] = builder


register_topology("pf", predecessor_following)
register_topology("tpf", two_predecessor_following)
register_topology("bd", bidirectional)
register_topology("plf", predecessor_leader_following)
