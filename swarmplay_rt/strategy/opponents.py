"""Training opponents: parsing of opponent specifications and fast move functions.

An opponent move function maps a board code in the opponent's own view (its pieces digit 1, the
learner's digit 2, as the TD episode loop keeps the board for the side to move) to a cell index
0..8, and must be called only on boards where the game is not over. Perfect play and Improved
Basic choose the same cell in either view (their rules are symmetric in the roles; a test checks
it on every board), so this is the opponent of the paper playing O.

Specification grammar (used by `swarmplay train --opponent` and curricula):

    mixture := term ("+" term)*         one term is drawn per episode, by weight
    term    := name ["@" sloppiness] ["*" weight]
    name    := "random" | "ib" | "minimax" | "self"

`name@p` plays a uniformly random move with probability p instead of its own (e.g. `minimax@0.3`,
a perfect player that blunders 30% of the time). `self` is self-play: the learner plays both sides
with the shared table and both sides learn. Examples: `random`, `minimax@0.5`,
`random*0.5+minimax*0.5`.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass

from swarmplay_rt.errors import InputError
from swarmplay_rt.game import board as b
from swarmplay_rt.strategy.improved_basic import ImprovedBasic
from swarmplay_rt.strategy.minimax import BEST_INDEX_LIST

OPPONENT_NAMES = ("random", "ib", "minimax", "self")
MoveFunction = Callable[[int], int]


@dataclass(frozen=True)
class OpponentTerm:
    name: str
    sloppiness: float = 0.0
    weight: float = 1.0

    def spec(self) -> str:
        text = self.name
        if self.sloppiness:
            text += f"@{self.sloppiness:g}"
        return text


@dataclass(frozen=True)
class OpponentMix:
    terms: tuple[OpponentTerm, ...]

    @property
    def is_self_play(self) -> bool:
        return any(t.name == "self" for t in self.terms)

    def spec(self) -> str:
        if len(self.terms) == 1:
            return self.terms[0].spec()
        return "+".join(f"{t.spec()}*{t.weight:g}" for t in self.terms)


def parse_opponent(spec: str) -> OpponentMix:
    """Parse an opponent specification; raise InputError with the reason if it is malformed."""
    terms = []
    text = spec.strip()
    if not text:
        raise InputError("empty opponent specification")
    for part in text.split("+"):
        raw = part.strip()
        weight = 1.0
        sloppiness = 0.0
        try:
            if "*" in raw:
                raw, weight_text = raw.split("*", 1)
                weight = float(weight_text)
            if "@" in raw:
                raw, slop_text = raw.split("@", 1)
                sloppiness = float(slop_text)
        except ValueError as exc:
            raise InputError(f"opponent '{part}': a weight or sloppiness is not a number") from exc
        name = raw.strip()
        if name not in OPPONENT_NAMES:
            raise InputError(f"opponent '{name}' is not one of {', '.join(OPPONENT_NAMES)}")
        if not 0.0 <= sloppiness <= 1.0:
            raise InputError(f"opponent '{part}': sloppiness must be in 0..1")
        if not weight > 0.0:
            raise InputError(f"opponent '{part}': weight must be positive")
        terms.append(OpponentTerm(name=name, sloppiness=sloppiness, weight=weight))
    mix = OpponentMix(terms=tuple(terms))
    if mix.is_self_play and len(terms) > 1:
        raise InputError("'self' cannot be mixed with other opponents (use a curriculum phase)")
    return mix


def make_move_function(term: OpponentTerm, rng: random.Random, seed: int) -> MoveFunction | None:
    """A fast move function (code in the mover's view -> index 0..8); None for self-play."""
    legal = b.LEGAL_INDICES
    rnd = rng.random
    if term.name == "self":
        return None
    if term.name == "random":

        def random_move(code: int) -> int:
            acts = legal[code]
            return acts[int(rnd() * len(acts))]

        base: MoveFunction = random_move
    elif term.name == "minimax":
        best = BEST_INDEX_LIST[b.DRONE]
        base = best.__getitem__
    else:
        ib = ImprovedBasic(seed=seed)

        def ib_move(code: int) -> int:
            return ib.choose(code, b.DRONE) - 1

        base = ib_move
    slop = term.sloppiness
    if slop <= 0.0:
        return base

    def sloppy_move(code: int) -> int:
        if rnd() < slop:
            acts = legal[code]
            return acts[int(rnd() * len(acts))]
        return base(code)

    return sloppy_move
