"""The run's writer: every file a run writes goes through one :class:`Outputs`.

With no folder (``bemdem.run(model)`` in a notebook) nothing is written and every method
returns None; with a folder it writes what ``bemdem run`` writes and lists the files in
``files`` (``summary.json`` ``files``).

The folder is owned by one run at a time: :meth:`Outputs.lock` creates ``.bemdem.lock``
(with the run's pid, atomically; a lock whose pid is dead is taken over) and
:meth:`Outputs.unlock` removes it.  :meth:`Outputs.previous` reads the summary another run
left there, and :meth:`Outputs.clear` removes what that summary lists (``files``,
``summary.json`` and the saved state), never anything else.
"""

from __future__ import annotations

import csv
import json
import os
import time
from collections.abc import Callable
from pathlib import Path

import meshio
import numpy as np

from bemdem.dem.driver import History
from bemdem.errors import ModelError

__all__ = ["Outputs", "write_history", "plot_history", "write_fem_vtk", "write_rows_csv",
           "LOCK", "SUMMARY"]

#: the lock file of a folder a run is writing into
LOCK = ".bemdem.lock"
#: the summary a run writes (``status: running`` at the start, then final)
SUMMARY = "summary.json"
#: the files of the saved state of a staged run (:mod:`bemdem.runner.state`)
_STATE_FILES = ("state/state.npz", "state/stages.json", "state/state.tmp.npz",
                "state/stages.tmp.json")


