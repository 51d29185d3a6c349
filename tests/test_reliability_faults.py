"""The fault matrix: every fault of the catalogue fired in one simulated session through the real
CLI (`swarmplay demo --faults all`), each with its defined safe behaviour observed, and nothing
unsafe or lost anywhere (see swarmplay_rt/faults/catalogue.py for what "survived" means)."""

from __future__ import annotations

import json

import pytest

from swarmplay_rt import cli
from swarmplay_rt.faults import FAULTS, parse_fault_names
from swarmplay_rt.match.records import read_records

pytestmark = pytest.mark.slow  # about 20 s on two cores


@pytest.fixture(scope="module")
def all_faults(tmp_path_factory):
    path = tmp_path_factory.mktemp("faults") / "games.jsonl"
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = cli.main(
            ["demo", "--games", "12", "--seed", "1", "--faults", "all", "--json", "--records", str(path)]
        )
    summary = json.loads(out.getvalue().strip().splitlines()[-1])
    return code, summary, path


def test_every_fault_fired_and_was_survived(all_faults):
    code, summary, _ = all_faults
    assert summary["faults_injected"] == len(FAULTS)
    assert summary["faults_survived"] == len(FAULTS), [f for f in summary["faults"] if not f["survived"]]
    assert summary["faults_not_fired"] == []
    assert code == 0


@pytest.mark.parametrize("name", list(FAULTS))
def test_fault(all_faults, name):
    _, summary, _ = all_faults
    verdict = next(f for f in summary["faults"] if f["name"] == name)
    assert verdict["fired"], verdict
    assert verdict["observed"], verdict
    assert verdict["survived"], verdict["why_not"]


def test_nothing_unsafe_and_no_record_lost(all_faults):
    _, summary, path = all_faults
    assert summary["collisions"] == 0
    assert summary["geofence_violations"] == 0
    assert summary["stage_faults"] == 0
    assert summary["records_unwritten"] == 0
    assert summary["records_dropped"] == 0
    read = read_records(path)
    assert read.truncated_lines == []
    assert len(read.records) == summary["games"]
    assert [r["game"] for r in read.records] == list(range(1, summary["games"] + 1))
    # The stop came in flight: that game is recorded as interrupted, and play went on (restarted,
    # as the service manager does) to the games asked.
    assert [r["outcome"] for r in read.records].count("interrupted") == 1
    assert summary["games"] == summary["games_asked"] == 12
    kinds = {f["kind"] for r in read.records for f in r["faults"]}
    assert {"swap", "illegal_board", "interrupted"} <= kinds


