"""Figures like the paper's: UAV paths over targets and threats (Fig. 2/3), coverage (Fig. 4).

Matplotlib with the Agg backend (no screen needed). Inputs are plain data, so the headless
run, the live run and the replay draw the same figures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from swarm_common.grid import Cell  # noqa: E402
from swarm_common.limits import printable  # noqa: E402
from swarm_common.mission import Truth  # noqa: E402

__all__ = ["coverage_figure", "paths_figure", "write_figures"]


def paths_figure(path: str | Path, *, cols: int, rows: int, cell_size: float,
                 paths: Mapping[int, Sequence[Cell]], truth: Truth | None = None,
                 title: str = "", confirmed: Sequence[Cell] = ()) -> Path:
    """UAV paths (km), targets as red stars, threats as black circles, starts as dots."""
    km = cell_size / 1000.0
    fig, ax = plt.subplots(figsize=(8.2, 7))
    cmap = plt.get_cmap("tab20")
    for n, (sysid, cells) in enumerate(sorted(paths.items())):
        if not cells:
            continue
        xs = [(c[0] + 0.5) * km for c in cells]
        ys = [(c[1] + 0.5) * km for c in cells]
        ax.plot(xs, ys, "-", lw=1.0, color=cmap(n % 20), label=f"UAV {sysid}")
        ax.plot(xs[0], ys[0], "o", color="black", ms=5)
    if truth is not None:
        for t in truth.threats:
            ax.add_patch(Circle((t.x / 1000.0, t.y / 1000.0), t.radius / 1000.0, fill=False,
                                color="black", lw=1.5))
        if truth.targets:
            ax.plot([t.x / 1000.0 for t in truth.targets], [t.y / 1000.0 for t in truth.targets],
                    "*", color="red", ms=11, label="targets", zorder=5)
    if confirmed:
        ax.plot([(c[0] + 0.5) * km for c in confirmed], [(c[1] + 0.5) * km for c in confirmed],
                "s", mfc="none", mec="green", ms=9, label="confirmed", zorder=6)
    ax.set_xlim(0, cols * km)
    ax.set_ylim(0, rows * km)
    ax.set_aspect("equal")
    ax.set_xlabel("x / km (east)")
    ax.set_ylabel("y / km (north)")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def coverage_figure(path: str | Path, curves: Mapping[str, Sequence[float]],
                    title: str = "", spread: Mapping[str, Sequence[float]] | None = None,
                    marks: Mapping[str, tuple[int, float]] | None = None) -> Path:
    """Coverage rate (%) against decision step, one line per label.

    `spread` (label -> standard deviation per step) shades mean ± sd; `marks` (label ->
    (step, coverage)) puts single reported figures, such as the paper's, on the plot.
    """
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, curve in curves.items():
        line, = ax.plot(range(len(curve)), [100.0 * c for c in curve], label=label)
        if spread and label in spread:
            lo = [100.0 * (c - s) for c, s in zip(curve, spread[label], strict=True)]
            hi = [100.0 * (c + s) for c, s in zip(curve, spread[label], strict=True)]
            ax.fill_between(range(len(curve)), lo, hi, color=line.get_color(), alpha=0.15)
    for label, (step, value) in (marks or {}).items():
        ax.plot([step], [100.0 * value], "k*", ms=10)
        ax.annotate(label, (step, 100.0 * value), textcoords="offset points", xytext=(-8, 6),
                    ha="right", fontsize=8)
    ax.set_xlabel("decision step")
    ax.set_ylabel("coverage rate / %")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.set_title(title)
    ax.legend()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def write_figures(base: str | Path, *, record, summary: dict, truth: Truth | None) -> list[Path]:
    """The paths figure at `base` and the coverage figure beside it (`<stem>_coverage.png`)."""
    base = Path(base)
    if base.suffix.lower() != ".png":
        base = base.with_suffix(".png")
    title = (f"{printable(record.name, 60)}: case {record.case}, seed {record.seed}, "
             f"{record.steps} steps")
    confirmed = [tuple(c) for c in summary.get("confirmed_cells", ())]
    p1 = paths_figure(base, cols=record.cols, rows=record.rows, cell_size=record.cell_size,
                      paths=record.paths(), truth=truth, title=title, confirmed=confirmed)
    p2 = coverage_figure(base.with_name(base.stem + "_coverage.png"),
                         {f"case {record.case}": summary["coverage_curve"]}, title=title)
    return [p1, p2]
