"""ArduPilot's ArduCopter SITL as a test peer and a fleet: finding it, running it, stopping it.

Reusable on its own (a test that needs one real autopilot, or `gcs-planner sitl`):

    binary = find_arducopter()                     # None if it is not there
    with tempfile.TemporaryDirectory() as d:       # SITL writes eeprom.bin and logs/ there
        sitl = Sitl.start(binary, workdir=d, instance=0, sysid=1,
                          home=(-35.363262, 149.165237, 584.0, 0.0), speedup=10,
                          params={"FS_GCS_TIMEOUT": 5})
        ...  # talk MAVLink to sitl.url ("tcp:127.0.0.1:5760")
        sitl.stop()

How it works. SITL always binds fixed ports on 0.0.0.0 (5760 + 10 k for SERIAL0, a TCP
server, 5762 / 5763 + 10 k for SERIAL1 / SERIAL2, 5501 + 10 k for its simulator input), so it
runs, with everything that talks to it, inside a private network namespace:
`netns_argv(cmd)` wraps a command as `unshare -n python -m gcs_planner.live.sitl exec -- cmd`,
which brings the namespace's loopback up (an ioctl, no `ip` needed) and execs the command.
Nothing outside can reach the namespace, so the fixed ports cannot clash with anything.
SITL waits for a client on SERIAL0 before it boots, and its clock is synthetic (`-S`):
`--speedup X` runs it X times faster than the wall clock, and slower if the machine is
loaded, so waits on it should be measured in its own time (time_boot_ms), not the wall's.

The binary is `<repo>/../shared/sitl/arducopter` unless `$ARDUCOPTER_SITL` names another;
its default parameters are `copter.parm` beside it.
"""

from __future__ import annotations

import fcntl
import os
import signal
import socket
import struct
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from gcs_planner.live.simulator import simulator_command

__all__ = ["ENV_BINARY", "IN_NETNS_ENV", "Sitl", "SitlFleet", "find_arducopter", "in_netns",
           "launch_home", "lo_up", "netns_argv", "sitl_ports"]

REPO_ROOT = Path(__file__).resolve().parents[2]
ENV_BINARY = "ARDUCOPTER_SITL"
IN_NETNS_ENV = "ACOAPF_IN_NETNS"  # set by `exec` inside the namespace it made


def find_arducopter(path: str | Path | None = None) -> Path | None:
    """The ArduCopter SITL binary: `path`, else $ARDUCOPTER_SITL, else ../shared/sitl beside
    the repository; None when that file is not there (or not executable)."""
    candidate = Path(path or os.environ.get(ENV_BINARY)
                     or REPO_ROOT.parent / "shared" / "sitl" / "arducopter")
    if candidate.is_file() and os.access(candidate, os.X_OK):
        return candidate.resolve()
    return None


def sitl_ports(instance: int) -> dict[str, int]:
    """SITL's fixed ports for instance K: every one shifted by 10 K."""
    base = 10 * instance
    return {"serial0": 5760 + base, "serial1": 5762 + base, "serial2": 5763 + base,
            "sim": 5501 + base}


def lo_up() -> None:
    """Bring the loopback interface up (a fresh network namespace has it down)."""
    siocgifflags, siocsifflags, iff_up = 0x8913, 0x8914, 0x1
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        req = struct.pack("16sh14x", b"lo", 0)
        flags = struct.unpack("16sh14x", fcntl.ioctl(s.fileno(), siocgifflags, req))[1]
        fcntl.ioctl(s.fileno(), siocsifflags, struct.pack("16sh14x", b"lo", flags | iff_up))


def in_netns() -> bool:
    """True inside a namespace made by `netns_argv`."""
    return os.environ.get(IN_NETNS_ENV) == "1"


def netns_argv(argv: Sequence[str]) -> list[str]:
    """`argv` run inside a new private network namespace with its loopback up."""
    return ["unshare", "-n", sys.executable, "-m", "gcs_planner.live.sitl", "exec", "--", *argv]


def write_parm(path: Path, params: Mapping[str, float]) -> Path:
    path.write_text("".join(f"{k} {v:g}\n" for k, v in params.items()), encoding="utf-8")
    return path


