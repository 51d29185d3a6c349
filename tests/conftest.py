"""Fixtures shared by the test modules.

- `arena`: the shipped calib/arena.toml (one per module: an Arena holds arrays a test could touch).
- `sim_rig`: builds simulated rigs (`app.build_sim_world`) with a quick simulated person, so a game
  takes a few hundred simulated seconds at most; keyword arguments are SimOptions fields.

Hypothesis runs derandomized (the same examples every run, no database): a property test fails
the same way for everyone or not at all.

The long tests carry the `slow` marker (registered in pyproject.toml): `pytest -q -m "not slow"`
runs the fast subset.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest
from hypothesis import settings

from swarmplay_rt.app import Rig, SimOptions, build_sim_world
from swarmplay_rt.arena import Arena, load_arena
from swarmplay_rt.sim.human import HumanConfig

# Property tests draw the same examples on every run (CI must not turn red by chance), and keep
# no example database between runs.
settings.register_profile("repeatable", derandomize=True, database=None)
settings.load_profile("repeatable")

QUICK_PERSON = HumanConfig(think_s=(0.2, 0.4))  # seconds of thinking before each card


@pytest.fixture(scope="module")
def arena() -> Arena:
    return load_arena()


@pytest.fixture
def sim_rig() -> Callable[..., Rig]:
    def build(
        *, seed: int = 0, games: int | None = 1, human: HumanConfig = QUICK_PERSON, **options: Any
    ) -> Rig:
        return build_sim_world(SimOptions(seed=seed, games=games, human=human, **options))

    return build
