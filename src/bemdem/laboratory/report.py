"""The virtual laboratory's files: ``lab.json``, ``lab.csv``, ``lab.png``, ``lab_damage.png``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from bemdem.dem.output import plot_damage

__all__ = ["write_lab", "plot_curve"]

_TITLES = {"ucs": "uniaxial compression", "biaxial": "biaxial compression",
           "tension": "direct tension", "brazilian": "Brazilian (indirect tension)"}


def _clean(value):
    """JSON-ready: numpy scalars as Python numbers, NaN and infinities as null."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def plot_curve(path: Path, result) -> Path:
    """Axial stress (MPa) against axial, lateral and volumetric strain, the broken bonds
    on a second axis.

    Compression tests (ucs, biaxial, brazilian) are drawn compression positive (stress
    and strains negated), the tension test tension positive; the Brazilian test's stress
    is ``2 P / (pi D t)``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = result.curve
    test = result.test
    sign = 1.0 if test == "tension" else -1.0
    if test == "brazilian":
        from bemdem.laboratory.analysis import brazilian_strength

        spec = result.summary["specimen"]
        force = -0.5 * (c["force_top"] + c["force_bottom"])
        stress = brazilian_strength(force.to_numpy(), spec["width"], spec["thickness"])
        ylabel = "2 P / (pi D t) (MPa)"
    else:
        stress = sign * c["axial_stress"].to_numpy()
        ylabel = ("axial stress, compression positive (MPa)" if sign < 0
                  else "axial stress, tension positive (MPa)")
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for col, label, style in (("axial_strain", "axial", "-"),
                              ("lateral_strain", "lateral", "--"),
                              ("volumetric_strain", "volumetric", ":")):
        ax.plot(sign * c[col].to_numpy() * 100, stress / 1e6, style, color="k" if
                col == "axial_strain" else None, label=f"{label} strain")
    s = result.summary
    k = int(np.argmax(stress)) if len(stress) else 0
    if len(stress):
        ax.plot(sign * c["axial_strain"].iloc[k] * 100, stress[k] / 1e6, "o", color="tab:red",
                label=f"peak {s['peak_stress'] / 1e6:.4g} MPa")
    ci = s.get("crack_initiation", {}).get("stress")
    if ci is not None:
        ax.axhline(ci / 1e6, color="tab:orange", lw=0.8,
                   label=f"crack initiation {ci / 1e6:.4g} MPa")
    ax.set_xlabel("strain (%)" + (", compression positive" if sign < 0 else ""))
    ax.set_ylabel(ylabel)
    ax.axvline(0.0, color="0.8", lw=0.5)
    ax2 = ax.twinx()
    ax2.plot(sign * c["axial_strain"].to_numpy() * 100, c["broken"].to_numpy(),
             color="tab:purple", lw=1.0, label="broken bonds")
    ax2.set_ylabel("broken bonds", color="tab:purple")
    lines = ax.get_legend_handles_labels()
    more = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + more[0], lines[1] + more[1], loc="lower right", fontsize=8)
    conf = s.get("confinement")
    extra = f", confinement {conf / 1e6:.4g} MPa" if conf else ""
    ax.set_title(f"{_TITLES[test]}: {s['specimen']['discs']} discs{extra} ({s['status']})")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def write_lab(out: Path, result) -> list[Path]:
    """Write the test's files into ``out`` (created); returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "lab.json", out / "lab.csv"]
    summary = dict(result.summary)
    summary["files"] = ["lab.json", "lab.csv", "lab.png", "lab_damage.png"]
    files[0].write_text(json.dumps(_clean(summary), indent=2) + "\n")
    result.curve.to_csv(files[1], index=False, float_format="%.9g")
    files.append(plot_curve(out / "lab.png", result))
    files.append(plot_damage(out / "lab_damage.png", result.specimen.sim,
                             title=f"{result.test} specimen"))
    return files
