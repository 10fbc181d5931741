"""A run with bonds of 1 Pa (the issue "Nothing lost, nothing silent"): it "hung" for
100-300 s and Ctrl-C printed ``internal error: SystemError: CPUDispatcher(<function
neighbour_pairs ...>)``.  The neighbour grid stays small when discs fly off, Ctrl-C inside a
kernel is an interruption (exit 130), and such a run ends in bounded time."""

from __future__ import annotations

import time

import numpy as np
import pytest
from typer.testing import CliRunner

from bemdem.cli import app
from bemdem.dem import _kernels as K
from bemdem.dem.simulation import interrupt_of, keyboard_interrupts

COARSE = ["--set", "subdomains.block.packing.radius=0.05"]
WEAK = ["--set", "subdomains.block.bonds.tensile_strength=1",
        "--set", "subdomains.block.bonds.shear_strength=1"]
NO_OUTPUT = ["--set", "output.vtk=false", "--set", "output.figures=false"]


def _pairs(pos, r, skin):
    n = len(pos)
    none = np.zeros(0, np.int64)
    ci, cj, _, _ = K.neighbour_pairs(pos, r, skin, np.zeros(n + 1, np.int64), none,
                                     np.zeros(n + 1, np.int64), none, np.zeros(0))
    return set(zip(ci.tolist(), cj.tolist(), strict=True))


def _brute(pos, r, skin):
    d = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    i, j = np.nonzero(np.triu(d < r[:, None] + r[None, :] + skin, 1))
    return set(zip(i.tolist(), j.tolist(), strict=True))


def test_a_disc_flying_off_does_not_put_the_assembly_in_one_cell():
    """One disc 10 km away made the cells 10 km / (4 n) wide: every disc in one cell and
    each rebuild n^2 (1.2 s for 20 000 discs, at every step while it flew)."""
    xs, ys = np.meshgrid(np.arange(50) * 0.2, np.arange(50) * 0.2)
    pos = np.column_stack([xs.ravel(), ys.ravel()])
    pos[-1] = [1.0e4, 0.0]
    _, _, nx, ny, cid, start, _ = K._cells(pos, 0.21)
    assert nx * ny <= 4 * len(pos) + 16
    assert np.diff(start).max() <= 4  # about one disc a cell, not 2500 in one


@pytest.mark.parametrize("n, far", [(150, 3), (1000, 0), (1000, 5), (1000, 40)])
def test_neighbour_pairs_are_exact_with_discs_far_away(n, far):
    rng = np.random.default_rng(n + far)
    pos = rng.uniform(0.0, 0.1 * np.sqrt(n), (n, 2))
    pos[:far] = rng.uniform(-1.0e4, 1.0e4, (far, 2))
    pos[far:far + far // 2 + 1] += [1.0e5, 0.0]  # a small cluster far away, touching
    r = rng.uniform(0.03, 0.06, n)
    assert _pairs(pos, r, 0.01) == _brute(pos, r, 0.01)


_real_pairs = K.neighbour_pairs


def _interrupted_kernel(*args, **kwargs):
    """What Ctrl-C inside a numba kernel raised: a SystemError caused by the interrupt."""
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as exc:
        raise SystemError("CPUDispatcher(<function neighbour_pairs>) returned a result "
                          "with an exception set") from exc


def test_a_systemerror_caused_by_ctrl_c_is_an_interrupt():
    with pytest.raises(SystemError) as info:
        _interrupted_kernel()
    assert isinstance(interrupt_of(info.value), KeyboardInterrupt)
    with pytest.raises(KeyboardInterrupt), keyboard_interrupts():
        _interrupted_kernel()
    with pytest.raises(SystemError, match="other"), keyboard_interrupts():
        raise SystemError("other")
    assert interrupt_of(SystemError("other")) is None


@pytest.mark.parametrize("kernel", ["bond_forces", "neighbour_pairs"])
def test_ctrl_c_in_a_kernel_exits_130(tmp_path, monkeypatch, kernel):
    monkeypatch.setattr(K, kernel, _interrupted_kernel)
    if kernel == "neighbour_pairs":  # at a rebuild during the run, not at the set-up
        from bemdem.dem.simulation import Simulation

        real = Simulation.__init__

        def init(self, *args, **kwargs):
            monkeypatch.setattr(K, kernel, _real_pairs)
            real(self, *args, **kwargs)
            monkeypatch.setattr(K, kernel, _interrupted_kernel)
            self.skin = 1e-300  # a rebuild as soon as a disc moves

        monkeypatch.setattr(Simulation, "__init__", init)
    result = CliRunner().invoke(app, ["run", "dem_block", *COARSE, *NO_OUTPUT, "--out",
                                      str(tmp_path / "out"), "--quiet"])
    assert result.exit_code == 130, result.output
    assert "interrupted" in result.stderr
    assert "internal error" not in result.output + result.stderr


def test_bonds_of_one_pascal_end_in_bounded_time(tmp_path):
    """``bemdem run dem_block`` with bonds of 1 Pa (coarse): every bond breaks and the run
    ends with a status, no hang and no internal error."""
    t0 = time.perf_counter()
    result = CliRunner().invoke(app, ["run", "dem_block", *COARSE, *WEAK, *NO_OUTPUT,
                                      "--out", str(tmp_path / "out"), "--quiet"])
    assert time.perf_counter() - t0 < 60.0
    assert result.exit_code in (0, 1), result.output
    assert "internal error" not in result.output + result.stderr
    assert "Traceback" not in result.output + result.stderr
