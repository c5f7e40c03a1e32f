"""The fence upload survives what a slow host and a lossy link do to the mission protocol.

ArduPilot (`GCS_MAVLink/MissionItemProtocol.cpp`), and vehicle-sim after it, asks again for
an item it has not had after a second of its own time, answers an item out of turn (a
duplicate: the answer to a request it had already re-sent) with MISSION_ACK
MAV_MISSION_INVALID_SEQUENCE and goes on receiving, and gives an upload up after 8 s of its
time without an item (MAV_MISSION_OPERATION_CANCELLED). A planner that answers late (busy,
or starved by a loaded machine) meets both: neither is the vehicle refusing the fence.
"""

from __future__ import annotations

import dataclasses

from gcs_planner.live.protocol.fence import FenceUpload, plan_fence
from swarm_common.dialect import mavlink, new_codec
from swarm_loopback import EPOCH, run_lockstep

ML = mavlink()
FENCE = ML.MAV_MISSION_TYPE_FENCE


def _fence_msgs(data: bytes):
    return [m for m in new_codec(254, 1).parse_buffer(data) or []
            if getattr(m, "mission_type", None) == FENCE]


def _stored_everywhere(result):
    rt = result.runtime
    expected = [(it.command, it.param1, it.lat, it.lon)
                for it in plan_fence(rt.grid, rt.threats_seen)]
    return {sysid: [(i.command, i.param1, i.x, i.y) for i in v.stored[FENCE]] == expected
            for sysid, v in result.fleet.vehicles.items()}


def _duplicated_items(seq: int = 1):
    """intercept + stranger hooks that hold the planner's first MISSION_ITEM_INT `seq` of
    every fence upload until the planner sends it again (the vehicle asked again after its
    second), then deliver it right after that one: what a planner that answers late does,
    answering both requests at once."""
    uploads: dict[int, int] = {}
    held: dict[tuple[int, int], bytes] = {}
    release: list[tuple[int, bytes]] = []
    duplicated: set[tuple[int, int]] = set()

    def intercept(link: int, data: bytes) -> bool:
        for m in _fence_msgs(data):
            if m.get_type() == "MISSION_COUNT":
                uploads[m.target_system] = uploads.get(m.target_system, 0) + 1
            elif m.get_type() == "MISSION_ITEM_INT" and m.seq == seq:
                key = (m.target_system, uploads.get(m.target_system, 0))
                if key in duplicated:
                    continue
                if key not in held:
                    held[key] = data
                    return False
                release.append((m.target_system, held.pop(key)))
                duplicated.add(key)
        return True

    def stranger(now: float, fleet) -> None:
        while release:
            sysid, data = release.pop(0)
            fleet.vehicles[sysid].receive(data, now)

    return intercept, stranger, duplicated


def test_a_late_item_is_not_a_refusal(small_mission):
    """Every fence item 1 arrives twice, the late copy just after the vehicle had it: the
    vehicle answers the duplicate MAV_MISSION_INVALID_SEQUENCE and goes on; the fence is
    stored on every vehicle, every time, and the search is the same."""
    m = dataclasses.replace(small_mission, steps=16)
    intercept, stranger, duplicated = _duplicated_items()
    late = run_lockstep(m, 2, intercept=intercept, stranger=stranger)
    assert len(duplicated) >= 6, duplicated  # the first fence and the threats' of each
    assert late.runtime.threats_seen
    assert not [line for line in late.log if "fence upload" in line], late.log
    assert all(_stored_everywhere(late).values()), _stored_everywhere(late)
    assert all(f.stored is not None and f.failed is None for f in late.runtime.fences.values())
    plain = run_lockstep(m, 2)
    assert late.summary["coverage_curve"] == plain.summary["coverage_curve"]
    assert late.runtime.completed


def test_an_upload_the_vehicle_cancelled_is_sent_again(small_mission):
    """The planner's items to UAV 2 are lost for 9 s (a starved planner): the vehicle
    cancels the upload after its 8 s (MAV_MISSION_OPERATION_CANCELLED); the planner starts
    it again, and it is stored."""
    m = dataclasses.replace(small_mission, steps=4)
    window: dict[str, float] = {}
    clock = {"now": EPOCH}
    acks: list[int] = []

    def intercept(link: int, data: bytes) -> bool:
        for msg in _fence_msgs(data):
            if msg.get_type() == "MISSION_ITEM_INT" and msg.target_system == 2:
                start = window.setdefault("start", clock["now"])
                if clock["now"] - start < 9.0:
                    return False
        return True

    def stranger(now: float, fleet) -> None:
        clock["now"] = now
        acks.extend(m.type for data in fleet.vehicles[2]._out for m in _fence_msgs(data)
                    if m.get_type() == "MISSION_ACK")

    result = run_lockstep(m, 1, intercept=intercept, stranger=stranger)
    assert ML.MAV_MISSION_OPERATION_CANCELLED in acks
    assert any("UAV 2: fence upload cancelled by the vehicle "
               "(MAV_MISSION_OPERATION_CANCELLED); sending it again" in line
               for line in result.log), result.log
    assert not any("refused" in line or "given up" in line for line in result.log)
    assert all(_stored_everywhere(result).values())
    assert result.runtime.completed


