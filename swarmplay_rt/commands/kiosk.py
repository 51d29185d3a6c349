"""`swarmplay kiosk`: unattended exhibition play, game after game, on the simulation or the real rig.

Runs until SIGINT / SIGTERM (every flying drone lands, records are flushed, exit 0) or --max-games.
One status line per event on standard output; `--records FILE` appends one JSON line per game;
`--display` serves the visitor and operator pages. `--study` runs the paper's user study: each
participant is assigned to a group (balanced blocks, seeded), plays `--matches` games against that
group's strategy, then answers the questionnaire on the survey page (`/survey`, for a tablet).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path
from typing import Any

from swarmplay_rt.commands._strategy_options import add_strategy_tuning
from swarmplay_rt.errors import InputError

NAME = "kiosk"
HELP = "unattended exhibition play, game after game, on the simulation (--sim) or the real rig"
ORDER = 20

SCHEDULES = ("fixed", "alternate", "adaptive")
FIRST_MOVERS = ("alternate", "human", "drones")
STRATEGIES = ("rl", "ib", "minimax", "adaptive", "random")
SKILLS = ("random", "ib", "perfect", "learning")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sim", action="store_true", help="play on the simulation instead of the real rig")
    parser.add_argument("--max-games", type=int, metavar="N", help="stop after N games (default: run on)")
    parser.add_argument("--first-mover", default="alternate", help="alternate (default), human or drones")
    parser.add_argument(
        "--schedule",
        default="fixed",
        help="strategy schedule: fixed (--strategy, default), alternate (rl and ib, two games each, as "
        "in the paper's study) or adaptive",
    )
    parser.add_argument("--strategy", default="rl", help="the strategy of the fixed schedule (default rl)")
    parser.add_argument("--policy", metavar="FILE", help="policy file for rl / adaptive (default policy.npz)")
    add_strategy_tuning(parser)
    parser.add_argument(
        "--records", type=Path, metavar="FILE", help="append the game records (JSONL) to FILE"
    )
    parser.add_argument("--display", action="store_true", help="serve the visitor and operator pages")
    parser.add_argument("--display-port", type=int, default=8321, metavar="P", help="display port (8321)")
    parser.add_argument("--display-host", default="127.0.0.1", metavar="HOST", help="display address")
    parser.add_argument("--lang", default="en", metavar="LANG", help="language of the visitor page: en, de")
    parser.add_argument(
        "--calib", type=Path, default=Path("calib"), metavar="DIR", help="rig calibration files"
    )
    parser.add_argument("--camera-source", metavar="SRC", help="camera device index, path or video file")
    parser.add_argument(
        "--abandon-after",
        type=float,
        default=180.0,
        metavar="S",
        help="end a game nobody has played in for S seconds (default 180; 0: wait for ever)",
    )
    parser.add_argument(
        "--connect-timeout", type=float, default=30.0, metavar="S", help="wait this long for radio and mocap"
    )
    study = parser.add_argument_group("user study (with --display)")
    study.add_argument(
        "--study",
        action="store_true",
        help="assign each participant to a group, play --matches games, then ask the questionnaire",
    )
    study.add_argument(
        "--groups", default="rl,ib", metavar="S,S", help="the study's groups, strategies (default rl,ib)"
    )
    study.add_argument("--matches", type=int, default=2, metavar="N", help="games per participant (2)")
    study.add_argument(
        "--surveys",
        type=Path,
        metavar="FILE",
        help="append the survey answers (JSONL) to FILE; with --records the default is beside it "
        "(RECORDS.surveys.jsonl); without --study the survey follows every game",
    )
    sim = parser.add_argument_group("simulation (--sim)")
    sim.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="S",
        help="seed of the simulation and of --study's assignment (default 0)",
    )
    sim.add_argument("--drones", type=int, default=5, metavar="N", help="number of simulated drones (5)")
    sim.add_argument(
        "--human-skill", default="learning", help="simulated person: random, ib, perfect, learning"
    )
    sim.add_argument("--think", type=float, default=3.0, metavar="S", help="mean thinking time, seconds (3)")
    sim.add_argument("--mistakes", type=float, default=0.05, metavar="P", help="chance of a misplaced card")
    sim.add_argument("--fast", action="store_true", help="run the simulation as fast as it goes")
    sim.add_argument(
        "--disturb",
        metavar="NAME=VALUE[,...]",
        help="disturb the simulated rig: trim_deg, draft_m_s2, gust_m_s, mocap_noise_mm, mocap_latency_ms, "
        "radio_loss, radio_latency_ms, mass_g, battery_v (see docs/FLIGHT.md)",
    )
    sim.add_argument(
        "--sim-state",
        type=Path,
        metavar="FILE",
        help="keep the simulated world (drones, cards) in FILE and resume from it at start-up (restarts)",
    )


def _study_plan(args: argparse.Namespace) -> Any:
    """The study's plan, or None outside study mode. Raises InputError on bad study options."""
    if not args.study:
        return None
    if not args.display:
        raise InputError("--study asks its questionnaire on the survey page: add --display")
    if args.schedule != "fixed":
        raise InputError("--study chooses each participant's strategy: drop --schedule")
    if args.first_mover != "alternate":
        raise InputError("--study alternates the first mover: drop --first-mover")
    if args.matches < 1:
        raise InputError(f"--matches must be at least 1, got {args.matches}")
    groups = tuple(g.strip() for g in args.groups.split(",") if g.strip())
    if not groups:
        raise InputError("--groups names no strategy")
    for group in groups:
        if group not in STRATEGIES:
            raise InputError(f"--groups: {group!r} is not a strategy ({', '.join(STRATEGIES)})")
    if len(set(groups)) != len(groups):
        raise InputError(f"--groups names a strategy twice: {args.groups}")
    if args.surveys is None and args.records is None:
        raise InputError(
            "--study stores the answers beside the records: add --records FILE or --surveys FILE"
        )
    from swarmplay_rt.study.mode import StudyPlan

    return StudyPlan(groups=groups, matches=args.matches, seed=args.seed)


