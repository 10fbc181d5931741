"""Parameter studies and ensembles on Dask.

``sweep(model, vary={KEY: [v1, v2, ...]}, seeds=N)`` runs one case per combination of the
varied values (and per seed), each exactly as ``bemdem run MODEL --set KEY=v ...`` runs
it, on an embedded :class:`distributed.LocalCluster` or an existing Dask cluster, and
returns one row per case as a :class:`pandas.DataFrame`::

    import bemdem

    df = bemdem.sweep("tunnel", vary={"insitu_stress.sxx": [-2.5e6, -5e6, -1e7]},
                      out="tunnel-k0")
    df[["insitu_stress.sxx", "status", "wall.crown"]]

One module per job: :mod:`~bemdem.sweep.cases` (expand, validate, hash),
:mod:`~bemdem.sweep.execute` (the client, the task, submission),
:mod:`~bemdem.sweep.headline` (a run's headline results), :mod:`~bemdem.sweep.table`
(the rows and their files), :mod:`~bemdem.sweep.figure` (``sweep.png``),
:mod:`~bemdem.sweep.progress` (the console) and :mod:`~bemdem.sweep.study` (the whole).
"""

import sys
import types

from bemdem.sweep.study import sweep

__all__ = ["sweep"]


class _CallablePackage(types.ModuleType):
    """This package, callable as :func:`~bemdem.sweep.study.sweep`.

    Importing a submodule (as a Dask worker does to run a case) sets the attribute
    ``bemdem.sweep`` to this package, shadowing the function ``bemdem.sweep``; calling
    the package calls the function, so that ``bemdem.sweep(...)`` works either way.
    """

    def __call__(self, *args, **kwargs):
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
