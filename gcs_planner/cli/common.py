"""What the commands share: the mission with its overrides, the JSON writer, the argument
helpers every parser uses, logging and the version."""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path

from swarm_common.mission import METHODS, Mission, check_budget, load_mission

__all__ = [
    "DEFAULT_METHOD",
    "EXIT_INCOMPLETE",
    "EXPORT_HELP",
    "FIGURE_HELP",
    "METHOD_NOTE",
    "SUMMARY_HELP",
    "add_command",
    "add_logging_args",
    "export_run",
    "mission_args",
    "mission_of",
    "output_args",
    "setup_logging",
    "signing_args",
    "version",
    "write_json",
]

EXIT_INCOMPLETE = 3  # a vehicle was lost, taken over or failed: not every search completed

# the method a mission flies when it names none (the schema's default), as --help says it
DEFAULT_METHOD = next(f.default for f in dataclasses.fields(Mission) if f.name == "method")
METHOD_NOTE = (f"the mission's `method`: {DEFAULT_METHOD} unless the mission names another "
               "(--case 1|2: the paper's ACOAPF rules)")

SUMMARY_HELP = "write the summary here"
FIGURE_HELP = "write the paths figure here (and <stem>_coverage.png)"
EXPORT_HELP = ("write the run's exports into DIR: targets.csv / .geojson / .kml / .gpx (confirmed "
               "targets and cells sighted but not confirmed), paths.geojson / .kml, "
               "coverage.geojson and search.plan (QGroundControl)")


def write_json(path: str | Path, data) -> Path:
    """Write `data` to `path` as JSON, through a temporary file (never half a file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=False) + "\n", encoding="utf-8")
    tmp.replace(path)
    return path


def export_run(folder: str | Path, record, summary: dict, mission: Mission,
               tracks=None) -> list[Path]:
    """Write every export of a run into `folder` (each through a temporary file) and say
    where; `tracks` are the vehicles' reported positions (None headless)."""
    from gcs_planner.report.exports import build_exports

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in build_exports(record, summary, mission, tracks).items():
        path = folder / name
        tmp = path.with_name(name + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)
        written.append(path)
    print(f"exports: {', '.join(str(p) for p in written)}")
    return written


def mission_of(args: argparse.Namespace) -> Mission:
    """`args.mission` with the command line's overrides (`--case` means the paper's rules,
    `--method`, `--steps`)."""
    path, case, method, steps = args.mission, args.case, args.method, args.steps
    m = load_mission(path)
    if case is not None:
        m = dataclasses.replace(m, case=case, method="acoapf")
    if method is not None:
        m = dataclasses.replace(m, method=method)
    if steps is not None:
        m = dataclasses.replace(m, steps=steps)
    given = [f"--{k} {v}" for k, v in (("case", case), ("method", method), ("steps", steps))
             if v is not None]
    if given:  # the method and the steps change what the run takes
        check_budget(m, f"{path} with {' '.join(given)}")
    return m


def add_command(sub, name: str, func: Callable[[argparse.Namespace], int],
                **kw) -> argparse.ArgumentParser:
    """The subcommand `name`, run by `func(args)`; `kw` goes to `add_parser` (help, epilog);
    the one-line help is also what the command's own --help opens with."""
    if "help" in kw:
        # a raw formatter (kept for the examples' layout) would not wrap it
        kw.setdefault("description", textwrap.fill(kw["help"], 79))
    p = sub.add_parser(name, **kw)
    p.set_defaults(func=func)
    return p


def mission_args(p: argparse.ArgumentParser, *, seed_help: str = "run seed") -> None:
    """The arguments every flying command shares: the mission, its seed, case and length."""
    p.add_argument("--seed", type=int, default=1, help=seed_help)
    p.add_argument("--case", type=int, choices=(1, 2),
                   help="fly the paper's ACOAPF rules, Case 1 or 2, instead of the mission's "
                        f"method ({DEFAULT_METHOD} unless the mission names another)")
    p.add_argument("--method", choices=METHODS,
                   help=f"search method (default: the mission's `method`, {DEFAULT_METHOD} "
                        "unless the mission names another)")
    p.add_argument("--steps", type=int, help="decision steps (default: the mission's)")


def output_args(p: argparse.ArgumentParser, **helps: str | None) -> None:
    """The files a command writes, in order: `tlog="..."` adds `--tlog` with that help
    (None: no help text)."""
    for name, text in helps.items():
        p.add_argument(f"--{name}", help=text)


def signing_args(p: argparse.ArgumentParser, key_help: str, setup_help: str) -> None:
    """--signing-key FILE and --setup-signing."""
    p.add_argument("--signing-key", metavar="FILE", help=key_help)
    p.add_argument("--setup-signing", action="store_true", help=setup_help)


def add_logging_args(p: argparse.ArgumentParser, top: bool) -> None:
    """-v / -q / --log-file, before or after the command (`gcs-planner -v demo`, `demo -v`)."""
    kw = {} if top else {"default": argparse.SUPPRESS}
    p.add_argument("-v", "--verbose", action="count", help="more log detail (debug)",
                   **({"default": 0} if top else kw))
    p.add_argument("-q", "--quiet", action="store_true",
                   help="warnings and errors only, no status line", **kw)
    p.add_argument("--log-file", metavar="FILE",
                   help="also write the log here, with times and levels, at debug detail",
                   **kw)


def setup_logging(verbose: int = 0, quiet: bool = False, log_file: str | None = None) -> None:
    """The `gcs_planner` logger: stderr at INFO (-q WARNING, -v DEBUG), plus `log_file`."""
    log = logging.getLogger("gcs_planner")
    for h in list(log.handlers):
        log.removeHandler(h)
        h.close()
    level = logging.WARNING if quiet else logging.DEBUG if verbose else logging.INFO
    err = logging.StreamHandler(sys.stderr)
    err.setLevel(level)
    err.setFormatter(logging.Formatter("%(message)s"))
    log.addHandler(err)
    log.setLevel(min(level, logging.DEBUG if log_file else level))
    if log_file:
        Path(log_file).parent.mkdir(parents=True, exist_ok=True)
        fh = logging.FileHandler(log_file, encoding="utf-8")
        fh.setLevel(logging.DEBUG)
        fh.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        log.addHandler(fh)
    log.propagate = False


def version() -> str:
    """The installed package's version (or a note that it was never installed)."""
    from importlib import metadata

    try:
        return metadata.version("acoapf-swarm")
    except metadata.PackageNotFoundError:  # run from a checkout that was never installed
        return "unknown (not installed)"
