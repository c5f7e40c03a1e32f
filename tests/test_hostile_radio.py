"""A hostile radio against a signed swarm, in lockstep: forged bursts meant to turn signing
against us, a planner falling silent while a stranger poses as it, forged scans.

- 256 packets with a bad signature and the largest timestamp, one per link id, posing as a
  vehicle (to the planner), as the planner (to a vehicle, to a payload) or as a payload:
  refused, and not one real packet after them is (pymavlink's own check stored the forged
  timestamp before it looked at the signature, so every real packet looked replayed);
- with signing on only signed heartbeats hold off a vehicle's GCS failsafe;
- a SEARCH_SCAN posing as UAV 1's payload from another link or address changes nothing.

Each attack's run is compared with the same run without it: the same decisions.
"""

from __future__ import annotations

import dataclasses

import pytest

from gcs_planner.live.protocol.vehicle import State
from swarm_common import signing
from swarm_common.dialect import mavlink, new_codec
from swarm_loopback import EPOCH, run_lockstep

ML = mavlink()
KEY = bytes(range(32))
WRONG = bytes(32 * [7])
LARGEST = 2**48 - 1  # the largest 48-bit signing timestamp
GCS = (255, ML.MAV_COMP_ID_MISSIONPLANNER)


def _burst(sysid: int, compid: int, mav_type: int) -> list[bytes]:
    """256 heartbeats as (sysid, compid), one per link id, with the largest timestamp and a
    signature made with a wrong key."""
    codec = new_codec(sysid, compid)
    signing.enable(codec, WRONG, link_id=0, now=EPOCH)
    out = []
    for link_id in range(256):
        codec.signing.link_id = link_id
        codec.signing.timestamp = LARGEST
        out.append(codec.heartbeat_encode(mav_type, ML.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4,
                                          3).pack(codec))
    return out


def _at(when: float, act):
    """A stranger that does `act(now, fleet)` once, `when` s into the run."""
    done = {"at": None}

    def stranger(now: float, fleet) -> None:
        if done["at"] is None and now - EPOCH >= when:
            done["at"] = now
            act(now, fleet)

    return stranger, done


def _same_decisions(live, clean) -> None:
    assert live.runtime.completed
    assert live.record.paths() == clean.record.paths()
    assert {s: v.rules for s, v in live.record.vehicles.items()} == \
        {s: v.rules for s, v in clean.record.vehicles.items()}
    for key in ("decisions", "coverage_curve", "confirmed_cells"):
        assert live.summary[key] == clean.summary[key], key


@pytest.fixture(scope="module")
def mission(small_mission):
    return dataclasses.replace(small_mission, steps=15)  # long enough for every attack


@pytest.fixture(scope="module")
def clean_signed(mission):
    return run_lockstep(mission, 1, signing_key=KEY, vehicle_key=KEY)


@pytest.fixture(scope="module")
def clean(small_mission):
    return run_lockstep(small_mission, 1)


def test_a_forged_burst_as_a_vehicle_costs_the_planner_none_of_its_packets(mission, clean_signed):
    """As UAV 2, on UAV 2's link, 60 s in: the 256 are dropped, nothing else is."""
    def act(now, fleet):
        fleet.vehicles[2]._out.extend(_burst(2, 1, ML.MAV_TYPE_QUADROTOR))

    stranger, done = _at(60.0, act)
    live = run_lockstep(mission, 1, signing_key=KEY, vehicle_key=KEY, stranger=stranger)
    assert done["at"] is not None
    assert live.runtime.links[1].refused == 256  # the forged ones: 0 real packets dropped
    assert live.runtime.refused_packets == 256
    assert live.runtime.vehicles[2].state is State.DONE
    _same_decisions(live, clean_signed)


def test_a_forged_burst_as_the_planner_costs_a_vehicle_none_of_its_packets(mission, clean_signed):
    """As the planner (255, 190) to vehicle 3, 60 s in: the vehicle refuses the 256 and
    keeps taking the planner's packets (on main it refused them all and flew home)."""
    def act(now, fleet):
        for data in _burst(*GCS, ML.MAV_TYPE_GCS):
            fleet.vehicles[3].receive(data, now)

    stranger, done = _at(60.0, act)
    live = run_lockstep(mission, 1, signing_key=KEY, vehicle_key=KEY, stranger=stranger)
    assert done["at"] is not None
    assert {s: v.refused_unsigned for s, v in live.fleet.vehicles.items()} == \
        {1: 0, 2: 0, 3: 256}
    assert not live.fleet.vehicles[3].vehicle.failsafe_gcs
    assert live.runtime.refused_packets == 0
    _same_decisions(live, clean_signed)


def test_a_forged_burst_against_the_payload_both_ways(mission):
    """ArduCopters with search payloads, signed: 60 s in, 256 forged as the planner to UAV 2's
    payload, and 256 forged as that payload (2, 100) to the planner. Each side drops the
    256 and nothing else; the search makes the decisions of the run without them."""
    from vehicle_sim.payload import Payload

    clean = run_lockstep(mission, 1, signing_key=KEY, vehicle_key=KEY, payload_drop=0.0)
    payload = Payload(mission, 2, seed=1, signing_key=KEY, now=EPOCH)

    def act(now, fleet):
        for data in _burst(*GCS, ML.MAV_TYPE_GCS):
            payload.from_gcs(data)
        payload.to_gcs.extend(_burst(2, payload.compid, ML.MAV_TYPE_CAMERA))

    stranger, done = _at(60.0, act)
    live = run_lockstep(mission, 1, signing_key=KEY, vehicle_key=KEY, payload_drop=0.0,
                        payloads={2: payload}, stranger=stranger)
    assert done["at"] is not None and live.payloads[2] is payload
    assert payload.refused_unsigned == 256
    assert payload.scans_taken == clean.payloads[2].scans_taken
    assert live.runtime.links[1].refused == 256
    assert live.runtime.refused_packets == 256
    _same_decisions(live, clean)