@dataclass
class Sitl:
    """One running ArduCopter SITL instance."""

    proc: subprocess.Popen
    instance: int
    sysid: int
    workdir: Path
    log_path: Path

    @property
    def url(self) -> str:
        """SERIAL0, where a ground station (or a payload) connects."""
        return f"tcp:127.0.0.1:{sitl_ports(self.instance)['serial0']}"

    @property
    def url_serial1(self) -> str:
        """SERIAL1, a second MAVLink port (an observer)."""
        return f"tcp:127.0.0.1:{sitl_ports(self.instance)['serial1']}"

    @classmethod
    def start(cls, binary: str | Path, *, workdir: str | Path, instance: int, sysid: int,
              home: tuple[float, float, float, float], speedup: float = 10.0,
              params: Mapping[str, float] | None = None, model: str = "+") -> Sitl:
        """Start `binary` in `workdir` (it writes eeprom.bin and logs/ there) with parameters
        wiped to copter.parm plus `params`. Its console goes to workdir/arducopter.log."""
        binary = Path(binary)
        workdir = Path(workdir)
        workdir.mkdir(parents=True, exist_ok=True)
        defaults = [str(binary.with_name("copter.parm"))]
        if params:
            defaults.append(str(write_parm(workdir / "extra.parm", params)))
        lat, lon, alt, heading = home
        argv = [str(binary), "-S", "--model", model, "--speedup", f"{speedup:g}",
                "--defaults", ",".join(d for d in defaults if Path(d).exists()),
                "--home", f"{lat:.7f},{lon:.7f},{alt:.2f},{heading:g}",
                "-I", str(instance), "--sysid", str(sysid), "-w"]
        log_path = workdir / "arducopter.log"
        with open(log_path, "wb") as log:
            proc = subprocess.Popen(argv, cwd=workdir, stdin=subprocess.DEVNULL, stdout=log,
                                    stderr=subprocess.STDOUT, start_new_session=True)
        return cls(proc=proc, instance=instance, sysid=sysid, workdir=workdir,
                   log_path=log_path)

    def wait_listening(self, timeout: float = 20.0) -> None:
        """Wait until its console says SERIAL0 is listening (without connecting to it: the
        first client is the one SITL boots for)."""
        deadline = time.monotonic() + timeout
        port = sitl_ports(self.instance)["serial0"]
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"SITL instance {self.instance} exited with "
                                   f"{self.proc.returncode}: {self.console()[-500:]}")
            if f"TCP port {port}" in self.console():
                return
            time.sleep(0.05)
        raise RuntimeError(f"SITL instance {self.instance} not listening after {timeout:.0f} s")

    def console(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def stop(self, timeout: float = 5.0) -> None:
        """Stop it (SIGTERM, then SIGKILL)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def launch_home(mission, uav) -> tuple[float, float, float, float]:
    """Where a UAV's SITL starts: its mission home if given, else its launch cell's centre;
    on the ground at the mission origin's altitude, facing its mission heading."""
    from swarm_common.grid import GridFrame

    home = getattr(uav, "home", None)
    if home is not None:
        return (home.lat, home.lon, home.alt if home.alt is not None else mission.origin.alt,
                uav.heading)
    ll = GridFrame(mission.grid, mission.origin).latlon_of_cell(uav.cell)
    return (ll.lat, ll.lon, mission.origin.alt, uav.heading)


@dataclass
class SitlFleet:
    """One SITL and one search payload per UAV of a mission (inside a namespace)."""

    sitls: list[Sitl]
    payloads: list[subprocess.Popen]
    gcs_urls: list[str]  # where the ground station listens for UAV k (udpin)

    @classmethod
    def start(cls, mission_path: str | Path, mission, binary: str | Path, workdir: str | Path,
              *, speedup: float = 10.0, seed: int = 1, drop: float = 0.0,
              params: Mapping[str, float] | None = None, gcs_port_base: int = 14550) -> SitlFleet:
        """SITL instance k for the k-th UAV (system-id order) at its home, and its payload
        `vehicle-sim payload` between SITL's SERIAL0 and udpout:127.0.0.1:gcs_port_base+k."""
        workdir = Path(workdir)
        fleet = cls([], [], [])
        try:
            for k, uav in enumerate(sorted(mission.uavs, key=lambda u: u.sysid)):
                sitl = Sitl.start(binary, workdir=workdir / f"sitl{k}", instance=k,
                                  sysid=uav.sysid, home=launch_home(mission, uav),
                                  speedup=speedup, params=params)
                fleet.sitls.append(sitl)
            for k, sitl in enumerate(fleet.sitls):
                sitl.wait_listening()
                port = gcs_port_base + k
                log = open(workdir / f"payload{k}.log", "wb")  # noqa: SIM115 (kept by Popen)
                fleet.payloads.append(subprocess.Popen(
                    [*simulator_command(), "payload", str(mission_path),
                     "--sysid", str(sitl.sysid), "--autopilot", sitl.url,
                     "--gcs", f"udpout:127.0.0.1:{port}", "--seed", str(seed),
                     "--drop", f"{drop:g}"], stdout=log, stderr=subprocess.STDOUT,
                    stdin=subprocess.DEVNULL))
                log.close()
                fleet.gcs_urls.append(f"udpin:127.0.0.1:{port}")
        except BaseException:
            fleet.stop()
            raise
        return fleet

    def stop(self) -> None:
        """Stop every payload and every SITL this fleet started."""
        for p in self.payloads:
            if p.poll() is None:
                p.terminate()
        for p in self.payloads:
            try:
                p.wait(5.0)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for sitl in self.sitls:
            sitl.stop()


def fly_fleet(mission_path: str, *, binary: str | Path, speedup: float = 10.0, seed: int = 1,
              drop: float = 0.0, run_args: Sequence[str] = (), keep: str | None = None) -> int:
    """`gcs-planner sitl`: SITL and a payload per UAV, then `gcs-planner run` against them,
    all inside a private network namespace (entered here when not in one yet). Cleans up
    every process it started; returns the planner's exit code."""
    import tempfile

    from swarm_common.mission import load_mission

    mission = load_mission(mission_path)  # MissionError (exit 2) before anything starts
    if not in_netns():
        argv = [sys.executable, "-m", "gcs_planner.cli", "sitl", str(mission_path),
                "--arducopter", str(binary), "--speedup", f"{speedup:g}", "--seed", str(seed),
                "--drop", f"{drop:g}", *(["--keep", keep] if keep else []), *run_args]
        try:
            return subprocess.run(netns_argv(argv)).returncode
        except KeyboardInterrupt:
            return 130
    stop = {"signal": None}

    def on_signal(signum, frame):
        stop["signal"] = signum

    old = {sg: signal.signal(sg, on_signal) for sg in (signal.SIGINT, signal.SIGTERM)}
    tmp = None if keep else tempfile.TemporaryDirectory(prefix="acoapf-sitl-")
    workdir = Path(keep or tmp.name)
    fleet = planner = None
    try:
        fleet = SitlFleet.start(mission_path, mission, binary, workdir, speedup=speedup,
                                seed=seed, drop=drop)
        print(f"gcs-planner sitl: {len(fleet.sitls)} SITL copters at {speedup:g}x with their "
              f"payloads in {workdir}", file=sys.stderr, flush=True)
        connects = [a for url in fleet.gcs_urls for a in ("--connect", url)]
        planner = subprocess.Popen([sys.executable, "-m", "gcs_planner.cli", "run",
                                    str(mission_path), "--speedup", f"{speedup:g}", "--seed",
                                    str(seed), *connects, *run_args])
        while planner.poll() is None:
            if stop["signal"] is not None:
                planner.send_signal(stop["signal"])  # it sends the fleet home, then exits
                stop["signal"] = None
            try:
                planner.wait(0.2)
            except subprocess.TimeoutExpired:
                pass
        return planner.returncode
    finally:
        if planner is not None and planner.poll() is None:
            planner.kill()
            planner.wait()
        if fleet is not None:
            fleet.stop()
        if tmp is not None:
            tmp.cleanup()
        for sg, h in old.items():
            signal.signal(sg, h)


def _exec_main(argv: Sequence[str]) -> int:
    if not argv:
        print("usage: python -m gcs_planner.live.sitl exec -- COMMAND ...", file=sys.stderr)
        return 2
    lo_up()
    os.environ[IN_NETNS_ENV] = "1"
    os.execvp(argv[0], list(argv))
    return 127  # not reached


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[:1] != ["exec"]:
        print("usage: python -m gcs_planner.live.sitl exec -- COMMAND ...", file=sys.stderr)
        sys.exit(2)
    args = args[1:]
    if args[:1] == ["--"]:
        args = args[1:]
    sys.exit(_exec_main(args))