def _uploader(logs, retries: int = 3):
    up = FenceUpload(sysid=1, compid=1, timeout=5.0, retries=retries, log=logs.append)
    items = plan_fence_small()
    up.want(items, 0.0)
    up.outbox.clear()
    return up, items


def plan_fence_small():
    from swarm_common.grid import GridFrame
    from vehicle_sim.testing import small_mission

    mission = small_mission()
    return plan_fence(GridFrame(mission.grid, mission.origin), {})


def _request(seq: int):
    return ML.MAVLink_mission_request_message(255, 190, seq, FENCE)


def _ack(result: int):
    return ML.MAVLink_mission_ack_message(255, 190, result, FENCE)


def test_refusals_are_named_and_only_real_ones_count():
    logs: list[str] = []
    up, items = _uploader(logs)
    # asked twice in one read (it asked again while we were late): answered once
    up.handle(_request(0), 1.0)
    up.handle(_request(0), 1.0)
    assert [m.seq for m in up.outbox] == [0]
    # a duplicate item's answer, then a stale ACCEPTED before the last item went out
    up.handle(_ack(ML.MAV_MISSION_INVALID_SEQUENCE), 1.1)
    up.handle(_ack(ML.MAV_MISSION_ACCEPTED), 1.2)
    assert up.busy and up.stored is None and up.failed is None
    for seq in range(1, len(items)):
        up.handle(_request(seq), 2.0)
    up.handle(_ack(ML.MAV_MISSION_ACCEPTED), 2.1)
    assert up.stored == items and not up.busy and logs == []
    # a real refusal is named, not numbered
    up2, _ = _uploader(logs)
    up2.handle(_ack(ML.MAV_MISSION_NO_SPACE), 1.0)
    assert up2.failed is not None and not up2.busy
    assert logs == ["UAV 1: fence upload refused (MAV_MISSION_NO_SPACE)"]
    # cancelled once too often: given up, named
    logs.clear()
    up3, _ = _uploader(logs, retries=1)
    for t in (1.0, 2.0):
        up3.handle(_request(0), t)
        up3.handle(_ack(ML.MAV_MISSION_OPERATION_CANCELLED), t + 0.1)
    assert up3.failed is not None and not up3.busy
    assert logs[-1] == ("UAV 1: fence upload cancelled by the vehicle "
                        "(MAV_MISSION_OPERATION_CANCELLED) 2 times; given up")


def test_vehicle_sim_keeps_an_upload_through_duplicates_and_strangers():
    """As ArduPilot's MissionItemProtocol: a duplicate item is answered INVALID_SEQUENCE and
    the upload goes on; another station's MISSION_COUNT or item is DENIED while ours is under
    way; our own late MISSION_COUNT starts it again."""
    from tests.test_sim_missions import download, fence_items
    from vehicle_sim.testing import GroundStation, Lockstep, small_mission

    ls = Lockstep(small_mission())
    ls.advance(4.0)
    items = fence_items(ls, 1)
    other = GroundStation(sysid=254)
    c = ls.gcs.codec

    def acks(out):
        return [m.type for m in out if m.get_type() == "MISSION_ACK"]

    def request(out):
        return [m.seq for m in out if m.get_type() == "MISSION_REQUEST"]

    out = ls.send(1, ls.gcs.pack(c.mission_count_encode(1, 1, len(items), FENCE)))
    assert request(out) == [0]
    out = ls.send(1, items[0])
    assert request(out) == [1]
    assert acks(ls.send(1, items[0])) == [ML.MAV_MISSION_INVALID_SEQUENCE]   # a duplicate
    assert acks(ls.send(1, other.pack(other.codec.mission_count_encode(
        1, 1, 2, FENCE)))) == [ML.MAV_MISSION_DENIED]                        # not the uploader
    stranger_item = other.pack(other.codec.mission_item_int_encode(
        1, 1, 1, 0, 5001, 0, 1, 4, 0, 0, 0, 0, 0, 0, FENCE))
    assert acks(ls.send(1, stranger_item)) == [ML.MAV_MISSION_DENIED]
    out = ls.send(1, items[1])
    assert request(out) == [2]                                               # still ours
    out = ls.send(1, ls.gcs.pack(c.mission_count_encode(1, 1, len(items), FENCE)))
    assert request(out) == [0]                                               # ours, again
    for seq in range(len(items)):
        out = ls.send(1, items[seq])
    assert acks(out) == [ML.MAV_MISSION_ACCEPTED]
    assert len(download(ls, 1, FENCE)) == len(items)
