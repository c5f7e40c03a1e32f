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
`netns_argv(cmd)` wraps a command as `unshare -n python -m gcs_planner.sitl exec -- cmd`,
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

__all__ = ["ENV_BINARY", "IN_NETNS_ENV", "Sitl", "find_arducopter", "in_netns", "lo_up",
           "netns_argv", "sitl_ports"]

REPO_ROOT = Path(__file__).resolve().parent.parent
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
    return ["unshare", "-n", sys.executable, "-m", "gcs_planner.sitl", "exec", "--", *argv]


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


def _exec_main(argv: Sequence[str]) -> int:
    if not argv:
        print("usage: python -m gcs_planner.sitl exec -- COMMAND ...", file=sys.stderr)
        return 2
    lo_up()
    os.environ[IN_NETNS_ENV] = "1"
    os.execvp(argv[0], list(argv))
    return 127  # not reached


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[:1] != ["exec"]:
        print("usage: python -m gcs_planner.sitl exec -- COMMAND ...", file=sys.stderr)
        sys.exit(2)
    args = args[1:]
    if args[:1] == ["--"]:
        args = args[1:]
    sys.exit(_exec_main(args))
