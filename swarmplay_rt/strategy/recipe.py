"""The recipe of the shipped `policy.npz` (Q-learning with a curriculum), in one place.

1. 100 000 episodes against a uniformly random opponent with the paper's settings (alpha 0.2,
   gamma 0.9, epsilon 0.3): broad coverage of the table.
2. 400 000 episodes against `minimax@0.5` (a perfect player that plays a uniformly random move half
   of the time) with the visit-count learning rate max(0.0005, 1/k) for the k-th update of a pair:
   the sample average of the targets, so the values settle instead of jittering by alpha. The
   perfect half punishes every move that lets a human force a win; the random half keeps every
   reply of a human in play so each of them gets learned.
First movers alternate every episode, so the one table serves both.

Regenerate bit for bit with:

    swarmplay train --algo ql --curriculum "random:100000,minimax@0.5:400000::0.0005:visits" \
        --seed 0 --out policy.npz
"""

from __future__ import annotations

SHIPPED_ALGORITHM = "ql"
SHIPPED_CURRICULUM = "random:100000,minimax@0.5:400000::0.0005:visits"
SHIPPED_SEED = 0
SHIPPED_DTYPE = "float32"
REGENERATE_COMMAND = (
    f'swarmplay train --algo {SHIPPED_ALGORITHM} --curriculum "{SHIPPED_CURRICULUM}" '
    f"--seed {SHIPPED_SEED} --out policy.npz"
)
