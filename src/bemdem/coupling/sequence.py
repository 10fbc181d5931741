"""The solving-sequence algorithm of the paper (section 4.3): who gets Dirichlet conditions.

A static subdomain must be supported, by displacement conditions of its own or by infinite
extent, or it must receive Dirichlet conditions from a neighbour: otherwise it floats.  The
algorithm runs once, before the iterations, on any number of subdomains and any interface
graph::

    while unhandled subdomains remain:
        s = the first unhandled subdomain (in the given order) that is supported or has
            received Dirichlet conditions on an interface with a handled neighbour
        if there is none: the remaining subdomains float -> ModelError
        for every interface of s with an unhandled neighbour n:
            s gets Neumann conditions on it, n gets Dirichlet conditions on it
        append s to the solving-sequence array

The array holds the subdomains in the reverse of the order in which they are solved.  Every
interface gets exactly one Neumann side (the one handled first) and one Dirichlet side, and
the Dirichlet side of an interface is always solved before its Neumann side; the first
entry of the array (the last solved) is a supported subdomain.

Source: paper section 4.3, "Coupling Algorithm" (the solving sequence array), and its
two-subdomain example (the fixed subdomain gets Neumann, the loaded one Dirichlet conditions).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from ..errors import ModelError
from .protocol import DIRICHLET, NEUMANN, Interface, Partner

__all__ = ["Sequence", "solving_sequence", "solving_sequence_of"]


@dataclass(frozen=True)
class Sequence:
    """The solving-sequence array and the condition kind of every interface side.

    Attributes
    ----------
    order : list of str
        The solving-sequence array as the algorithm builds it (paper section 4.3): a
        supported subdomain first, each later one supported by the ones before it.
    solve_order : list of str
        ``order`` reversed: the order in which the subdomains are solved in an iteration.
    kinds : dict of (str, str) to str
        ``kinds[(interface key, subdomain name)]`` is :data:`~.protocol.DIRICHLET` or
        :data:`~.protocol.NEUMANN`: the kind of condition that subdomain receives on that
        interface.
    """

    order: list[str]
    solve_order: list[str]
    kinds: dict[tuple[str, str], str]

    def kind(self, key: str, name: str) -> str:
        """Condition kind of subdomain ``name`` on interface ``key``."""
        try:
            return self.kinds[(key, name)]
        except KeyError:
            raise ModelError(
                f"the solving sequence has no condition for subdomain {name!r} on interface {key!r}"
            ) from None

    def dirichlet_side(self, key: str) -> str:
        """The subdomain that receives displacements on interface ``key``."""
        return self._side(key, DIRICHLET)

    def neumann_side(self, key: str) -> str:
        """The subdomain that receives forces on interface ``key``."""
        return self._side(key, NEUMANN)

    def _side(self, key: str, kind: str) -> str:
        sides = [name for (k, name), v in self.kinds.items() if k == key and v == kind]
        if len(sides) != 1:
            raise ModelError(
                f"interface {key!r} has {len(sides)} {kind} sides in the solving sequence "
                "(expected exactly one)"
            )
        return sides[0]

    def to_dict(self) -> dict:
        """JSON-ready description: ``order``, ``solve_order`` and ``conditions``
        (``{interface: {subdomain: kind}}``)."""
        conditions: dict[str, dict[str, str]] = {}
        for (key, name), kind in self.kinds.items():
            conditions.setdefault(key, {})[name] = kind
        return {
            "order": list(self.order),
            "solve_order": list(self.solve_order),
            "conditions": {k: dict(sorted(v.items())) for k, v in conditions.items()},
        }


def solving_sequence(supported: Mapping[str, bool], interfaces: Iterable[Interface]) -> Sequence:
    """Build the solving sequence (paper section 4.3) from support flags and the interfaces.

    Parameters
    ----------
    supported : mapping of str to bool
        Every subdomain, in the preferred order, with True if it is supported (enough
        displacement conditions of its own, or infinite).  Ties are broken by this order.
    interfaces : iterable of Interface
        The interfaces; each joins two subdomains named in ``supported``.

    Returns
    -------
    Sequence
        The array, the solve order (the array reversed) and the condition kinds.

    Raises
    ------
    ModelError
        If no subdomain is supported; if some subdomains cannot receive Dirichlet
        conditions from a supported one (a floating island; the message names them); if an
        interface names an unknown subdomain or an interface key is repeated.
    """
    names = list(supported)
    for name, flag in supported.items():
        if not isinstance(flag, bool):
            raise ModelError(f"support flag of subdomain {name!r} must be a bool, got {flag!r}")
    interfaces = list(interfaces)
    keys: set[str] = set()
    for itf in interfaces:
        if itf.key in keys:
            raise ModelError(f"interface key {itf.key!r} is used twice")
        keys.add(itf.key)
        for side in itf.sides:
            if side not in supported:
                raise ModelError(f"interface {itf.key!r} names an unknown subdomain {side!r}")
    if not any(supported.values()):
        raise ModelError(
            "no supported subdomain: at least one subdomain needs enough displacement "
            f"conditions of its own or infinite extent (subdomains: {_quoted(names)})"
        )

    of: dict[str, list[Interface]] = {name: [] for name in names}
    for itf in interfaces:
        of[itf.a].append(itf)
        of[itf.b].append(itf)

    kinds: dict[tuple[str, str], str] = {}
    handled: list[str] = []
    done: set[str] = set()
    while len(handled) < len(names):
        current = next(
            (
                s
                for s in names
                if s not in done
                and (supported[s] or any(kinds.get((i.key, s)) == DIRICHLET for i in of[s]))
            ),
            None,
        )
        if current is None:
            floating = [s for s in names if s not in done]
            raise ModelError(
                f"subdomain(s) {_quoted(floating)} cannot receive Dirichlet conditions from a "
                "supported subdomain: they are neither supported nor infinite and not "
                "connected through interfaces to one that is (they would float)"
            )
        for itf in of[current]:
            neighbour = itf.other(current)
            if neighbour not in done:
                kinds[(itf.key, current)] = NEUMANN
                kinds[(itf.key, neighbour)] = DIRICHLET
        handled.append(current)
        done.add(current)
    return Sequence(order=handled, solve_order=handled[::-1], kinds=kinds)


def solving_sequence_of(
    partners: Mapping[str, Partner], interfaces: Iterable[Interface]
) -> Sequence:
    """:func:`solving_sequence` with the support flags asked of the partners.

    Parameters
    ----------
    partners : mapping of str to Partner
        The subdomains, in the preferred order; ``is_supported()`` is called once on each.
    interfaces : iterable of Interface
        The interfaces between them.

    Returns
    -------
    Sequence
    """
    return solving_sequence(
        {name: bool(p.is_supported()) for name, p in partners.items()}, interfaces
    )


def _quoted(names: Iterable[str]) -> str:
    return ", ".join(repr(n) for n in names)
