"""Tests of the solving-sequence algorithm (paper section 4.3) and the protocol dataclasses.

The expected arrays follow the algorithm by hand: take the first unhandled subdomain (in the
given order) that is supported or has received Dirichlet conditions from a handled
neighbour, give it Neumann conditions towards its unhandled neighbours and them Dirichlet
conditions, append it; the solve order is the array reversed.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from bemdem.coupling import (
    DIRICHLET,
    NEUMANN,
    Condition,
    Interface,
    Sequence,
    State,
    solving_sequence,
    solving_sequence_of,
)
from bemdem.errors import ModelError

D, N = DIRICHLET, NEUMANN


def chain():
    return [Interface("ab", "A", "B"), Interface("bc", "B", "C")]


def check_invariants(seq: Sequence, supported: dict[str, bool], interfaces) -> None:
    """Every subdomain once; one Dirichlet and one Neumann side per interface, the Dirichlet
    side solved first, so that each sweep uses fresh forces; the last solved is supported."""
    assert sorted(seq.order) == sorted(supported)
    assert seq.solve_order == seq.order[::-1]
    assert supported[seq.order[0]]
    position = {name: i for i, name in enumerate(seq.solve_order)}
    for itf in interfaces:
        kinds = sorted([seq.kinds[(itf.key, itf.a)], seq.kinds[(itf.key, itf.b)]])
        assert kinds == [D, N]
        assert position[seq.dirichlet_side(itf.key)] < position[seq.neumann_side(itf.key)]
    assert len(seq.kinds) == 2 * len(interfaces)


def test_chain_only_c_supported():
    supported = {"A": False, "B": False, "C": True}
    seq = solving_sequence(supported, chain())
    assert seq.order == ["C", "B", "A"]
    assert seq.solve_order == ["A", "B", "C"]
    assert seq.kinds == {("bc", "C"): N, ("bc", "B"): D, ("ab", "B"): N, ("ab", "A"): D}
    check_invariants(seq, supported, chain())


def test_chain_only_a_supported():
    supported = {"A": True, "B": False, "C": False}
    seq = solving_sequence(supported, chain())
    assert seq.order == ["A", "B", "C"]
    assert seq.solve_order == ["C", "B", "A"]
    assert seq.kinds == {("ab", "A"): N, ("ab", "B"): D, ("bc", "B"): N, ("bc", "C"): D}
    check_invariants(seq, supported, chain())


def test_chain_middle_supported():
    supported = {"A": False, "B": True, "C": False}
    seq = solving_sequence(supported, chain())
    assert seq.order == ["B", "A", "C"]
    assert seq.solve_order == ["C", "A", "B"]
    assert seq.kinds == {("ab", "B"): N, ("ab", "A"): D, ("bc", "B"): N, ("bc", "C"): D}
    check_invariants(seq, supported, chain())


def test_all_supported_follows_given_order():
    supported = {"C": True, "A": True, "B": True}
    seq = solving_sequence(supported, chain())
    # after C, both A (supported) and B (Dirichlet from C) qualify: A comes first
    assert seq.order == ["C", "A", "B"]
    assert seq.kinds == {("bc", "C"): N, ("bc", "B"): D, ("ab", "A"): N, ("ab", "B"): D}
    check_invariants(seq, supported, chain())


def star():
    return [Interface(f"o{i}", "O", f"L{i}") for i in (1, 2, 3)]


def test_star_centre_supported():
    supported = {"O": True, "L1": False, "L2": False, "L3": False}
    seq = solving_sequence(supported, star())
    assert seq.order == ["O", "L1", "L2", "L3"]
    for i in (1, 2, 3):
        assert seq.kinds[(f"o{i}", "O")] == N
        assert seq.kinds[(f"o{i}", f"L{i}")] == D
    check_invariants(seq, supported, star())


def test_star_one_leaf_supported():
    supported = {"O": False, "L1": False, "L2": True, "L3": False}
    seq = solving_sequence(supported, star())
    assert seq.order == ["L2", "O", "L1", "L3"]
    assert seq.solve_order == ["L3", "L1", "O", "L2"]
    assert seq.kinds[("o2", "L2")] == N and seq.kinds[("o2", "O")] == D
    assert seq.kinds[("o1", "O")] == N and seq.kinds[("o1", "L1")] == D
    assert seq.kinds[("o3", "O")] == N and seq.kinds[("o3", "L3")] == D
    check_invariants(seq, supported, star())


def triangle():
    return [Interface("ab", "A", "B"), Interface("bc", "B", "C"), Interface("ca", "C", "A")]


def test_triangle_first_supported():
    supported = {"A": True, "B": False, "C": False}
    seq = solving_sequence(supported, triangle())
    assert seq.order == ["A", "B", "C"]
    assert seq.kinds == {
        ("ab", "A"): N,
        ("ab", "B"): D,
        ("ca", "A"): N,
        ("ca", "C"): D,
        ("bc", "B"): N,
        ("bc", "C"): D,
    }
    check_invariants(seq, supported, triangle())


def test_triangle_last_supported():
    supported = {"A": False, "B": False, "C": True}
    seq = solving_sequence(supported, triangle())
    # C gives Dirichlet to A and B; A comes first in the given order among those.
    assert seq.order == ["C", "A", "B"]
    assert seq.kinds[("ab", "A")] == N and seq.kinds[("ab", "B")] == D
    check_invariants(seq, supported, triangle())


def test_two_interfaces_between_the_same_pair():
    interfaces = [Interface("top", "A", "B"), Interface("side", "B", "A")]
    supported = {"A": False, "B": True}
    seq = solving_sequence(supported, interfaces)
    assert seq.order == ["B", "A"]
    assert seq.kinds[("top", "B")] == N and seq.kinds[("side", "B")] == N
    check_invariants(seq, supported, interfaces)


def test_floating_island_is_named():
    interfaces = [Interface("ab", "A", "B"), Interface("cd", "C", "D")]
    supported = {"A": True, "B": False, "C": False, "D": False}
    with pytest.raises(ModelError, match="cannot receive Dirichlet conditions") as err:
        solving_sequence(supported, interfaces)
    message = str(err.value)
    assert "'C'" in message and "'D'" in message
    assert "'A'" not in message and "'B'" not in message


def test_isolated_unsupported_subdomain_is_named():
    supported = {"A": True, "B": False, "Z": False}
    with pytest.raises(ModelError, match="'Z'"):
        solving_sequence(supported, [Interface("ab", "A", "B")])


def test_isolated_supported_subdomain_is_kept():
    supported = {"A": True, "B": False, "Z": True}
    seq = solving_sequence(supported, [Interface("ab", "A", "B")])
    assert seq.order == ["A", "B", "Z"]


def test_no_supported_subdomain():
    with pytest.raises(ModelError, match="no supported subdomain"):
        solving_sequence({"A": False, "B": False, "C": False}, chain())


def test_unknown_subdomain_in_interface():
    with pytest.raises(ModelError, match="'ab'.*'X'"):
        solving_sequence({"A": True, "B": False}, [Interface("ab", "A", "X")])


def test_duplicate_interface_key():
    interfaces = [Interface("ab", "A", "B"), Interface("ab", "B", "C")]
    with pytest.raises(ModelError, match="'ab'"):
        solving_sequence({"A": True, "B": False, "C": False}, interfaces)


def test_non_boolean_support_flag_rejected():
    with pytest.raises(ModelError, match="'A'"):
        solving_sequence({"A": "yes", "B": True}, [Interface("ab", "A", "B")])


def test_random_connected_graphs():
    rng = np.random.default_rng(7)
    for _ in range(200):
        n = int(rng.integers(1, 8))
        names = [f"S{i}" for i in range(n)]
        interfaces = []
        for j in range(1, n):  # random spanning tree, then extra edges
            interfaces.append(Interface(f"t{j}", names[int(rng.integers(0, j))], names[j]))
        for k in range(int(rng.integers(0, n + 1))):
            a, b = rng.choice(n, size=2, replace=False) if n > 1 else (0, 0)
            if a != b:
                interfaces.append(Interface(f"x{k}", names[a], names[b]))
        flags = rng.random(n) < 0.3
        flags[int(rng.integers(0, n))] = True
        supported = {s: bool(f) for s, f in zip(names, flags, strict=True)}
        check_invariants(solving_sequence(supported, interfaces), supported, interfaces)


class _Partner:
    def __init__(self, name, supported):
        self.name = name
        self._supported = supported

    def is_supported(self):
        return self._supported


def test_sequence_of_partners_asks_each_partner():
    partners = {"A": _Partner("A", False), "B": _Partner("B", False), "C": _Partner("C", True)}
    seq = solving_sequence_of(partners, chain())
    assert seq.order == ["C", "B", "A"]


def test_to_dict_is_json():
    seq = solving_sequence({"A": False, "B": False, "C": True}, chain())
    data = json.loads(json.dumps(seq.to_dict()))
    assert data["order"] == ["C", "B", "A"]
    assert data["solve_order"] == ["A", "B", "C"]
    assert data["conditions"] == {"ab": {"A": D, "B": N}, "bc": {"B": D, "C": N}}


def test_interface_validation():
    with pytest.raises(ModelError, match="'same'"):
        Interface("same", "A", "A")
    with pytest.raises(ModelError, match="key"):
        Interface("", "A", "B")
    assert Interface("ab", "A", "B").other("A") == "B"
    with pytest.raises(ModelError, match="'C'"):
        Interface("ab", "A", "B").other("C")


def test_condition_kind_values():
    # The kinds are plain strings: summary.json and partners may spell them out.
    assert (DIRICHLET, NEUMANN) == ("dirichlet", "neumann")
    assert Condition("neumann", np.zeros((1, 2))).kind == NEUMANN


def test_condition_and_state_validation():
    c = Condition(DIRICHLET, [[0.0, 1.0], [2.0, 3.0]])
    assert c.values.dtype == np.float64 and c.values.shape == (2, 2)
    with pytest.raises(ModelError, match="'robin'"):
        Condition("robin", np.zeros((2, 2)))
    with pytest.raises(ModelError, match=r"\[n, 2\]"):
        Condition(NEUMANN, np.zeros(4))
    s = State(np.zeros((3, 2)), np.ones((3, 2)))
    assert s.f.shape == (3, 2)
    with pytest.raises(ModelError, match="shape"):
        State(np.zeros((3, 2)), np.zeros((2, 2)))
