"""Scenario events of a mission (`Mission.events`) asked about by step. Pure.

The headless run, the live planner (blackouts only: the planner never reads the truth) and
the simulator (losses and pop-ups) all ask the same questions, so they agree on what
happens when.
"""

from __future__ import annotations

from collections.abc import Sequence

from swarm_common.mission import Event

__all__ = ["lost_at", "lost_step", "popup_targets", "popup_threats", "silent_at"]


def lost_at(events: Sequence[Event], step: int) -> frozenset[int]:
    """System ids lost on their way to step `step` (they never reach it)."""
    return frozenset(s for e in events if e.kind == "lost" and e.step == step for s in e.uavs)


def lost_step(events: Sequence[Event], sysid: int) -> int | None:
    """The step UAV `sysid` never reaches, or None."""
    for e in events:
        if e.kind == "lost" and sysid in e.uavs:
            return e.step
    return None


def silent_at(events: Sequence[Event], step: int) -> frozenset[int]:
    """System ids in a communication blackout at `step`."""
    return frozenset(s for e in events if e.kind == "blackout" and e.step <= step < e.until
                     for s in e.uavs)


def popup_targets(events: Sequence[Event]) -> list[Event]:
    return [e for e in events if e.kind == "target"]


def popup_threats(events: Sequence[Event]) -> list[Event]:
    return [e for e in events if e.kind == "threat"]
