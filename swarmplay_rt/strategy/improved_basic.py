"""Improved Basic (IB): the paper's Algorithm 1, a deliberately fallible rule-based player.

Where Algorithm 1 leaves a choice open, this module makes one; each is an interpretation, named in
docs/STRATEGY.md beside the paper's line it reads:
- I1 the opening ("making the first move (50 %)" names no cell): the centre, cell 5;
- I2 "play to make 2 in a row" when no such cell exists: the strategic move, centre, else a corner,
  else any free cell;
- I3 several candidate cells for a rule: drawn uniformly;
- I4 the random factor ("a 50 % chance of a random move in the human winning scenario"): read as
  the 50 % random branches the algorithm lists (develop, opening), the block always played
  (`random_factor="develop"`, the default); the other reading, `random_factor="block"`, also plays
  a random free cell instead of the block half of the time when the person can win next move.

On each move, for the player `p` to move:
1. Win: if a line holds two of p's pieces and an empty cell, play that cell (several: one at random).
2. Block: else if a line holds two of the opponent's pieces and an empty cell, play it (several: one
   at random); with `random_factor="block"`, half of the time a uniformly random free cell instead.
3. Else, with probability 1/2 play to make two in a row: an empty cell of a line that holds exactly
   one of p's pieces and no opponent piece (several: one at random); when no such cell exists
   (p has no piece yet, or every line of p is blocked) the strategic move is played instead.
   With the other probability 1/2 play a uniformly random free cell.
4. Opening (p's first move, the board is empty): probability 1/2 the strategic opening (the centre,
   cell 5), probability 1/2 a uniformly random free cell.
The strategic move is the centre if free, else a random free corner, else a random free cell.

The choice between the halves and among candidates uses the seeded generator passed in; every free
cell, cell 1 included, can be drawn. `distribution` gives the exact move probabilities (for the
exact evaluation in `evaluate`).
"""

from __future__ import annotations

import random
from functools import lru_cache

from swarmplay_rt.errors import InputError
from swarmplay_rt.game import board as b

STRATEGIC_OPENING = 5
RANDOM_FACTORS = ("develop", "block")
CORNERS = (1, 3, 7, 9)
_LINES0 = tuple(tuple(c - 1 for c in line) for line in b.LINES)


def _digit(player: int) -> int:
    return 1 if player == b.DRONE else 2


def completing_cells(code: int, player: int) -> tuple[int, ...]:
    """Empty cells (1..9, ascending) that complete a line of `player`."""
    digits = b.DIGITS[code].tolist()
    mine = _digit(player)
    found: set[int] = set()
    for line in _LINES0:
        values = [digits[i] for i in line]
        if values.count(mine) == 2 and values.count(0) == 1:
            found.add(line[values.index(0)] + 1)
    return tuple(sorted(found))


def two_in_a_row_cells(code: int, player: int) -> tuple[int, ...]:
    """Empty cells that give `player` two in an otherwise empty line."""
    digits = b.DIGITS[code].tolist()
    mine = _digit(player)
    found: set[int] = set()
    for line in _LINES0:
        values = [digits[i] for i in line]
        if values.count(mine) == 1 and values.count(0) == 2:
            found.update(i + 1 for i in line if digits[i] == 0)
    return tuple(sorted(found))


def strategic_cells(code: int) -> tuple[int, ...]:
    """Centre if free, else the free corners, else every free cell."""
    free = b.legal_cells(code)
    if STRATEGIC_OPENING in free:
        return (STRATEGIC_OPENING,)
    corners = tuple(c for c in CORNERS if c in free)
    return corners or free


_RULE_CACHE_SIZE: int = 4 * b.N_CODES  # every board, for either player and both readings


@lru_cache(maxsize=_RULE_CACHE_SIZE)
def rule_distribution(
    code: int, player: int, random_factor: str = "develop"
) -> tuple[str, tuple[tuple[tuple[int, ...], float], ...]]:
    """(rule name, ((candidate cells drawn uniformly, probability of that branch), ...)), memoised.
    `random_factor`: the reading of the paper's random factor (module doc, I4)."""
    free = b.legal_cells(code)
    if not free:
        raise ValueError(f"no move on a finished board ({b.format_board(code)})")
    own_pieces = int(b.COUNT_DRONE[code] if player == b.DRONE else b.COUNT_HUMAN[code])
    if own_pieces == 0 and len(free) == b.N_CELLS:
        return "opening", (((STRATEGIC_OPENING,), 0.5), (free, 0.5))
    win = completing_cells(code, player)
    if win:
        return "win", ((win, 1.0),)
    block = completing_cells(code, -player)
    if block:
        if random_factor == "block":
            return "block", ((block, 0.5), (free, 0.5))
        return "block", ((block, 1.0),)
    two = two_in_a_row_cells(code, player) or strategic_cells(code)
    return "develop", ((two, 0.5), (free, 0.5))


class ImprovedBasic:
    """The paper's Improved Basic player for either side, seeded."""

    name = "ib"

    def __init__(self, seed: int = 0, *, random_factor: str = "develop") -> None:
        if random_factor not in RANDOM_FACTORS:
            raise InputError(f"IB random factor '{random_factor}' is not one of {', '.join(RANDOM_FACTORS)}")
        self._rng = random.Random(seed)
        self.random_factor = random_factor
        self.last_rule = ""

    def choose(self, code: int, player: int) -> int:
        rule, branches = rule_distribution(code, player, self.random_factor)
        self.last_rule = rule
        if len(branches) == 1:
            cells = branches[0][0]
        else:
            cells = branches[0][0] if self._rng.random() < branches[0][1] else branches[1][0]
        cell: int = cells[self._rng.randrange(len(cells))]
        return cell

    def distribution(self, code: int, player: int) -> list[tuple[int, float]]:
        _, branches = rule_distribution(code, player, self.random_factor)
        probs: dict[int, float] = {}
        for cells, weight in branches:
            for cell in cells:
                probs[cell] = probs.get(cell, 0.0) + weight / len(cells)
        return sorted(probs.items())

    def observe_game(self, outcome: str) -> None:
        return None
