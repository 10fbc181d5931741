"""Shared fixtures and helpers for the test suite."""

import os

import numpy as np
import pytest

if os.environ.get("PYTEST_XDIST_WORKER"):
    # one pytest process per core (pytest -n): each runs numba's kernels on one thread, so
    # that the processes do not fight over the cores (OpenMP threads spin when oversubscribed)
    import numba

    numba.set_num_threads(1)

from bemdem.bem.mesh import CurveSpec, build_mesh
from bemdem.bem.region import BemRegion, EdgeCondition
from bemdem.elastic import Elastic


def polygon(vertices, names, element="quadratic", size=0.1, label="curve"):
    return CurveSpec(
        "polygon", tuple(names), element, size, vertices=np.asarray(vertices, float), label=label
    )


def circle(center, radius, name, element="quadratic", size=0.1, label="circle"):
    return CurveSpec("circle", (name,), element, size, center=tuple(center), radius=radius,
                     label=label)


def region(curves, E=1e10, nu=0.25, plane="strain", infinite=False, insitu=(0, 0, 0),
           conditions=None, thickness=1.0):
    mesh = build_mesh(list(curves), infinite)
    conds = {k: (v if isinstance(v, EdgeCondition) else EdgeCondition(**v))
             for k, v in (conditions or {}).items()}
    return BemRegion("test", mesh, Elastic(E, nu, plane), infinite, insitu, conds, thickness)


def observed_order(h, err):
    """Least-squares slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
