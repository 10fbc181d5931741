"""The condensed run (``coupling.mode: condensed``): each BEM region's ``F = F0 + K u``
(paper eqs. 13-22) acts as a boundary operator on the FE nodes of its DEM/FEM neighbour,
inside the explicit loop, so that one quasi-static run solves the coupled problem; the BEM
interface displacements are then the FE nodes'.
"""

from __future__ import annotations

import time

import numpy as np

from bemdem.bem.partner import BemPartner
from bemdem.coupling import DIRICHLET, Condition
from bemdem.demfem.partner import DemFemPartner
from bemdem.errors import ModelError

__all__ = ["condensed_neighbours", "attach_condensed", "solve_condensed", "run_condensed"]


def condensed_neighbours(partners: dict, ifaces: list) -> dict[str, str]:
    """BEM region -> the DEM/FEM subdomain it is condensed into (``coupling.mode:
    condensed``): every interface must join one of each, and a BEM region one DEM/FEM."""
    where = "coupling.mode: condensed"
    neighbour: dict[str, str] = {}
    for iface in ifaces:
        bem = [s for s in iface.sides if isinstance(partners[s], BemPartner)]
        dfm = [s for s in iface.sides if isinstance(partners[s], DemFemPartner)]
        if len(bem) != 1 or len(dfm) != 1:
            raise ModelError(f"{where} needs every interface between a BEM region and a "
                             f"dem_fem subdomain ({iface.key} is not)")
        if neighbour.setdefault(bem[0], dfm[0]) != dfm[0]:
            raise ModelError(f"{where}: BEM region {bem[0]!r} touches two DEM/FEM subdomains; "
                             "it can be condensed into one only")
    if not neighbour:
        raise ModelError(f"{where} needs an interface between a BEM region and a dem_fem one")
    return neighbour


def attach_condensed(partners: dict, ifaces: list, hold: bool = False) -> dict[str, str]:
    """Each BEM region's ``F = F0 + K u`` (eqs. 13-22) as a boundary operator on the FE
    nodes of its DEM/FEM neighbour.  ``F0`` is ramped with the neighbour's loads, or with
    ``hold`` applied at full value from the start (an in-situ state, whose installed stresses
    it balances).  Returns :func:`condensed_neighbours`."""
    neighbour = condensed_neighbours(partners, ifaces)
    for bem, dfm in neighbour.items():
        p, d = partners[bem], partners[dfm]
        ids = np.full(len(p.cond.nodes), -1, dtype=np.int64)
        for key in p.interface_keys():
            ids[p.interface_rows(key)] = d.edges[key]
        if np.any(ids < 0):
            raise ModelError(f"coupling.mode: condensed: BEM region {bem!r} has interface "
                             "nodes without FE nodes")
        if hold:
            d.system.add_operator(ids, np.zeros(2 * len(ids)), p.cond.K)
            np.add.at(d.system.base_n, ids, -p.cond.F0.reshape(-1, 2))
        else:
            d.system.add_operator(ids, p.cond.F0, p.cond.K)
    return neighbour


def solve_condensed(partners: dict, neighbour: dict[str, str]) -> dict:
    """One quasi-static run of each DEM/FEM subdomain with its condensed neighbours, then
    the BEM regions at the FE nodes' displacements.  Returns what ``summary.json``
    records: ``subdomains`` (costs), ``seconds``, ``converged``, ``unbalanced_ratio``."""
    t0 = time.perf_counter()
    out = {"mode": "condensed", "subdomains": {}}
    for dfm in sorted(set(neighbour.values())):
        partners[dfm].solve({})
        out["subdomains"][dfm] = partners[dfm].last_cost()
    for bem, dfm in neighbour.items():
        p, d = partners[bem], partners[dfm]
        p.solve({key: Condition(DIRICHLET, d.system.fem.u[d.edges[key]].copy())
                 for key in p.interface_keys()})
    ratios = [c.get("unbalanced_ratio") or 0.0 for c in out["subdomains"].values()]
    out["seconds"] = time.perf_counter() - t0
    out["converged"] = bool(max(ratios) < 1e-4)
    out["unbalanced_ratio"] = float(max(ratios))
    return out


def run_condensed(partners: dict, ifaces: list) -> dict:
    """``coupling.mode: condensed``: the BEM regions act inside the DEM/FEM's explicit loop
    (:func:`attach_condensed`), so one quasi-static run solves the coupled problem; the BEM
    interface displacements are then the FE nodes'.  Returns what ``summary.json``
    records."""
    return solve_condensed(partners, attach_condensed(partners, ifaces))


