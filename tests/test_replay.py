"""Replaying mission logs: the same summary as the live run, re-decisions, torn and foreign
logs, re-emission to another ground station."""

from __future__ import annotations

import dataclasses
import json
import os
import socket
import struct
import subprocess
import sys

import numpy as np
import pytest
import yaml

from gcs_planner.offline.redecide import redecide
from gcs_planner.offline.replay import read_log, record_of, tracks_xy
from gcs_planner.offline.tlog import TlogWriter
from gcs_planner.report.summary import summarize
from swarm_common.mission import dump_mission, mission_to_dict
from swarm_loopback import run_lockstep


@pytest.fixture(scope="module")
def flown(small_mission, tmp_path_factory):
    """A loopback mission with its tlog, mission file and live summary."""
    d = tmp_path_factory.mktemp("flown")
    writer = TlogWriter(d / "mission.tlog")
    live = run_lockstep(small_mission, 2, on_traffic=writer.write)
    writer.close()
    dump_mission(small_mission, d / "mission.yaml")
    (d / "live.json").write_text(json.dumps(live.summary))
    return d, live


def cli(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "gcs_planner.cli", *args],
                          capture_output=True, text=True, timeout=timeout)


def test_replay_gives_the_live_summary_field_by_field(flown, tmp_path):
    d, live = flown
    out = tmp_path / "replay.json"
    p = cli("replay", str(d / "mission.tlog"), "--mission", str(d / "mission.yaml"),
            "--json", str(out), "--plot", str(tmp_path / "replay.png"))
    assert p.returncode == 0, p.stderr
    replayed = json.loads(out.read_text())
    expected = json.loads((d / "live.json").read_text())
    assert replayed.keys() == expected.keys()
    for key in expected:
        assert replayed[key] == expected[key], key
    assert (tmp_path / "replay.png").exists() and (tmp_path / "replay_coverage.png").exists()
    assert "GUIDED" in p.stdout and "RTL" in p.stdout  # mode changes per vehicle


def test_replay_without_the_mission_still_rebuilds_tracks_and_coverage(flown):
    d, live = flown
    tl = read_log(d / "mission.tlog")
    s = summarize(record_of(tl), None, tracks=tracks_xy(tl))
    assert s["coverage_curve"] == live.summary["coverage_curve"]
    assert s["targets_found"] is None  # no truth without the mission file


def test_redecide_agrees_and_finds_a_changed_parameter(flown, tmp_path, small_mission):
    d, _ = flown
    tl = read_log(d / "mission.tlog")
    ok = redecide(tl, small_mission)
    assert ok.divergence is None and ok.decisions == 3 * small_mission.steps
    p = cli("replay", str(d / "mission.tlog"), "--mission", str(d / "mission.yaml"),
            "--redecide")
    assert p.returncode == 0 and f"all {ok.decisions} decisions agree" in p.stdout
    assert small_mission.method == "sweep"  # the default method flew the log
    changed = mission_to_dict(small_mission)
    changed["sweep"]["lane_margin"] = 1  # moves the zig-zag's lanes
    path = tmp_path / "changed.yaml"
    path.write_text(yaml.safe_dump(changed))
    # another mission than the one flown: refused, unless forced (then it diverges)
    assert cli("replay", str(d / "mission.tlog"), "--mission", str(path)).returncode == 2
    p = cli("replay", str(d / "mission.tlog"), "--mission", str(path), "--redecide", "--force")
    assert p.returncode == 1
    div = redecide(tl, dataclasses.replace(small_mission, sweep=dataclasses.replace(
        small_mission.sweep, lane_margin=1))).divergence
    assert div is not None and div.expected != div.logged
    assert f"first divergence: UAV {div.sysid} at step {div.step}" in p.stdout


@pytest.mark.parametrize("seed", range(6))
def test_a_log_cut_at_a_random_byte_replays_up_to_its_last_record(flown, tmp_path, seed):
    d, _ = flown
    data = (d / "mission.tlog").read_bytes()
    cut = int(np.random.default_rng(seed).integers(200, len(data) - 1))
    path = tmp_path / "cut.tlog"
    path.write_bytes(data[:cut])
    p = cli("replay", str(path), "--mission", str(d / "mission.yaml"), "--json",
            str(tmp_path / "cut.json"))
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    tl = read_log(path)
    if tl.warnings:
        assert "after its last whole record" in p.stderr


@pytest.mark.parametrize("content", [os.urandom(50000), b"", b"hello world\n" * 100,
                                     struct.pack(">Q", 5) * 100])
def test_a_file_that_is_not_a_tlog_is_rejected_with_exit_2(tmp_path, content):
    path = tmp_path / "random.bin"
    path.write_bytes(content)
    p = cli("replay", str(path))
    assert p.returncode == 2, p.stdout + p.stderr
    assert "not a MAVLink tlog" in p.stderr or "empty file" in p.stderr
    assert "Traceback" not in p.stderr


def test_missing_log_is_exit_2(tmp_path):
    p = cli("replay", str(tmp_path / "nope.tlog"))
    assert p.returncode == 2 and "cannot read" in p.stderr


