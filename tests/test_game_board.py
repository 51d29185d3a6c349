"""Rules of the board: codes, legality, winners, validation, symmetries."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmplay_rt.errors import InputError
from swarmplay_rt.game import board as b


def _winner_by_hand(values: list[int]) -> int:
    for line in b.LINES:
        total = sum(values[c - 1] for c in line)
        if total in (3, -3):
            return total // 3
    return 0


@st.composite
def games(draw: st.DrawFn) -> tuple[str, list[int], list[int]]:
    """A random legal game: (first mover, cells played in order, codes after each move)."""
    first = draw(st.sampled_from(["drones", "human"]))
    player = 1 if first == "drones" else -1
    code = 0
    moves: list[int] = []
    codes = [0]
    while not b.is_over(code):
        cell = draw(st.sampled_from(b.legal_cells(code)))
        code = b.play(code, cell, player)
        moves.append(cell)
        codes.append(code)
        player = -player
    return first, moves, codes


def test_table_sizes_and_empty_board() -> None:
    assert b.N_CODES == 19683
    assert b.LEGAL_MASK.shape == (19683, 9)
    assert b.legal_cells(0) == tuple(range(1, 10))
    assert b.outcome(0) is None
    assert b.REACHABLE_DRONES_FIRST.sum() == 5478
    assert b.REACHABLE_HUMAN_FIRST.sum() == 5478
    with pytest.raises(ValueError):
        b.WINNER[0] = 1  # the tables are read-only


def test_code_digits_follow_the_contract() -> None:
    # cell 1 holds a drone (digit 1), cell 9 the human (digit 2)
    code = b.encode([1, 0, 0, 0, 0, 0, 0, 0, -1])
    assert code == 1 * 3**0 + 2 * 3**8
    assert b.decode(code).tolist() == [1, 0, 0, 0, 0, 0, 0, 0, -1]
    assert b.as_matrix(code).tolist() == [[1, 0, 0], [0, 0, 0], [0, 0, -1]]


@settings(deadline=None)
@given(st.integers(0, b.N_CODES - 1))
def test_encode_decode_round_trip(code: int) -> None:
    values = b.decode(code)
    assert values.dtype == np.int8
    assert b.encode(values.tolist()) == code
    assert set(values.tolist()) <= {0, 1, -1}


@settings(deadline=None)
@given(st.lists(st.sampled_from([0, 1, -1]), min_size=9, max_size=9))
def test_winner_table_matches_a_direct_check(values: list[int]) -> None:
    code = b.encode(values)
    drone_line = any(sum(values[c - 1] for c in line) == 3 for line in b.LINES)
    human_line = any(sum(values[c - 1] for c in line) == -3 for line in b.LINES)
    expected = 1 if drone_line and not human_line else -1 if human_line and not drone_line else 0
    assert b.WINNER[code] == expected
    assert b.TERMINAL[code] == (drone_line or human_line or 0 not in values)


@settings(max_examples=300, deadline=None)
@given(games())
def test_random_games_keep_the_invariants(game: tuple[str, list[int], list[int]]) -> None:
    first, moves, codes = game
    assert len(set(moves)) == len(moves)
    for ply, code in enumerate(codes):
        drones, humans = b.counts(code)
        assert drones + humans == ply
        first_count, second_count = (drones, humans) if first == "drones" else (humans, drones)
        assert first_count - second_count in (0, 1)
        assert b.validate(code, first) == code
        if ply < len(codes) - 1:
            assert b.outcome(code) is None
            expected = 1 if (ply % 2 == 0) == (first == "drones") else -1
            assert b.to_move(code, first) == expected
    final = codes[-1]
    winner = _winner_by_hand(b.decode(final).tolist())
    assert b.outcome(final) == {1: "drones", -1: "human", 0: "draw"}[winner]
    if winner:
        # only the side that moved last can hold the line
        last_player = 1 if (len(moves) % 2 == 1) == (first == "drones") else -1
        assert winner == last_player
    assert b.legal_cells(final) == ()


@settings(deadline=None)
@given(st.integers(0, b.N_CODES - 1), st.integers(0, 7))
def test_symmetries_preserve_winner_and_counts(code: int, sym: int) -> None:
    image = b.transform(code, sym)
    assert b.WINNER[image] == b.WINNER[code]
    assert b.TERMINAL[image] == b.TERMINAL[code]
    assert b.counts(image) == b.counts(code)
    assert b.canonical(image)[0] == b.canonical(code)[0]
    canon, s = b.canonical(code)
    assert b.transform(code, s) == canon
    for cell in range(1, 10):
        moved = b.transform_cell(cell, sym)
        assert b.decode(image)[moved - 1] == b.decode(code)[cell - 1]
        assert b.inverse_transform_cell(moved, sym) == cell


def test_symmetry_perms_form_a_group_of_eight() -> None:
    perms = {tuple(p) for p in b.SYMMETRY_PERMS.tolist()}
    assert len(perms) == 8
    assert tuple(b.SYMMETRY_PERMS[0]) == tuple(range(9))
    for p in b.SYMMETRY_PERMS:
        assert p[4] == 4  # the centre is fixed by every symmetry
    corner_x = b.encode([1, 0, 0, 0, 0, 0, 0, 0, 0])
    images = {b.transform(corner_x, s) for s in range(8)}
    assert len(images) == 4  # one drone on a corner: four distinct boards


def test_play_places_pieces_and_refuses_bad_moves() -> None:
    code = b.play(0, 1, 1)
    assert b.decode(code)[0] == 1
    code = b.play(code, 9, -1)
    assert b.decode(code)[8] == -1
    with pytest.raises(InputError, match="occupied"):
        b.play(code, 1, -1)
    with pytest.raises(InputError, match=r"1\.\.9"):
        b.play(code, 0, 1)
    with pytest.raises(InputError, match="player"):
        b.play(code, 2, 0)
    won = b.encode([1, 1, 1, -1, -1, 0, 0, 0, 0])
    with pytest.raises(InputError, match="over"):
        b.play(won, 6, -1)


def test_validate_gives_reasons() -> None:
    with pytest.raises(InputError, match="cannot occur"):
        b.validate([1, 1, 0, 0, 0, 0, 0, 0, 0])
    with pytest.raises(InputError, match="both"):
        b.validate([1, 1, 1, -1, -1, -1, 0, 0, 0])
    # drones moved first and won with their third piece; the human then played on
    with pytest.raises(InputError, match="after a win"):
        b.validate([1, 1, 1, -1, -1, 0, -1, 0, 0], "drones")
    # the same board is fine when the human moved first (the drones' third piece ended it)
    assert b.validate([1, 1, 1, -1, -1, 0, -1, 0, 0], "human")
    # two drone lines completed by one last piece (cell 1) is possible
    assert b.validate([1, 1, 1, 1, -1, -1, 1, -1, -1], "drones")
    with pytest.raises(InputError, match="cell 3"):
        b.validate([0, 0, 2, 0, 0, 0, 0, 0, 0])
    with pytest.raises(InputError, match="9 cells"):
        b.validate([0, 0, 0])
    with pytest.raises(InputError, match="human move first"):
        b.to_move(b.encode([1, 0, 0, 0, 0, 0, 0, 0, 0]), "human")
    assert b.to_move(b.encode([1, 0, 0, 0, 0, 0, 0, 0, 0]), "drones") == -1


def test_validate_agrees_with_reachability_everywhere() -> None:
    for first, reachable in (("drones", b.REACHABLE_DRONES_FIRST), ("human", b.REACHABLE_HUMAN_FIRST)):
        for code in range(0, b.N_CODES, 7):
            try:
                b.validate(code, first)
                ok = True
            except InputError:
                ok = False
            assert ok == bool(reachable[code])


def test_swap_roles_exchanges_pieces() -> None:
    code = b.encode([1, -1, 0, 0, 1, 0, 0, 0, -1])
    assert b.decode(b.swap_roles(code)).tolist() == [-1, 1, 0, 0, -1, 0, 0, 0, 1]
    assert b.swap_roles(b.swap_roles(code)) == code