def _surveys_path(args: argparse.Namespace) -> Path | None:
    surveys: Path | None = args.surveys
    records: Path | None = args.records
    if surveys is not None:
        return surveys
    if args.study and records is not None:
        return records.with_name(records.stem + ".surveys.jsonl")
    return None


def _strategy_spec(args: argparse.Namespace, plan: Any = None) -> str:
    if plan is not None:
        # The whole plan, not this run's games alone: a restarted kiosk's games go on at their own
        # numbers (Session.continue_from), each with its participant's group.
        schedule: str = plan.strategy_schedule()
        return schedule
    if args.schedule not in SCHEDULES:
        raise InputError(f"--schedule must be one of {', '.join(SCHEDULES)}, got {args.schedule!r}")
    if args.schedule == "alternate":
        return "alternate"
    if args.schedule == "adaptive":
        return "adaptive"
    if args.strategy not in STRATEGIES:
        raise InputError(f"--strategy must be one of {', '.join(STRATEGIES)}, got {args.strategy!r}")
    return str(args.strategy)


def _check(args: argparse.Namespace) -> None:
    from swarmplay_rt.commands import _validate as valid

    if args.max_games is not None:
        valid.count("--max-games", args.max_games, 1, 1_000_000_000)
    valid.seed("--seed", args.seed)
    if args.first_mover not in FIRST_MOVERS:
        raise InputError(f"--first-mover must be one of {', '.join(FIRST_MOVERS)}, got {args.first_mover!r}")
    if args.human_skill not in SKILLS:
        raise InputError(f"--human-skill must be one of {', '.join(SKILLS)}, got {args.human_skill!r}")
    if args.sim and args.drones < (4 if args.first_mover == "human" else 5):
        raise InputError(f"--drones {args.drones} is too few to finish a game")
    if args.sim:
        pads = valid.pads_in_arena()
        if args.drones > pads:
            raise InputError(f"--drones {args.drones} is more than the {pads} pads of the arena")
    if not (0.0 <= args.mistakes <= 1.0):  # NaN fails too
        raise InputError(f"--mistakes is a probability 0..1, got {args.mistakes}")
    valid.number("--think", args.think, 0.0, 600.0)
    valid.number("--abandon-after", args.abandon_after, 0.0, 86_400.0)
    valid.number("--connect-timeout", args.connect_timeout, 0.1, 3600.0)
    if args.display:
        valid.free_port("--display-port", args.display_host, args.display_port)
    else:
        valid.count("--display-port", args.display_port, 0, 65535)
    args.disturbances = None
    if args.disturb is not None:
        if not args.sim:
            raise InputError("--disturb disturbs the simulated rig: it needs --sim")
        from swarmplay_rt.sim.disturbances import parse_disturbances

        args.disturbances = parse_disturbances(args.disturb)
    from swarmplay_rt.display.messages import check_language

    check_language(args.lang)