def _alive(pid: int) -> bool:
    """Whether a process ``pid`` exists on this machine."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    except OSError:
        return False
    return True


class Outputs:
    """A run's output folder, or none.

    Parameters
    ----------
    folder : where to write (created if missing), or None to write nothing
    vtk, figures : the model's ``output.vtk`` and ``output.figures``
    """

    def __init__(self, folder: Path | str | None, vtk: bool = True, figures: bool = True):
        self.folder = None if folder is None else Path(folder)
        self.vtk = bool(vtk) and self.folder is not None
        self.figures = bool(figures) and self.folder is not None
        self.files: list[str] = []
        self._locked = False
        if self.folder is not None:
            if self.folder.exists() and not self.folder.is_dir():
                raise ModelError(f"--out {self.folder}: exists and is not a folder")
            try:
                self.folder.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise ModelError(f"--out {self.folder}: cannot create the folder "
                                 f"({exc.strerror})") from None

    @property
    def enabled(self) -> bool:
        """True when there is a folder to write into."""
        return self.folder is not None

    # ------------------------------------------------------------------ ownership

    def lock(self) -> None:
        """Take the folder for this run: create ``.bemdem.lock`` with the pid (O_EXCL).

        A lock held by a live process refuses the run (ModelError); a lock whose process
        is dead (a run killed hard) is taken over.  Nothing happens without a folder.
        """
        if self.folder is None or self._locked:
            return
        path = self.folder / LOCK
        for _ in range(3):
            try:
                fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = self._holder(path)
                if holder is not None:
                    who = f" (pid {holder})" if holder > 0 else ""
                    raise ModelError(
                        f"--out {self.folder}: another bemdem run{who} is writing "
                        f"there; wait for it to end or choose another folder (a lock "
                        f"{LOCK} whose process is gone is taken over)") from None
                try:  # stale: its run is gone
                    path.unlink()
                except FileNotFoundError:
                    pass
                continue
            except OSError as exc:
                raise ModelError(f"--out {self.folder}: cannot create the lock {LOCK} "
                                 f"({exc.strerror})") from None
            with os.fdopen(fd, "w") as fh:
                fh.write(f"{os.getpid()}\n")
            self._locked = True
            return
        raise ModelError(f"--out {self.folder}: could not take the lock {LOCK}; another run "
                         "is starting there")

    @staticmethod
    def _holder(path: Path) -> int | None:
        """The pid of a live run holding the lock ``path``, or None if it is stale."""
        try:
            text = path.read_text().strip()
        except FileNotFoundError:
            return None
        except OSError:
            text = ""
        try:
            pid = int(text.split()[0])
        except (ValueError, IndexError):
            # being written by a run starting now, or garbage left long ago
            try:
                young = time.time() - path.stat().st_mtime < 10.0
            except OSError:
                return None
            return -1 if young else None
        return pid if _alive(pid) else None

    def unlock(self) -> None:
        """Remove this run's lock."""
        if self.folder is None or not self._locked:
            return
        self._locked = False
        try:
            (self.folder / LOCK).unlink()
        except FileNotFoundError:
            pass

    def previous(self) -> dict | None:
        """The ``summary.json`` a run left in the folder (``{}`` when unreadable), or None
        when there is none."""
        if self.folder is None:
            return None
        path = self.folder / SUMMARY
        if not path.is_file():
            return None
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError):
            return {}
        return data if isinstance(data, dict) else {}

    def _inside(self, name: str) -> Path | None:
        """``name`` as a path in the folder, or None if it would leave it."""
        if not isinstance(name, str) or not name or os.path.isabs(name):
            return None
        path = (self.folder / name)
        try:
            path.resolve().relative_to(self.folder.resolve())
        except ValueError:
            return None
        return path

    def clear(self, previous: dict) -> list[str]:
        """Remove what the previous run's summary lists: its ``files``, the summary and
        the saved state (``state/``); nothing else.  Returns the names removed."""
        if self.folder is None:
            return []
        names = [f for f in (previous or {}).get("files") or [] if isinstance(f, str)]
        removed = []
        for name in [*names, *_STATE_FILES, SUMMARY]:
            path = self._inside(name)
            if path is None or not path.is_file():
                continue
            path.unlink()
            removed.append(name)
        state = self.folder / "state"
        if state.is_dir():
            try:
                state.rmdir()  # only if nothing else is in it
            except OSError:
                pass
        return removed

    def adopt(self, names) -> None:
        """List ``names`` (an earlier run's files still in the folder) as this run's too:
        a resumed run's ``files`` keeps the stages written before it."""
        if self.folder is None:
            return
        for name in names or []:
            path = self._inside(name)
            if path is not None and path.is_file() and name not in self.files:
                self.files.append(name)

    def record(self, name: str) -> None:
        """List a file written into the folder by someone else (a figure module)."""
        if self.folder is not None and name not in self.files:
            self.files.append(name)

    # ------------------------------------------------------------------ writing

    def write(self, name: str, writer: Callable[[Path], object], kind: str = "data"
              ) -> str | None:
        """Call ``writer(path)`` for the file ``name`` in the folder and record it.

        ``kind``: ``"vtk"`` and ``"figure"`` files are written only when the model asks
        for them; a writer that returns None wrote nothing (e.g. a figure with no data).
        """
        if self.folder is None or (kind == "vtk" and not self.vtk) or (
                kind == "figure" and not self.figures):
            return None
        if writer(self.folder / name) is None:
            return None
        self.record(name)
        return name

    def json(self, name: str, data: dict) -> None:
        """Write ``data`` as JSON (not listed in ``files``: the summary lists itself),
        atomically: a reader (or an interruption) never sees half a file."""
        if self.folder is not None:
            from bemdem.output import write_json

            tmp = self.folder / f".{name}.tmp"
            write_json(tmp, data)
            tmp.replace(self.folder / name)

    def rows(self, name: str, rows: list[dict]) -> str | None:
        """A CSV table of ``rows`` (dicts with the same keys)."""
        if not rows:
            return None
        return self.write(name, lambda p: write_rows_csv(p, rows))

    def collections(self, parts: dict[str, list[tuple[float, str]]]) -> None:
        """One ParaView collection ``STEM.pvd`` per part, of its (time, file) entries
        that exist, so that ParaView plays a staged run's stages as time steps."""
        if not self.vtk:
            return
        from bemdem.output.vtk import write_pvd

        for stem, entries in parts.items():
            have = [(t, f) for t, f in entries if (self.folder / f).is_file()]
            if have:
                self.write(f"{stem}.pvd", lambda p, have=have: write_pvd(p, have), "vtk")

    def dem(self, setup, hist: History, particle_fields: dict | None = None,
            figures: bool = True, fem: bool = False) -> None:
        """A DEM or DEM/FEM subdomain's final outputs: history CSV, particle (with
        ``particle_fields``, see :func:`bemdem.dem.output.write_particles_vtk`), bond (and
        FE zone) VTK, damage and history figures."""
        from bemdem.dem.output import plot_damage, write_bonds_vtk, write_particles_vtk

        name, sim = setup.name, setup.sim
        self.write(f"{name}_history.csv", lambda p: write_history(p, hist))
        kw = particle_fields or {}
        self.write(f"{name}_particles.vtu", lambda p: write_particles_vtk(p, sim, **kw), "vtk")
        self.write(f"{name}_bonds.vtu", lambda p: write_bonds_vtk(p, sim), "vtk")
        if fem:
            self.write(f"{name}_fem.vtu", lambda p: write_fem_vtk(p, setup), "vtk")
        if figures:
            self.write(f"{name}_damage.png", lambda p: plot_damage(p, sim, name), "figure")
            if hist.rows:
                self.write(f"{name}_history.png", lambda p: plot_history(p, name, hist),
                           "figure")


