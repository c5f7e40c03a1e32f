"""`dialect` and `missions`: what ships with the package (the MAVLink dialect, the missions)."""

from __future__ import annotations

from gcs_planner.cli.common import add_command
from swarm_common.mission import load_mission

__all__ = ["add_parsers", "cmd_dialect", "cmd_missions"]


def add_parsers(sub) -> None:
    """Add `dialect` and `missions` to the subparsers `sub`."""
    p = add_command(
        sub, "dialect", cmd_dialect,
        help="where the acoapf MAVLink dialect is; --mdef DIR writes it for another "
             "pymavlink (MDEF=DIR)",
        epilog="example: gcs-planner dialect --mdef ~/acoapf-mdef && export "
               "MDEF=~/acoapf-mdef MAVLINK20=1 && mavlogdump.py --dialect acoapf LOG")
    p.add_argument("--mdef", metavar="DIR",
                   help="write DIR/v1.0/acoapf.xml and the XMLs it includes")

    add_command(sub, "missions", cmd_missions,
                help="list the missions shipped with the package (any command takes one by "
                     "name, e.g. `demo small`)")


def cmd_dialect(args) -> int:
    """Say where the dialect is and generate it for this pymavlink, or write it to --mdef."""
    from swarm_common.dialect import XML_PATH, install, write_mdef

    if args.mdef:
        folder = write_mdef(args.mdef).parent
        print(f"message definitions: {folder}/v1.0 (acoapf.xml and what it includes)")
        print(f"for another pymavlink:  export MDEF={folder.resolve()} MAVLINK20=1")
        print("                        mavlogdump.py --dialect acoapf LOG")
        return 0
    print(f"dialect XML: {XML_PATH}")
    print(f"generated for this pymavlink: {install()}")
    print("its tools need MAVLink 2: export MAVLINK20=1; another pymavlink: "
          "gcs-planner dialect --mdef DIR")
    return 0


def cmd_missions(args) -> int:
    """List the shipped missions: name, UAVs, grid, steps and file."""
    from swarm_common.mission import packaged_missions

    for name, path in packaged_missions().items():
        m = load_mission(path)
        g = m.grid
        print(f"{name:<8} {len(m.uavs)} UAVs, {g.cols} x {g.rows} cells of {g.cell_size:g} m, "
              f"{m.steps} steps  {path}")
    return 0
