"""Figures like the paper's: UAV paths over targets and threats (Fig. 2/3), coverage (Fig. 4).

Every title names the method flown (`sweep`, `ACOAPF case 2`, ...), as the summary does.

Matplotlib with the Agg backend (no screen needed). Inputs are plain data, so the headless
run, the live run and the replay draw the same figures.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar  # noqa: E402

from gcs_planner.report.summary import method_label  # noqa: E402
from swarm_common.grid import Cell  # noqa: E402
from swarm_common.limits import printable  # noqa: E402
from swarm_common.mission import Truth  # noqa: E402

__all__ = ["coverage_figure", "figure_title", "paths_axes", "paths_figure", "write_figures"]


def _nice_length(span: float) -> float:
    """A round length (1, 2 or 5 x 10^k) of about a fifth of `span`."""
    target = span / 5.0
    base = 10.0 ** math.floor(math.log10(target))
    return max(m * base for m in (1.0, 2.0, 5.0) if m * base <= target)


def paths_axes(*, cols: int, rows: int, cell_size: float, paths: Mapping[int, Sequence[Cell]],
               truth: Truth | None = None, title: str = "", confirmed: Sequence[Cell] = ()):
    """The paths figure (a matplotlib Figure, still open): UAV paths from their starts (black
    dots), true targets as red stars (filled: in a confirmed cell; hollow: missed), threats
    as black circles, confirmed cells as green squares; every kind in the legend. Axes in
    km (in metres for an area under 10 km across), with a scale bar and a north arrow."""
    width = cols * cell_size
    unit, scale = ("km", 1000.0) if width >= 10_000.0 else ("m", 1.0)
    c = cell_size / scale
    fig, ax = plt.subplots(figsize=(8.2, 7))
    cmap = plt.get_cmap("tab20")
    for n, (sysid, cells) in enumerate(sorted(paths.items())):
        if not cells:
            continue
        xs = [(cell[0] + 0.5) * c for cell in cells]
        ys = [(cell[1] + 0.5) * c for cell in cells]
        ax.plot(xs, ys, "-", lw=1.0, color=cmap(n % 20), label=f"UAV {sysid}")
        ax.plot(xs[0], ys[0], "o", color="black", ms=5)
    ax.plot([], [], "o", color="black", ms=5, label="starts")
    hit = {tuple(cell) for cell in confirmed}
    if truth is not None:
        for t in truth.threats:
            ax.add_patch(Circle((t.x / scale, t.y / scale), t.radius / scale, fill=False,
                                color="black", lw=1.5))
        if truth.threats:
            ax.plot([], [], "o", mfc="none", mec="black", ms=11, mew=1.5,
                    label=f"threats ({len(truth.threats)})")
        found = [t for t in truth.targets
                 if (math.floor(t.x / cell_size), math.floor(t.y / cell_size)) in hit]
        missed = [t for t in truth.targets if t not in found]
        ax.plot([t.x / scale for t in found], [t.y / scale for t in found], "*", color="red",
                ms=11, zorder=5, label=f"targets found ({len(found)})")
        ax.plot([t.x / scale for t in missed], [t.y / scale for t in missed], "*", mfc="none",
                mec="red", ms=11, zorder=5, label=f"targets missed ({len(missed)})")
    if confirmed:
        ax.plot([(cell[0] + 0.5) * c for cell in confirmed],
                [(cell[1] + 0.5) * c for cell in confirmed],
                "s", mfc="none", mec="green", ms=9, label="confirmed cells", zorder=6)
    ax.set_xlim(0, cols * c)
    ax.set_ylim(0, rows * c)
    ax.set_aspect("equal")
    ax.set_xlabel(f"x / {unit} east of the area's south-west corner")
    ax.set_ylabel(f"y / {unit} north")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    bar = _nice_length(width)
    label = f"{bar / 1000.0:g} km" if bar >= 1000.0 else f"{bar:g} m"
    ax.add_artist(AnchoredSizeBar(ax.transData, bar / scale, label, "lower left", pad=0.4,
                                  borderpad=0.6, sep=3, frameon=True, size_vertical=c / 8,
                                  fontproperties={"size": 8}))
    ax.annotate("N", xy=(1.06, 0.16), xytext=(1.06, 0.02), xycoords="axes fraction",
                ha="center", va="bottom", fontsize=10, fontweight="bold",
                arrowprops={"facecolor": "black", "width": 3, "headwidth": 9})
    return fig


def paths_figure(path: str | Path, *, cols: int, rows: int, cell_size: float,
                 paths: Mapping[int, Sequence[Cell]], truth: Truth | None = None,
                 title: str = "", confirmed: Sequence[Cell] = ()) -> Path:
    """The paths figure (`paths_axes`) saved as a PNG at `path`."""
    fig = paths_axes(cols=cols, rows=rows, cell_size=cell_size, paths=paths, truth=truth,
                     title=title, confirmed=confirmed)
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


def figure_title(record) -> str:
    """`paper: sweep, seed 1, 200 steps`: the mission, the method flown, seed and steps."""
    flown = method_label({"method": record.method, "case": record.case})
    return f"{printable(record.name, 60)}: {flown}, seed {record.seed}, {record.steps} steps"


def write_figures(base: str | Path, *, record, summary: dict, truth: Truth | None) -> list[Path]:
    """The paths figure at `base` and the coverage figure beside it (`<stem>_coverage.png`)."""
    base = Path(base)
    if base.suffix.lower() != ".png":
        base = base.with_suffix(".png")
    flown = method_label({"method": record.method, "case": record.case})
    title = figure_title(record)
    confirmed = [tuple(c) for c in summary.get("confirmed_cells", ())]
    p1 = paths_figure(base, cols=record.cols, rows=record.rows, cell_size=record.cell_size,
                      paths=record.paths(), truth=truth, title=title, confirmed=confirmed)
    p2 = coverage_figure(base.with_name(base.stem + "_coverage.png"),
                         {flown: summary["coverage_curve"]}, title=title)
    return [p1, p2]