def test_only_signed_heartbeats_hold_off_the_failsafe_of_a_signed_vehicle(mission):
    """Vehicle 1 signed, flying the search. 60 s in, the forged burst as the planner: the
    planner's signed heartbeats still hold the failsafe off. From 120 s on the planner is
    not heard by vehicle 1 and a stranger sends unsigned GCS heartbeats as the planner
    (system 255) every second: they are dropped, and the GCS failsafe comes one
    FS_GCS_TIMEOUT after the planner's last packet, as on ArduPilot."""
    silent_from = 120.0
    seen = {"failsafe": None, "unsigned": 0, "burst": False}
    unsigned = new_codec(*GCS)
    beat = unsigned.heartbeat_encode(ML.MAV_TYPE_GCS, ML.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)
    last_second = {"k": None}

    def stranger(now, fleet):
        v = fleet.vehicles[1]
        t = now - EPOCH
        if t >= 60.0 and not seen["burst"]:
            seen["burst"] = True
            for data in _burst(*GCS, ML.MAV_TYPE_GCS):
                v.receive(data, now)
        if t >= silent_from and int(t) != last_second["k"]:
            last_second["k"] = int(t)
            v.receive(beat.pack(unsigned), now)
            seen["unsigned"] += 1
        if seen["failsafe"] is None and v.vehicle.failsafe_gcs:
            seen["failsafe"] = t

    def intercept(link: int, data: bytes) -> bool:
        return link != 0 or now_of["t"] < silent_from  # nothing from the planner to UAV 1

    now_of = {"t": 0.0}

    def timed(now, fleet):
        now_of["t"] = now - EPOCH
        stranger(now, fleet)

    live = run_lockstep(mission, 1, signing_key=KEY, vehicle_key=KEY, stranger=timed,
                        intercept=intercept, max_sim_seconds=200.0)
    v1 = live.fleet.vehicles[1]
    timeout = v1.params["FS_GCS_TIMEOUT"]
    assert seen["burst"] and seen["unsigned"] >= timeout + 2
    assert v1.refused_unsigned == 256 + seen["unsigned"]
    assert seen["failsafe"] is not None
    # the planner's last heartbeat came within the second before it fell silent
    assert silent_from - 1.0 + timeout <= seen["failsafe"] <= silent_from + timeout + 0.5
    assert v1.vehicle.mode == 6  # RTL, the failsafe's action the planner set
    assert live.fleet.vehicles[2].vehicle.failsafe_gcs is False


def _forged_scan(cell: tuple[int, int], seq: int) -> bytes:
    """A SEARCH_SCAN as UAV 1's payload (1, 100) of `cell` with a detection at every offset
    the message holds."""
    codec = new_codec(1, ML.MAV_COMP_ID_CAMERA)
    dx = [d % 5 - 2 for d in range(25)] + [0] * 15
    dy = [d // 5 - 2 for d in range(25)] + [0] * 15
    return codec.search_scan_encode(0, seq, cell[0], cell[1], 0, 0, 300.0, 0, 1, 25, dx, dy,
                                    0).pack(codec)


@pytest.mark.parametrize("link, source", [(1, None), (0, ("192.0.2.66", 14550))],
                         ids=["another link", "another address"])
def test_a_forged_scan_from_another_source_changes_no_decision(small_mission, clean, link,
                                                               source):
    """Unsigned, 100 s into the search: forged SEARCH_SCANs as UAV 1's payload of the cell
    UAV 1 is bound for, each before its own scan of it, with a larger scan_seq and
    detections all round, from UAV 2's link or from another address on UAV 1's own.
    Reported once, ignored: the same decisions over the whole search (taken, the forgeries
    turn UAV 1 elsewhere from step 27 on)."""
    held: dict = {}
    sent = {"n": 0, "targets": set()}

    def stranger(now, fleet):
        rt = held["rt"]
        slot = rt.search.slots[1]
        if now - EPOCH < 100.0 or sent["n"] >= 5 or slot.scan is not None \
                or slot.target in sent["targets"]:
            return
        sent["n"] += 1  # once for each of five targets, before UAV 1's own scan of it
        sent["targets"].add(slot.target)
        rt.receive(link, _forged_scan(slot.target, slot.last_seq + 100), now, source)

    live = run_lockstep(small_mission, 1, stranger=stranger,
                        prepare=lambda rt: held.setdefault("rt", rt))
    assert sent["n"] == 5
    reports = [line for line in live.log if "SEARCH_SCAN from a second source" in line]
    assert len(reports) == 1 and reports[0].startswith("UAV 1:")
    assert live.runtime.second_sources[1] == 5
    assert live.runtime.scan_source[1] == clean.runtime.scan_source[1]
    _same_decisions(live, clean)
