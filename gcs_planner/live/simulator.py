"""The simulator as another program: the planner starts `vehicle-sim` by its command, as a
user would, and then knows it only through MAVLink."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from swarm_common import SwarmError

__all__ = ["simulator_command"]

COMMAND = "vehicle-sim"


def simulator_command() -> list[str]:
    """The argv that starts vehicle-sim: the one installed beside this interpreter (the same
    virtual environment), else the first on PATH."""
    beside = Path(sys.executable).parent / COMMAND
    found = str(beside) if beside.is_file() else shutil.which(COMMAND)
    if found is None:
        raise SwarmError(f"{COMMAND}: command not found beside {sys.executable} or on PATH "
                         "(install this package: make setup)")
    return [found]