def test_unknown_fault_names_exit_2_with_the_valid_ones(capsys):
    assert cli.main(["demo", "--faults", "mocap_dropout_one,gremlins"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "gremlins" in err and "mocap_dropout_one" in err and "records_disk_full" in err
    assert cli.main(["demo", "--faults", ","]) == 2


def test_fault_names_parse_in_catalogue_order_with_the_stop_last():
    assert parse_fault_names("sigterm_in_flight,mocap_nan") == ("mocap_nan", "sigterm_in_flight")
    names = parse_fault_names("all")
    assert names[-1] == "sigterm_in_flight" and set(names) == set(FAULTS)


def test_same_seed_same_faults_same_records(tmp_path, capsys):
    paths = [tmp_path / "a.jsonl", tmp_path / "b.jsonl"]
    for path in paths:
        argv = ["demo", "--games", "2", "--seed", "3", "--faults", "mocap_outlier,card_moved", "--records"]
        assert cli.main([*argv, str(path)]) == 0
    capsys.readouterr()
    assert paths[0].read_bytes() == paths[1].read_bytes()
    assert b"illegal_board" in paths[0].read_bytes()


def test_a_fault_that_never_fired_fails_the_run(capsys):
    """One game is too short for all 19 faults: those that never fired are not survived (they were
    not tried), the JSON names them, and the run exits 1."""
    code = cli.main(["demo", "--games", "1", "--seed", "1", "--faults", "all", "--json"])
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == 1
    assert summary["games"] == summary["games_asked"] == 1
    unfired = [f for f in summary["faults"] if not f["fired"]]
    assert unfired and len(summary["faults"]) == len(FAULTS)
    assert all(not f["survived"] and f["why_not"] for f in unfired)
    assert set(summary["faults_not_fired"]) == {f["name"] for f in unfired}
    assert summary["faults_survived"] < len(FAULTS)


def test_all_with_an_unknown_name_is_refused(capsys):
    assert cli.main(["demo", "--faults", "all,bogus"]) == 2
    assert "bogus" in capsys.readouterr().err


class _Events:
    """The part of the injector a judgement reads: its merged typed events and the match phase."""

    def __init__(self, events, phase="drone_turn"):
        self.events = events
        self.phase = phase

    def match_phase(self):
        return self.phase


def _judge_link_loss(events, phase="drone_turn"):
    from swarmplay_rt.faults.injector import FaultRun
    from swarmplay_rt.faults.kinds import RadioLinkLost

    run = FaultRun("radio_link_lost", arm_ns=0, fired_ns=1_000, drone=2)
    return RadioLinkLost(_Events(events, phase), run).judge(10_000)  # type: ignore[arg-type]


def test_link_loss_is_survived_only_as_defined_sent_home_and_a_spare_flies():
    from swarmplay_rt.events import Event
    from swarmplay_rt.events import EventKind as K

    landed = Event(2_000, 2, K.LINK_LOST_LAND)
    home = Event(6_000, 2, K.HOME_ON_PAD)
    spare = Event(5_000, 4, K.DRONE_MOVE)
    itself = Event(5_000, 2, K.DRONE_MOVE)
    ok = _judge_link_loss([landed, spare, home])
    assert ok is not None and ok[0]
    bad = _judge_link_loss([landed, itself])  # came down on its own cell: not the definition
    assert bad is not None and not bad[0] and "itself" in bad[1]
    assert _judge_link_loss([landed, spare]) is None  # not home yet: undecided
    never = _judge_link_loss([landed], phase="game_over")
    assert never is not None and not never[0]


def test_a_3_s_link_loss_in_flight_is_survived():
    """Silent for 3 s in flight: the firmware's 2 s watchdog cuts the drone's motors and locks it
    (sim.firmware, as crazyflie-firmware supervisor.c does); the flight stack takes it to be locked,
    sets it down once mocap shows it resting and restarts it over the radio; it flies home, or the
    attendant carries it when it came down outside the geofence; a spare flies the move and the
    games go on. (Here it comes down on the board, beside the cell it was flying to: the spare's
    move waits until it has been restarted and has flown home, since no flight can land next to it.)"""
    import numpy as np

    from swarmplay_rt.app import SimOptions
    from swarmplay_rt.events import EventKind
    from swarmplay_rt.faults.run import build_faulted_world
    from swarmplay_rt.flight import DronePhase
    from swarmplay_rt.match.records import MemoryRecords

    # The faulted world without faults: the kiosk's guards and the attendant, who carries home a
    # drone that cannot fly home (one that came down outside the geofence, say).
    world = build_faulted_world(SimOptions(seed=1, games=3, n_drones=7), (), records=MemoryRecords())
    rig = world.rig
    sim, flight = rig.sim, rig.flight
    cut = {"drone": None, "t_ns": 0, "locked_in_sim": False, "fell_m_s": 0.0}

    def cut_link(tick):
        t, d = tick.start_ns, cut["drone"]
        if d is None and t > 20 * 10**9:
            for i in range(flight.n):
                x, y, _ = sim.positions_m[i]
                if flight.phase(i) is DronePhase.TRANSIT and abs(x) < 0.4 and abs(y) < 0.5:
                    cut["drone"], cut["t_ns"] = i, t
                    sim.radio.link_up[i] = False
                    return
        elif d is not None:
            if not sim.radio.link_up[d] and t - cut["t_ns"] >= 3 * 10**9:
                sim.radio.link_up[d] = True
            cut["locked_in_sim"] |= bool(sim.physics.estopped[d])
            cut["fell_m_s"] = max(cut["fell_m_s"], float(-sim.velocities_m_s[d, 2]))

    rig.add_stage("cut_link", cut_link)
    world.run()
    summary = rig.summary()
    d = cut["drone"]
    assert d is not None
    assert cut["locked_in_sim"]  # the simulated firmware did cut and lock it
    kinds = [e.kind for e in flight.events if e.drone == d]
    order = [EventKind.FIRMWARE_LOCKED, EventKind.RESTART_SENT, EventKind.RESTARTED, EventKind.HOME_ON_PAD]
    seen = [k for k in kinds if k in order]
    assert seen[: len(order)] == order, seen
    assert not sim.physics.estopped[d] and not flight.state.firmware_locked[d]
    assert summary["games"] == 3 and not summary["out_of_service"]
    assert summary["collisions"] == 0
    # The silent drone flies its last setpoint for 0.5 s, then level on its last thrust until the
    # cut at 2 s: it may leave the geofence, and nothing sent from the ground can
    # stop it. No other drone does.
    assert summary["geofence_violations"] <= 1
    assert flight.phase(d) is DronePhase.ON_PAD
    assert np.isfinite(cut["fell_m_s"]) and cut["fell_m_s"] > 1.0  # it dropped, it did not land
