"""The missions shipped inside the package, and how a short name finds one."""

from __future__ import annotations

import difflib
from pathlib import Path

__all__ = ["MISSIONS_DIR", "missing_mission_hint", "packaged_missions", "resolve_mission_path"]

MISSIONS_DIR = Path(__file__).parent.with_name("missions")
"""The missions shipped inside the package (`missions/` at the top of the repository is a
link to this folder, so the paths in the README work from a checkout too)."""


def packaged_missions() -> dict[str, Path]:
    """The shipped missions by name (the file's stem): {"paper": .../paper.yaml, ...}."""
    return {p.stem: p for p in sorted(MISSIONS_DIR.glob("*.yaml"))}


def resolve_mission_path(path: str | Path) -> Path:
    """`path` if it exists; else the shipped mission it names.

    A shipped mission is named by its stem (`paper`), its file name (`paper.yaml`) or the
    repository path the README uses (`missions/paper.yaml`), so those work from any folder.
    Anything else comes back unchanged (and then fails to load, naming the path)."""
    path = Path(path)
    if path.exists():
        return path
    if path.parent in (Path("."), Path("missions")):
        stem = path.name[:-5] if path.name.endswith(".yaml") else path.name
        shipped = packaged_missions().get(stem)
        if shipped is not None and path.suffix in ("", ".yaml"):
            return shipped
    return path



def missing_mission_hint(path: str | Path) -> str:
    """What to add to "cannot read" for a mission file that is not there: the nearest shipped
    mission's name (difflib), if one is near, and where the list of them is."""
    name = Path(path).name
    stem = name[:-5] if name.endswith(".yaml") else name
    near = difflib.get_close_matches(stem, list(packaged_missions()), n=1, cutoff=0.6)
    listing = "`gcs-planner missions` lists the shipped missions"
    if near:
        return f"; did you mean {near[0]}? ({listing})"
    return f" (nor is a shipped mission called {stem!r}; {listing})"
