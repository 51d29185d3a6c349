"""Debounce: a move only after a stable, hand-free reading; illegal changes named; belief untouched."""

from __future__ import annotations

import pytest

from swarmplay_rt.errors import InputError
from swarmplay_rt.units import NS_PER_MS as MS
from swarmplay_rt.vision.debounce import Debouncer, Verdict, describe_change
from swarmplay_rt.vision.reader import BoardReading, CellState

E, H, D, U = CellState.EMPTY, CellState.HUMAN, CellState.DRONE, CellState.UNKNOWN


def reading(cells: str, hand: bool = False) -> BoardReading:
    states = tuple({"e": E, "h": H, "d": D, "u": U}[c] for c in cells)
    return BoardReading(states, (1.0,) * 9, hand)


def feed(deb: Debouncer, frames: list[tuple[int, BoardReading]], believed: tuple[int, ...]):
    return [deb.update(t, r, believed) for t, r in frames]


def test_move_confirmed_only_after_frames_and_time() -> None:
    believed = (0,) * 9
    deb = Debouncer(min_frames=3, min_stable_ns=500 * MS)
    new = reading("eeeeheeee")
    results = feed(deb, [(i * 100 * MS, new) for i in range(7)], believed)
    verdicts = [r.verdict for r in results]
    assert verdicts[:5] == [Verdict.WAITING] * 5  # 0..400 ms: not yet half a second
    assert results[5].verdict is Verdict.MOVE and results[5].cell == 5
    assert results[6].is_move  # stays a move until the match updates its belief


def test_enough_time_but_too_few_frames_waits() -> None:
    deb = Debouncer(min_frames=3, min_stable_ns=500 * MS)
    new = reading("heeeeeeee")
    r = feed(deb, [(0, new), (2000 * MS, new)], (0,) * 9)
    assert r[-1].verdict is Verdict.WAITING
    assert deb.update(2100 * MS, new, (0,) * 9).cell == 1


def test_a_hand_restarts_the_count_and_an_unknown_frame_is_passed_over() -> None:
    deb = Debouncer(min_frames=2, min_stable_ns=300 * MS)
    believed = (0,) * 9
    new = reading("eeeeeeeeh")
    assert deb.update(0, new, believed).verdict is Verdict.WAITING
    assert deb.update(200 * MS, reading("eeeeeeeeu", hand=True), believed).verdict is Verdict.HAND_OVER_BOARD
    assert deb.update(400 * MS, new, believed).verdict is Verdict.WAITING  # the count starts again here
    assert deb.update(500 * MS, reading("eeeeeeeeu"), believed).verdict is Verdict.WAITING
    assert deb.update(600 * MS, new, believed).verdict is Verdict.WAITING  # 200 ms since 400
    assert deb.update(700 * MS, new, believed).cell == 9  # 300 ms: the unknown frame did not restart it


def test_an_unknown_cell_where_a_drone_landed_is_that_drone() -> None:
    deb = Debouncer(min_frames=2, min_stable_ns=100 * MS)
    believed = (1, 0, 0, 0, 0, 0, 0, 0, 0)
    assert deb.update(0, reading("ueeeeeeeh"), believed).verdict is Verdict.WAITING
    result = deb.update(200 * MS, reading("ueeeeeeeh"), believed)
    assert result.cell == 9  # the drone's cell did not stall the move
    deb = Debouncer(min_frames=1, min_stable_ns=0)
    assert deb.update(0, reading("ueeeeeeee"), (0,) * 9).verdict is Verdict.WAITING  # no drone there
    illegal = deb.update(0, reading("heeeeeeee"), believed)
    assert illegal.verdict is Verdict.ILLEGAL  # an O seen on the drone's cell still counts


def test_a_flickering_reading_never_confirms() -> None:
    deb = Debouncer(min_frames=2, min_stable_ns=200 * MS)
    a, b = reading("heeeeeeee"), reading("eheeeeeee")
    results = [deb.update(i * 100 * MS, a if i % 2 else b, (0,) * 9) for i in range(30)]
    assert all(r.verdict is Verdict.WAITING for r in results)


def test_consistent_when_the_board_matches_the_belief() -> None:
    deb = Debouncer(min_frames=1, min_stable_ns=0)
    believed = (1, -1, 0, 0, 0, 0, 0, 0, 0)
    assert deb.update(0, reading("dheeeeeee"), believed).verdict is Verdict.CONSISTENT


@pytest.mark.parametrize(
    ("seen", "words"),
    [
        ("hheeeeeee", "an O card was placed on cell 1, where a drone stands"),
        ("dhhheeeee", "2 new O cards appeared, on cells 3 and 4"),
        ("deeeeeeee", "the O card on cell 2 was removed"),
        ("ehheeeeee", "the drone on cell 1 is not seen there"),
        ("dheeeeeed", "a drone is seen on cell 9, where none has landed"),
    ],
)
def test_illegal_changes_are_named_and_the_belief_is_untouched(seen: str, words: str) -> None:
    believed = (1, -1, 0, 0, 0, 0, 0, 0, 0)
    before = tuple(believed)
    deb = Debouncer(min_frames=2, min_stable_ns=100 * MS)
    results = feed(deb, [(0, reading(seen)), (200 * MS, reading(seen))], believed)
    assert results[-1].verdict is Verdict.ILLEGAL
    assert words in (results[-1].reason or "")
    assert believed == before


def test_describe_change_finds_the_single_move() -> None:
    assert describe_change((0,) * 9, (0, 0, 0, 0, 0, 0, -1, 0, 0)) == (7, None)
    assert describe_change((0,) * 9, (0,) * 9) == (None, None)


def test_bad_arguments_are_input_errors() -> None:
    with pytest.raises(InputError):
        Debouncer(min_frames=0)
    with pytest.raises(InputError):
        Debouncer().update(0, reading("eeeeeeeee"), (0, 0, 2, 0, 0, 0, 0, 0, 0))
