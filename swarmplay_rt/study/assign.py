"""Study mode's assignment of participants to groups: balanced (permuted) blocks, seeded.

Participants are taken in blocks of `len(groups) * block_repeats`; each block holds every group
`block_repeats` times in an order drawn from `numpy.random.default_rng([seed, block])`. So after
every complete block the groups are exactly balanced (the paper: 20 participants, 10 per group),
the next group cannot be guessed from the counts alone, and a participant's group depends only on
the seed and the participant's number: the same seed gives the same assignment in any order of
asking, and across kiosk restarts that resume the numbering.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

DEFAULT_GROUPS = ("rl", "ib")


class GroupAssignment:
    def __init__(
        self, groups: Sequence[str] = DEFAULT_GROUPS, *, seed: int = 0, block_repeats: int = 1
    ) -> None:
        if len(groups) < 1:
            raise ValueError("a study needs at least one group")
        if len(set(groups)) != len(groups):
            raise ValueError(f"groups repeat: {', '.join(groups)}")
        if block_repeats < 1:
            raise ValueError("block_repeats must be at least 1")
        self.groups = tuple(groups)
        self.seed = int(seed)
        self.block_repeats = block_repeats
        self.block_size = len(self.groups) * block_repeats
        self._block = lru_cache(maxsize=64)(self._draw_block)

    def _draw_block(self, block: int) -> tuple[str, ...]:
        rng = np.random.default_rng([self.seed, block])
        members = [g for g in self.groups for _ in range(self.block_repeats)]
        return tuple(members[i] for i in rng.permutation(len(members)))

    def group_of(self, participant: int) -> str:
        """The group of participant number `participant` (0-based)."""
        if participant < 0:
            raise ValueError("participant numbers start at 0")
        block, place = divmod(participant, self.block_size)
        return self._block(block)[place]

    def first(self, participants: int) -> list[str]:
        """The groups of participants 0 .. participants-1."""
        return [self.group_of(p) for p in range(participants)]
