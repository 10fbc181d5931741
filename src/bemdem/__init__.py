"""bemdem: iterative BEM-DEM coupling for geotechnical simulation in 2D.

The far-field rock is a boundary element region (finite or infinite, with in-situ
stress); the near field is bonded discrete elements under an overlapping explicit FEM
zone; the subdomains exchange nodal displacements and forces on their interfaces
(Malinowski, Karlis, Beer & Rojek, "Iterative coupling of boundary and discrete element
methods using an overlapping FEM zone").

The Python API::

    import bemdem

    model = bemdem.load_model("tunnel", {"insitu_stress.syy": -2.0e7})
    result = bemdem.run(model)            # nothing written; out="folder" writes it all
    result.summary["validation"]          # the summary.json dict
    result.probes                         # a pandas DataFrame (probes.csv)
    result.subdomains["rock"]["u"]        # numpy arrays per subdomain
    u, stress = result.evaluate([[3.0, 0.0]])
    ucs = bemdem.lab("ucs", model, "near")   # a virtual laboratory test of a subdomain's rock
    df = bemdem.sweep("tunnel", vary={"insitu_stress.sxx": [-5e6, -1e7]})  # on Dask

``load_model``, ``Model``, ``run``, ``Result``, ``StopRun``, ``events``, ``lab`` and ``sweep`` are
loaded on
first use, so that ``import bemdem`` (and the command line's ``--help``) stays quick.
"""

import os as _os

# OpenMP threads that wait by sleeping, not spinning, unless the user says otherwise: a
# spinning thread that shares a core with another process (a sweep's worker, another
# user's job) stalls every parallel region of an explicit step, and two threads then ran
# the bonded sheet at 6% of one thread's speed; sleeping they run at 93-107% of it
# (benchmarks/README.md, dem_throughput.py).  Read when libgomp loads, so set first.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba as _numba  # noqa: E402

# Prefer OpenMP for numba's parallel kernels: the TBB layer, where installed, slows down
# steadily over thousands of short parallel calls, which explicit time stepping makes
# (docs/architecture.md, "The DEM").
if "NUMBA_THREADING_LAYER" not in _os.environ and "NUMBA_THREADING_LAYER_PRIORITY" not in (
    _os.environ
):
    _numba.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]

__version__ = "0.1.0"

__all__ = ["load_model", "Model", "run", "Result", "StopRun", "events", "lab", "sweep",
           "__version__"]

_LAZY = {
    "load_model": ("bemdem.model.load", "load_model"),
    "Model": ("bemdem.model.schema", "Model"),
    "run": ("bemdem.runner.pipeline", "run"),
    "Result": ("bemdem.runner.result", "Result"),
    "StopRun": ("bemdem.runner.events", "StopRun"),
    "events": ("bemdem.runner.events", None),
    "lab": ("bemdem.laboratory", "run_lab"),
    "sweep": ("bemdem.sweep.study", "sweep"),
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        mod = importlib.import_module(module)
        value = mod if attr is None else getattr(mod, attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'bemdem' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
