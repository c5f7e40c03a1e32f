"""The project's MAVLink dialect (`acoapf.xml`: ardupilotmega plus the search messages).

`mavlink()` returns the pymavlink-generated module. It is generated with pymavlink's own
mavgen on first use (or by `python -m swarm_common.dialect`, which `make` runs) and
installed beside pymavlink's own dialects as `pymavlink.dialects.v20.acoapf`, where
`mavlogdump.py --dialect acoapf` and `mavutil.mavlink_connection(..., dialect="acoapf")`
find it. If pymavlink's folder is read-only the module goes to a cache folder instead
(our code still works; mavlogdump then needs MDEF, see the README).

`new_codec()` gives a MAVLink codec object with no file attached: bytes in through
`parse_buffer`, bytes out through `msg.pack(codec)`. This is the sans-IO core both halves
use; sockets and logs are wrapped around it elsewhere.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
import tempfile
from pathlib import Path
from types import ModuleType

__all__ = ["DIALECT", "XML_PATH", "enum_name", "install", "mavlink", "new_codec", "reset_parser",
           "write_mdef"]

DIALECT = "acoapf"
XML_PATH = Path(__file__).with_name("acoapf.xml")

_module: ModuleType | None = None


def _digest() -> str:
    return hashlib.sha256(XML_PATH.read_bytes()).hexdigest()[:16]


def _pymavlink_dir() -> Path:
    import pymavlink.dialects.v20 as v20

    return Path(v20.__file__).parent


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "acoapf-swarm" / _digest()


def _generate(out_dir: Path) -> Path:
    """Run mavgen on our XML (placed beside ardupilotmega.xml so the include resolves)."""
    from pymavlink.generator import mavgen, mavparse

    src_dir = _pymavlink_dir()
    out_dir.mkdir(parents=True, exist_ok=True)
    target_xml = src_dir / "acoapf.xml"
    if not target_xml.exists() or target_xml.read_bytes() != XML_PATH.read_bytes():
        # ardupilotmega.xml and what it includes sit in pymavlink's dialect folder.
        _atomic_write(target_xml, XML_PATH.read_bytes())
    with tempfile.TemporaryDirectory() as tmp:
        py_tmp = Path(tmp) / "acoapf.py"
        opts = mavgen.Opts(str(py_tmp), mavparse.PROTOCOL_2_0, language="Python3",
                           validate=False)
        saved = sys.stdout
        sys.stdout = open(os.devnull, "w")  # mavgen chatters
        try:
            ok = mavgen.mavgen(opts, [str(target_xml)])
        finally:
            sys.stdout.close()
            sys.stdout = saved
        if not ok:
            raise RuntimeError("mavgen failed on acoapf.xml")
        text = py_tmp.read_text() + f"\nACOAPF_XML_DIGEST = {_digest()!r}\n"
    dest = out_dir / "acoapf.py"
    _atomic_write(dest, text.encode())
    return dest


def _atomic_write(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.suffix)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def _load_from(path: Path, name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def install() -> Path:
    """Generate (if stale) and install the dialect module; return where it is."""
    global _module
    digest = _digest()
    pym = _pymavlink_dir()
    installed = pym / "acoapf.py"
    if installed.exists() and f"ACOAPF_XML_DIGEST = {digest!r}" in installed.read_text():
        return installed
    try:
        if os.access(pym, os.W_OK):
            _module = None
            sys.modules.pop("pymavlink.dialects.v20.acoapf", None)
            return _generate(pym)
    except OSError:
        pass
    cached = _cache_dir() / "acoapf.py"
    if not cached.exists():
        _generate(cached.parent)
    return cached


def _includes(xml: Path) -> list[str]:
    import re

    return re.findall(r"<include>\s*([^<\s]+)\s*</include>", xml.read_text(encoding="utf-8"))


def write_mdef(folder: str | Path) -> Path:
    """A message-definitions folder for another pymavlink: `folder/v1.0/acoapf.xml` and every
    XML it includes (ardupilotmega.xml and the rest, from this pymavlink, so the dialect is
    the one our logs were written with). With `MDEF=folder` and `MAVLINK20=1`, that
    pymavlink's tools (`mavlogdump.py --dialect acoapf`) generate the dialect on first use.
    Returns the `v1.0` folder."""
    out = Path(folder) / "v1.0"
    out.mkdir(parents=True, exist_ok=True)
    src = _pymavlink_dir()
    todo, seen = [XML_PATH], set()
    while todo:
        xml = todo.pop()
        if xml.name in seen:
            continue
        seen.add(xml.name)
        _atomic_write(out / xml.name, xml.read_bytes())
        todo.extend(src / name for name in _includes(xml))
    return out


def mavlink() -> ModuleType:
    """The generated dialect module (ardupilotmega + search messages)."""
    global _module
    if _module is not None:
        return _module
    path = install()
    if path.parent == _pymavlink_dir():
        _module = importlib.import_module("pymavlink.dialects.v20.acoapf")
    else:
        _module = _load_from(path, "acoapf_dialect")
    return _module


def enum_name(enum: str, value: int) -> str:
    """A MAVLink enum value as its name, for messages (`enum_name("MAV_MISSION_RESULT", 13)`
    is `MAV_MISSION_INVALID_SEQUENCE`); one the dialect does not know as `MAV_CMD 9999`."""
    entry = mavlink().enums.get(enum, {}).get(value)
    return entry.name if entry is not None else f"{enum} {value}"


def new_codec(src_system: int, src_component: int):
    """A MAVLink 2 codec with no file: parse with `parse_buffer`, pack with `msg.pack`."""
    mod = mavlink()
    codec = mod.MAVLink(None, srcSystem=src_system, srcComponent=src_component)
    codec.robust_parsing = True
    return codec


def reset_parser(codec) -> None:
    """Forget any partial packet: for datagram links, where a packet never spans two datagrams,
    so junk in one datagram cannot swallow the packet that starts the next."""
    codec.buf = bytearray()
    codec.buf_index = 0
    codec.expected_length = mavlink().HEADER_LEN_V1 + 2
    codec.have_prefix_error = False
