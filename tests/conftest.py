"""Shared fixtures: the mission files and small missions built in memory."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from swarm_common.mission import load_mission, mission_from_dict

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = ROOT / "missions"


@pytest.fixture(scope="session")
def paper_mission():
    return load_mission(MISSIONS / "paper.yaml")


@pytest.fixture(scope="session")
def small_mission():
    return load_mission(MISSIONS / "small.yaml")


@pytest.fixture()
def small_dict():
    """The small mission as plain data, to edit in a test."""
    return copy.deepcopy(yaml.safe_load((MISSIONS / "small.yaml").read_text()))


@pytest.fixture()
def ls():
    """The simulator's small fleet in lockstep with a fake ground station."""
    from vehicle_sim.testing import Lockstep, small_mission

    return Lockstep(small_mission())


def build(data: dict, source: str = "test.yaml"):
    return mission_from_dict(data, source)
