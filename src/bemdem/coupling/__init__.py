"""Iterative coupling of subdomains through interface displacements and forces.

Paper section 4.3: the solving sequence (who receives Dirichlet, who Neumann conditions),
the iteration loop with its convergence test (eq. 24) and relaxation (eqs. 25-26), and
accelerators (Aitken, IQN-ILS).  Pure numpy on flat vectors and ``[n, 2]`` arrays; it knows
nothing of BEM, DEM or FEM: a subdomain is anything that implements :class:`Partner`.

Modules: :mod:`.protocol` (partner protocol and data), :mod:`.sequence` (solving
sequence), :mod:`.accelerators`, :mod:`.criteria` (eq. 24, divergence), :mod:`.loop`.
"""

from .accelerators import IQNILS, Accelerator, Aitken, Constant, accelerator_from_config
from .criteria import DivergenceMonitor, force_mismatch, relative_change
from .loop import Result, couple
from .protocol import DIRICHLET, NEUMANN, Condition, Interface, Partner, State
from .sequence import Sequence, solving_sequence, solving_sequence_of

__all__ = [
    "DIRICHLET",
    "NEUMANN",
    "Condition",
    "State",
    "Interface",
    "Partner",
    "Sequence",
    "solving_sequence",
    "solving_sequence_of",
    "Accelerator",
    "Constant",
    "Aitken",
    "IQNILS",
    "accelerator_from_config",
    "relative_change",
    "force_mismatch",
    "DivergenceMonitor",
    "Result",
    "couple",
]