def write_rows_csv(path: Path, rows: list[dict]) -> Path:
    """``rows`` (dicts with the same keys) as a CSV table with a header."""
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    return Path(path)


HISTORY_COLUMNS = ("time", "step", "kinetic_energy", "strain_energy", "external_work",
                   "unbalanced_ratio", "load_scale", "intact", "broken_tension",
                   "broken_shear")


def write_history(path: Path, hist: History) -> Path:
    """The DEM diagnostics over time as CSV (:data:`HISTORY_COLUMNS`)."""
    with Path(path).open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(HISTORY_COLUMNS)
        for r in hist.rows:
            b = r["bonds"]
            w.writerow([f"{r['time']:.8g}", r["step"], f"{r['kinetic_energy']:.8g}",
                        f"{r['strain_energy']:.8g}", f"{r['external_work']:.8g}",
                        f"{r['unbalanced_ratio']:.6g}", f"{r.get('load_scale', 1.0):.6g}",
                        b["intact"], b["broken_tension"], b["broken_shear"]])
    return Path(path)


def plot_history(path: Path, name: str, hist: History) -> Path:
    """Energies, work and unbalanced-force ratio against time (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = hist.column("time")
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    for key, lab in (("kinetic_energy", "kinetic"), ("strain_energy", "strain"),
                     ("external_work", "external work")):
        a.plot(t, hist.column(key), label=lab)
    a.set_xlabel("time (s)")
    a.set_ylabel("energy (J)")
    a.legend(loc="best")
    b.semilogy(t, np.maximum(hist.column("unbalanced_ratio"), 1e-16))
    b.set_xlabel("time (s)")
    b.set_ylabel("mean unbalanced-force ratio")
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.suptitle(f"{name}: DEM diagnostics")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def write_fem_vtk(path: Path, setup) -> Path:
    """A DEM/FEM subdomain's FEM zone: nodal ``displacement`` and ``fem_weight``
    (``1 - alpha``), element ``stress`` (the 3 x 3 tensor, Pa) and its principal values,
    named as in every bemdem VTK file (:mod:`bemdem.output.vtk`)."""
    from bemdem.output.vtk import stress_point_data

    mesh, fem = setup.mesh, setup.system.fem
    xyz = np.column_stack([mesh.nodes, np.zeros(len(mesh.nodes))])
    cell = "quad" if mesh.kind == "quad4" else "triangle"
    m = meshio.Mesh(xyz, [(cell, mesh.elements)],
                    point_data={"displacement": np.column_stack([fem.u, np.zeros(len(fem.u))]),
                                "fem_weight": setup.bridging.fem_weight(mesh.nodes)},
                    cell_data={k: [v] for k, v in stress_point_data(fem.stresses()).items()})
    meshio.write(Path(path), m)
    return Path(path)
