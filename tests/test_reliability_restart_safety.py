"""Restart safety: a kiosk that starts with drones resting on cells 1, 4 and 7 and cards on the
board brings the drones home without ever asking a person to reach over the board while any drone
flies, and its hand guard watches the board in every phase, before the first game too."""

from __future__ import annotations

from swarmplay_rt.match.match import REACH_CUES


class CueLog:
    """Every cue, with whether a drone was flying when it was given (read from the flight stack)."""

    def __init__(self) -> None:
        self.flight = None
        self.cues: list[tuple[int, str, bool]] = []

    def cue(self, cue) -> None:
        flying = bool(self.flight is not None and self.flight.any_flying())
        self.cues.append((cue.t_ns, cue.kind, flying))


def _restart_on_cells(hand_cell: int | None = None):
    from swarmplay_rt.app import SimOptions, build_sim_world
    from swarmplay_rt.match.recovery import KioskGuards, OperatorLog
    from swarmplay_rt.sim.human import HumanConfig
    from swarmplay_rt.vision.reader import BoardReader

    log = CueLog()
    operator = OperatorLog()
    guards = KioskGuards(operator)
    rig = build_sim_world(
        SimOptions(seed=3, games=1, n_drones=7, first_mover="drones", human=HumanConfig(think_s=(0.3, 0.6))),
        extra_cues=[log],
        extra_stages=[guards.stage_entry()],
    )
    log.flight = rig.flight
    guards.bind(rig, BoardReader(rig.camera.calibration))
    arena = rig.arena
    for drone, cell in ((0, 1), (3, 4), (6, 7)):
        rig.sim.place_drone(drone, arena.cells_m[cell - 1, :2])
    rig.board.cards[5] = (0.0, 0.0, 0.0)
    rig.board.cards[9] = (0.01, 0.0, 0.2)
    if hand_cell is not None:
        rig.board.hand_cell = hand_cell
    return rig, log, guards, operator


def test_no_cue_asks_for_a_hand_over_the_board_while_a_drone_flies():
    rig, log, _, _ = _restart_on_cells()
    rig.run(max_ticks=300_000)
    assert rig.session.games_finished == 1 and not rig.session.out_of_service
    reach = [(t, kind) for t, kind, flying in log.cues if kind in REACH_CUES and flying]
    assert reach == [], reach
    kinds = [kind for _, kind, _ in log.cues]
    assert "clear_board" in kinds or "fix_board" in kinds  # the cards were asked off, once safe
    assert rig.sim.collisions == 0


def test_the_hand_guard_holds_the_drones_flying_home_before_the_first_game():
    rig, _, guards, _ = _restart_on_cells()
    guard = guards.items[0]
    ticks = 0
    while not rig.flight.any_flying() and ticks < 20_000:  # the recovery sends them home
        rig.run(max_ticks=10)
        ticks += 10
    match = rig.session.match
    assert rig.flight.any_flying() and match is not None and match.phase.value == "attract"
    rig.board.hand_cell = 5  # a visitor reaches over the board while they fly home
    rig.run(max_ticks=300)
    assert guard.holds >= 1 and rig.flight.hold_takeoffs
    rig.board.hand_cell = None
    rig.run(max_ticks=300_000)
    assert not rig.flight.hold_takeoffs
    assert rig.session.games_finished == 1
    assert rig.sim.collisions == 0
