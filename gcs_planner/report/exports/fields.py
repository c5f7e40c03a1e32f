"""What the export files share: the run's times, the UAVs' homes, number formats."""

from __future__ import annotations

import datetime as dt
import json

from gcs_planner.report.record import MissionRecord
from swarm_common.geo import LatLon
from swarm_common.grid import GridFrame
from swarm_common.mission import Mission

__all__ = ["CREATOR", "dumps", "homes", "launch_time", "mission_time", "utc", "utc_text"]

CREATOR = "gcs-planner"


def launch_time(record: MissionRecord) -> float | None:
    """The run's clock at its first launch scan (step 0): mission time 0. None headless."""
    times = [s.t for s in record.scans if s.step == 0 and s.t is not None]
    return min(times) if times else None


def mission_time(t: float | None, t0: float | None) -> float | None:
    """Seconds from the launch scans to `t`, to the millisecond (None without a clock)."""
    return None if t is None or t0 is None else round(t - t0, 3)


def utc(t: float | None) -> dt.datetime | None:
    """The run's clock (Unix seconds) as a UTC time, to the millisecond."""
    if t is None:
        return None
    ms = round(t * 1000.0)
    return dt.datetime.fromtimestamp(ms // 1000, tz=dt.UTC).replace(
        microsecond=(ms % 1000) * 1000)


def utc_text(t: float | None) -> str | None:
    """ISO 8601 UTC, e.g. 2027-01-15T08:00:00.125Z (None without a clock)."""
    when = utc(t)
    return None if when is None else when.isoformat(timespec="milliseconds").replace(
        "+00:00", "Z")


def homes(mission: Mission, grid: GridFrame) -> dict[int, tuple[LatLon, float]]:
    """Each UAV's home: (where it stands, ground altitude AMSL); the launch cell's centre and
    the origin's altitude unless the mission says where (`uavs[k].home`)."""
    out = {}
    for u in mission.uavs:
        if u.home is not None:
            alt = u.home.alt if u.home.alt is not None else mission.origin.alt
            out[u.sysid] = (LatLon(u.home.lat, u.home.lon), alt)
        else:
            out[u.sysid] = (grid.latlon_of_cell(tuple(u.cell)), mission.origin.alt)
    return out


def dumps(data, *, compact: bool = False) -> str:
    """JSON text of `data` (indented unless `compact`), ending with a newline."""
    if compact:
        return json.dumps(data, separators=(",", ":")) + "\n"
    return json.dumps(data, indent=1) + "\n"


def deg(value: float) -> float:
    """Degrees to 1e-7, what MAVLink carries (about a centimetre)."""
    return round(value, 7)