class StatusPrinter:
    """One line per event: cues, moves and finished games."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def _line(self, t_ns: int, text: str) -> None:
        self._stream.write(f"[{t_ns / 1e9:9.2f} s] {text}\n")
        self._stream.flush()

    def cue(self, cue: Any) -> None:
        self._line(cue.t_ns, f"{cue.kind:<15} {cue.text}")

    def on_event(self, name: str, session: Any, match: Any) -> None:
        if name == "human_move" and match.moves:
            m = match.moves[-1]
            self._line(m.t_ns, f"{'move':<15} O on cell {m.cell}")
        elif name == "drone_move" and match.moves:
            m = match.moves[-1]
            self._line(m.t_ns, f"{'move':<15} drone {m.drone} landed on cell {m.cell}")
        elif name == "game_recorded":
            tally = session.tally
            t = match.finished_ns or 0
            self._line(
                t,
                f"{'game over':<15} game {match.game}: {match.outcome} ({match.first_mover} first, "
                f"{match.strategy_name}); tally drones {tally['drones']}, human {tally['human']}, "
                f"draw {tally['draw']}",
            )


def run(args: argparse.Namespace) -> int:
    _check(args)
    plan = _study_plan(args)
    strategy = _strategy_spec(args, plan)
    from swarmplay_rt.strategy.adaptive import check_human_win_target

    check_human_win_target(args.human_win_target, adaptive="adaptive" in strategy.split(","))
    surveys_path = _surveys_path(args)
    if surveys_path is not None and not args.display:
        raise InputError("--surveys asks its questionnaire on the survey page: add --display")
    from swarmplay_rt.app import SimOptions, build_hardware_rig, build_sim_world, sim_clock
    from swarmplay_rt.match.cues import LogCues
    from swarmplay_rt.match.match import MatchConfig
    from swarmplay_rt.match.records import JsonlRecords, MemoryRecords
    from swarmplay_rt.rt.clock import WallClock
    from swarmplay_rt.rt.gc_policy import freeze_after_startup, restore
    from swarmplay_rt.sim.human import HumanConfig

    think = max(0.0, args.think)
    options = SimOptions(
        seed=args.seed,
        games=args.max_games,
        n_drones=args.drones,
        first_mover=args.first_mover,
        strategy=strategy,
        human=HumanConfig(
            skill=args.human_skill, think_s=(0.5 * think, 1.5 * think), mistake_rate=args.mistakes
        ),
        policy_path=args.policy,
        disturbances=args.disturbances,
        human_win_target=args.human_win_target,
        ib_random_factor=args.ib_random_factor,
        games_per_visitor=plan.matches if plan is not None else None,  # a study: each participant afresh
        resume_after_out_of_service=3,  # unattended: a fresh game after a fault, unless it keeps failing
        match=MatchConfig(
            abandon_after_ns=round(args.abandon_after * 1e9) if args.abandon_after > 0 else None
        ),
    )
    status = StatusPrinter(sys.stdout)
    feed = None
    if args.display:
        from swarmplay_rt.display.feed import DisplayFeed

        # No records for the feed's own tally: the session continues the records' tally
        # (`continue_from` below), and the feed shows the session's.
        feed = DisplayFeed.on_new_server(args.display_host, args.display_port, lang=args.lang)
    surveys = None
    rounds = None
    if feed is not None and surveys_path is not None:
        from swarmplay_rt.display.survey import SurveyDesk
        from swarmplay_rt.match.records import JsonlRecords as SurveyWriter
        from swarmplay_rt.study.mode import SurveyRounds

        surveys = SurveyWriter(surveys_path)
        rounds = SurveyRounds(
            SurveyDesk(surveys, lang=args.lang), plan=plan, tell=lambda text: print(text, flush=True)
        )
        feed._server.attach_survey(rounds.desk)

    from swarmplay_rt.match.recovery import KioskGuards, OperatorLog, ResilientRecords

    operator = OperatorLog(sink=lambda line: print(line, flush=True))
    clock = sim_clock(realtime=not args.fast) if args.sim else WallClock()
    from swarmplay_rt.match.records import RecordsHistory, restore_history, tally_from_records

    history = restore_history(args.records) if args.records else RecordsHistory(frozenset(), {}, ())
    records = ResilientRecords(
        JsonlRecords(args.records) if args.records else MemoryRecords(),
        operator=operator,
        now_ns=clock.now_ns,
        recorded=history.games,
        spill=lambda line: print(f"unwritten record: {line}", file=sys.stderr, flush=True),
    )
    if history.truncated_lines:
        lines = ", ".join(str(n) for n in history.truncated_lines)
        operator.tell(0, f"{args.records}: line(s) {lines} cut short by a crash (kept as they are, skipped)")
    next_game = history.next_game
    tally = dict(tally_from_records(()), **history.tally)
    journal = None
    if args.records:
        from swarmplay_rt.match.recovery import GameJournal

        journal = GameJournal(Path(f"{args.records}.game"), records, operator)
        recovered = journal.recover(history.games)
        for key, count in tally_from_records(recovered).items():
            tally[key] += count
        next_game = max([next_game, journal.last_begun() + 1, *(int(r["game"]) + 1 for r in recovered)])
    if surveys_path is not None and surveys_path.exists():
        # The answers name games too: with the survey file as the only storage (or the records
        # behind it), numbering goes on after the games answered for, so participants do as well.
        from swarmplay_rt.match.records import game_ids
        from swarmplay_rt.study.records import read_surveys

        next_game = max(next_game, max(game_ids(read_surveys(surveys_path).records), default=0) + 1)
    if rounds is not None:
        rounds.continue_from(next_game)
    saved_state = None
    if args.sim and args.sim_state is not None:
        from swarmplay_rt.sim.saved_state import load_sim_state

        saved_state = load_sim_state(args.sim_state) if args.sim_state.exists() else None
    try:
        if args.sim:
            rig = build_sim_world(options, records=records, clock=clock)
        else:
            source: str | int | None = args.camera_source
            if isinstance(source, str) and source.isdigit():
                source = int(source)
            rig = build_hardware_rig(options, args.calib, camera_source=source, records=records, clock=clock)
    except BaseException:
        records.close()
        if surveys is not None:
            surveys.close()
        raise
    rig.session.continue_from(next_game, tally)
    # What watches the session is attached in a fixed order: cues, event hooks and stages run in it.
    rig.attach(cues=[status, LogCues()], on_event=status.on_event)
    if feed is not None:
        feed.attach(rig)
        rig.attach(cues=[feed], on_event=feed.on_event, stages=[("display", feed.stage)])
    if rounds is not None:
        rig.add_event_hook(rounds.on_event)
    if journal is not None:
        rig.add_event_hook(journal.on_event)
    guards = KioskGuards(operator)
    rig.add_stage(*guards.stage_entry())
    from swarmplay_rt.adapters.camera_sim import SimCamera

    if isinstance(rig.camera, SimCamera):
        reader_calibration = rig.camera.calibration
    else:
        from swarmplay_rt.vision.calibration import load_calibration

        reader_calibration = load_calibration(Path(args.calib) / "camera.toml")
    from swarmplay_rt.vision.reader import BoardReader

    rig.bind_guards(guards, BoardReader(reader_calibration))  # its hand guard on a worker of its own
    state_writer = None
    if args.sim and args.sim_state is not None:
        from swarmplay_rt.sim.saved_state import SimStateWriter, restore_sim_state

        if saved_state is not None:
            for line in restore_sim_state(rig, saved_state):
                operator.tell(0, f"resumed from {args.sim_state}: {line}")
        state_writer = SimStateWriter(args.sim_state, rig)
        rig.attach(on_event=state_writer.on_event, stages=[("sim_state", state_writer.stage)])
    try:
        if rig.hardware is not None and not _wait_ready(rig.hardware, args.connect_timeout):
            print("swarmplay kiosk: the radio links or the motion capture are not ready", file=sys.stderr)
            return 1
        if feed is not None:
            print(feed.serve())
            if surveys is not None:
                print(f"survey page: {feed._server.url('survey')} (answers to {surveys_path})")
        previous = _install_stop_handlers(rig.session.request_stop)
        relay = _MessageRelay(rig.hardware) if rig.hardware is not None else None
        freeze_after_startup()
        try:
            rig.run()
        finally:
            restore()
            _restore_handlers(previous)
            if relay is not None:
                relay.stop()
    finally:
        records.close()
        if state_writer is not None:
            state_writer.close()
        if feed is not None:
            feed.stop_serving()
        if surveys is not None:
            surveys.close()  # after the server: no post is writing any more
        rig.stop_workers()
        if rig.hardware is not None:
            rig.hardware.close()
    tally = rig.session.tally
    print(
        f"kiosk stopped after {rig.session.games_finished} game(s): drones {tally['drones']}, "
        f"human {tally['human']}, draw {tally['draw']}"
    )
    return 1 if rig.session.out_of_service else 0


class _MessageRelay:
    """Prints the radio's and the mocap's operator messages from its own thread, off the tick."""

    def __init__(self, ports: Any, period_s: float = 0.5) -> None:
        import threading

        self._ports = ports
        self._period_s = period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="operator-messages", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self._period_s):
            for message in self._ports.drain_messages():
                print(f"[rig] {message}", flush=True)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        for message in self._ports.drain_messages():
            print(f"[rig] {message}", flush=True)


def _wait_ready(ports: Any, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for message in ports.drain_messages():
            print(message)
        if ports.ready():
            return True
        time.sleep(0.2)
    return False


def _install_stop_handlers(request_stop: Any) -> dict[int, Any]:
    """SIGINT / SIGTERM only set the session's stop flag; the loop sees it on its next tick."""

    def handler(signum: int, frame: Any) -> None:
        request_stop()

    previous: dict[int, Any] = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, handler)
    return previous


def _restore_handlers(previous: dict[int, Any]) -> None:
    for sig, old in previous.items():
        signal.signal(sig, old)
