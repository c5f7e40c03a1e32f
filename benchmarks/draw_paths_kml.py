"""Draw a run's exported tracks as a reader sees them: paths.kml read back with fastkml.

    .venv/bin/python benchmarks/draw_paths_kml.py demo-out [--out benchmarks/demo-paths-kml.png]

Reads FOLDER/paths.kml (the search area's outline and one LineString per UAV) and
FOLDER/targets.kml (confirmed targets and cells sighted but not confirmed) with fastkml,
which validates them against the KML 2.2 schema, and draws them with matplotlib in
longitude and latitude (east and north at the same scale). Nothing comes from the planner
but the two files.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fastkml import KML  # noqa: E402


def placemarks(path: Path) -> tuple[str, list]:
    """The Document's name and (folder name or "", placemark) of its every Placemark."""
    (doc,) = list(KML.parse(path, validate=True).features)
    out = []
    for f in doc.features:
        if hasattr(f, "features"):
            out += [(f.name, p) for p in f.features]
        else:
            out.append(("", f))
    return doc.name, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", help="a run's export folder (e.g. demo-out)")
    ap.add_argument("--out", default="benchmarks/demo-paths-kml.png")
    args = ap.parse_args()
    folder = Path(args.folder)
    name, paths = placemarks(folder / "paths.kml")
    fig, ax = plt.subplots(figsize=(8.2, 7))
    cmap = plt.get_cmap("tab10")
    lats = []
    n = 0
    for _, p in paths:
        coords = np.asarray(p.geometry.exterior.coords if p.geometry.geom_type == "Polygon"
                            else p.geometry.coords)
        lats.extend(coords[:, 1])
        if p.geometry.geom_type == "Polygon":
            ax.plot(coords[:, 0], coords[:, 1], "-", color="black", lw=1.5, label=p.name)
        elif p.geometry.geom_type == "LineString":
            ax.plot(coords[:, 0], coords[:, 1], "-", lw=0.8, color=cmap(n % 10), label=p.name)
            n += 1
    conf, sighted = [], []
    for folder_name, p in placemarks(folder / "targets.kml")[1]:
        (conf if folder_name.startswith("confirmed") else sighted).append(
            (p.geometry.x, p.geometry.y))
    if sighted:
        ax.plot(*zip(*sighted, strict=True), "o", mfc="none", mec="goldenrod", ms=5,
                label=f"sighted, not confirmed ({len(sighted)})")
    if conf:
        ax.plot(*zip(*conf, strict=True), "*", color="red", ms=11,
                label=f"confirmed targets ({len(conf)})", zorder=5)
    ax.set_aspect(1.0 / math.cos(math.radians(float(np.mean(lats)))))
    ax.ticklabel_format(useOffset=False)
    ax.set_xlabel("longitude / degrees east")
    ax.set_ylabel("latitude / degrees north")
    ax.set_title(f"paths.kml and targets.kml read back by fastkml\n{name}", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax.grid(alpha=0.3)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100, bbox_inches="tight")
    print(f"figure: {out}")


if __name__ == "__main__":
    main()