def test_mavlogdump_decodes_every_message(flown):
    d, _ = flown
    tool = os.path.join(os.path.dirname(sys.executable), "mavlogdump.py")
    p = subprocess.run([sys.executable, tool, "--dialect", "acoapf", str(d / "mission.tlog")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    kinds = {line.split()[2] for line in p.stdout.splitlines() if len(line.split()) > 2}
    assert {"SEARCH_SCAN", "SEARCH_DECISION", "SEARCH_MISSION", "SEARCH_TARGET",
            "HEARTBEAT", "SET_POSITION_TARGET_LOCAL_NED"} <= kinds
    assert "BAD_DATA" not in kinds


def test_a_log_written_by_pymavlink_mavlogfile_replays(flown, tmp_path, small_mission):
    """Another tool's log of the vehicles' traffic alone: tracks and coverage at least."""
    from pymavlink import mavutil

    d, live = flown
    tl = read_log(d / "mission.tlog")
    src = mavutil.mavlogfile(str(d / "mission.tlog"))
    src.first_byte = False
    from gcs_planner.offline.replay import _open

    reader = _open(d / "mission.tlog")
    out = mavutil.mavlogfile(str(tmp_path / "other.tlog"), write=True)
    while (msg := reader.recv_msg()) is not None:
        if msg.get_srcSystem() != 255 and msg.get_type() != "BAD_DATA":
            out.write(struct.pack(">Q", int(msg._timestamp * 1e6)) + msg.get_msgbuf())
    out.close()
    p = cli("replay", str(tmp_path / "other.tlog"), "--mission", str(d / "mission.yaml"),
            "--json", str(tmp_path / "other.json"))
    assert p.returncode == 0, p.stderr
    s = json.loads((tmp_path / "other.json").read_text())
    assert "no decision journal" in p.stdout
    # every scan taken by the vehicles counts, so coverage is at least the live run's
    assert s["coverage"] >= live.summary["coverage"] - 1e-12
    assert s["flight"]["flown_distance_km"] == pytest.approx(
        live.summary["flight"]["flown_distance_km"])
    assert len(tl.tracks) == 3


def test_replay_out_re_emits_vehicle_traffic_at_the_asked_pace(flown):
    d, _ = flown
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.2)
    port = sock.getsockname()[1]
    tl = read_log(d / "mission.tlog")
    span = tl.last_t - tl.first_t
    speed = span / 3.0  # the whole log in about three seconds
    proc = subprocess.Popen([sys.executable, "-m", "gcs_planner.cli", "replay",
                             str(d / "mission.tlog"), "--out", f"udpout:127.0.0.1:{port}",
                             "--speed", str(speed)], stdout=subprocess.PIPE, text=True)
    from swarm_common.dialect import new_codec

    codec = new_codec(255, 0)
    kinds: dict[str, int] = {}
    try:
        import time

        start = time.monotonic()
        while proc.poll() is None or time.monotonic() - start < 1.0:
            try:
                data = sock.recv(65535)
            except TimeoutError:
                if proc.poll() is not None:
                    break
                continue
            for msg in codec.parse_buffer(data) or []:
                kinds[msg.get_type()] = kinds.get(msg.get_type(), 0) + 1
        elapsed = time.monotonic() - start
        out, _ = proc.communicate(timeout=30)
    finally:
        sock.close()
    assert proc.returncode == 0
    assert kinds.get("HEARTBEAT", 0) > 100 and kinds.get("SEARCH_SCAN", 0) > 100
    assert "SEARCH_DECISION" not in kinds  # the ground station's own traffic is not re-sent
    assert 2.0 < elapsed < 20.0


def test_a_damaged_region_is_reported_and_zeros_are_skipped(flown, tmp_path):
    """4 KiB of noise in the middle: reported with its place, size and the records lost;
    a log followed by 16 MiB of zeros replays every record, the zeros skipped at once."""
    d, _ = flown
    data = (d / "mission.tlog").read_bytes()
    clean = read_log(d / "mission.tlog")
    mid = len(data) // 2
    damaged = tmp_path / "damaged.tlog"
    damaged.write_bytes(data[:mid] + np.random.default_rng(3).bytes(4096) + data[mid + 4096:])
    p = cli("replay", str(damaged))
    assert p.returncode == 0, p.stderr
    assert "damaged from byte" in p.stderr and "bytes skipped, about" in p.stderr
    tl = read_log(damaged)
    lost = clean.messages - tl.messages
    (warning,) = [w for w in tl.warnings if "damaged" in w]
    said = int(warning.split("about ")[1].split(" records")[0])
    assert lost > 0 and abs(said - lost) <= max(3, lost // 2)
    padded = tmp_path / "padded.tlog"
    with open(padded, "wb") as f:
        f.write(data)
        f.write(bytes(16 * 1024 * 1024))
    seen = []
    tl = read_log(padded, progress=lambda done, size: seen.append(done))
    assert tl.messages == clean.messages
    assert any("after its last whole record" in w for w in tl.warnings)
    assert seen and seen[-1] == os.path.getsize(padded)


def _pymavlink_records(path):
    """pymavlink mavlogfile's good records (the reference): (time, frame) in order."""
    from gcs_planner.offline.replay import _open
    from gcs_planner.offline.tlog import PLAUSIBLE

    reader, out = _open(path), []
    try:
        while (msg := reader.recv_msg()) is not None:
            if msg.get_type() != "BAD_DATA" and PLAUSIBLE[0] <= msg._timestamp <= PLAUSIBLE[1]:
                out.append((msg._timestamp, bytes(msg.get_msgbuf())))
    finally:
        reader.close()
    return out


def _record_end(path, near: int) -> int:
    """The end of the last record of the log at `path` that ends at or before byte `near`."""
    from gcs_planner.offline.tlog import TlogReader

    end = 0
    for rec in TlogReader(path):
        if end + 8 + len(rec.frame) > near:
            return end
        end += 8 + len(rec.frame)
    return end


def _fast_records(path, **kwargs):
    from gcs_planner.offline.tlog import TlogReader

    reader = TlogReader(path, **kwargs)
    return [(r.time, r.frame) for r in reader], reader


@pytest.mark.parametrize("damage", ["none", "noise", "noise2", "zeros", "zero tail", "cut"])
def test_the_fast_reader_gives_pymavlinks_records(flown, tmp_path, damage):
    """TlogReader finds exactly the records pymavlink's own reader does, in a whole log,
    around a damaged region (noise or zeros) in its middle, before a zero tail and in a log
    cut mid-record; and it says where the damage was."""
    d, _ = flown
    data = (d / "mission.tlog").read_bytes()
    if damage != "none":  # pymavlink's reader is slow: a part of the log is enough
        data = data[:_record_end(d / "mission.tlog", 300_000)]
    mid = len(data) // 2
    if damage.startswith("noise"):
        rng = np.random.default_rng(3 if damage == "noise" else 11)
        data = data[:mid] + rng.bytes(4096) + data[mid + 4096:]
    elif damage == "zeros":
        data = data[:mid] + bytes(20_000) + data[mid:]
    elif damage == "zero tail":
        data = data + bytes(64 * 1024)
    elif damage == "cut":
        data = data[:mid]
    path = tmp_path / "log.tlog"
    path.write_bytes(data)
    fast, reader = _fast_records(path)
    slow = _pymavlink_records(path)
    assert len(fast) > 1000 and fast == slow
    assert reader.records == len(fast)
    assert reader.first_t == fast[0][0] and reader.last_t == fast[-1][0]
    if damage in ("none", "zero tail", "cut"):
        assert reader.damage == []
    else:
        ((start, end),) = reader.damage
        assert start <= mid and end >= mid + (20_000 if damage == "zeros" else 4096) - 300
    if damage == "cut":
        assert len(data) - 300 < reader.good_end <= len(data)
    else:
        assert reader.good_end == len(data) - (64 * 1024 if damage == "zero tail" else 0)


def test_the_fast_reader_keeps_every_record_that_bit_flips_spared(flown, tmp_path):
    """Thirty flipped bits: every record whose frame is intact is found (pymavlink's reader
    can lose some after a bad length), and nothing pymavlink finds is missed."""
    from gcs_planner.offline.tlog import PLAUSIBLE, TlogReader

    d, _ = flown
    data = (d / "mission.tlog").read_bytes()[:_record_end(d / "mission.tlog", 300_000)]
    bounds, o = [], 0
    for rec in TlogReader(d / "mission.tlog"):
        if o >= len(data):
            break
        bounds.append((o, o + 8 + len(rec.frame)))
        o += 8 + len(rec.frame)
    rng = np.random.default_rng(5)
    flips = sorted({int(i) for i in rng.integers(0, len(data), 30)})
    broken = bytearray(data)
    for i in flips:
        broken[i] ^= 1 << int(rng.integers(0, 8))
    path = tmp_path / "flipped.tlog"
    path.write_bytes(bytes(broken))
    fast, _ = _fast_records(path)
    intact = [(int.from_bytes(broken[s:s + 8], "big") * 1e-6, bytes(broken[s + 8:e]))
              for s, e in bounds if not any(s + 8 <= i < e for i in flips)]
    intact = [(t, f) for t, f in intact if PLAUSIBLE[0] <= t <= PLAUSIBLE[1]]  # a flipped
    assert len(intact) > 5000 and set(intact) <= set(fast)  # time is no record either
    assert set(_pymavlink_records(path)) <= set(fast)


def test_the_fast_reader_hands_back_only_the_types_asked_for(flown):
    from gcs_planner.offline.tlog import TlogReader
    from swarm_common.dialect import mavlink

    d, _ = flown
    every = list(TlogReader(d / "mission.tlog"))
    scans = mavlink().MAVLINK_MSG_ID_SEARCH_SCAN
    reader = TlogReader(d / "mission.tlog", types={scans})
    assert list(reader) == [r for r in every if r.msgid == scans]
    assert reader.records == len(every) == every[-1].index
