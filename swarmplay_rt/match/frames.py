"""Board frames at turn boundaries: a camera frame asked for at most every interval, handed to the
board reader once delivered, its reading picked up in a later tick, so each tick's share of the
turn-boundary work stays small (a simulated camera renders inside `request`; the real one captures
on its own thread; the reading runs off the tick on a `BoardReadsPort`).

The match polls it while it waits on the board; the kiosk's hand guard polls its own while drones
fly to or from the board. Only a frame taken after the request counts, so a stale frame from an
earlier turn or game is never read as the board now.

    tick k     request; a frame already delivered (the simulated camera) goes to the reader
    tick k+j   (a frame delivered later: it goes to the reader now)
    tick k+j+1 the reading is handed over (at the earliest; on the real rig once it is done)
"""

from __future__ import annotations

import numpy as np

from swarmplay_rt.match.config import MatchCounters, MatchFault
from swarmplay_rt.ports import BoardReaderPort, BoardReading, BoardReadsPort, CameraPort

# A requested frame not delivered, or a reading not handed over, within this many intervals is
# asked for again (a camera fault, a reader that does not answer).
FRAME_TIMEOUT_INTERVALS = 4


def reading_cells(reading: BoardReading) -> tuple[int | None, ...]:
    """The nine cells of a board reading as 0 / +1 / -1, None where the reader is unsure."""
    return reading.as_values()


def reading_is_empty(reading: BoardReading) -> bool:
    """The reading shows a clear board: nine empty cells and no hand."""
    return not reading.hand_over_board and all(v == 0 for v in reading.as_values())


def failed_reading(exc: BaseException) -> BoardReading:
    """The reading of a frame whose reader raised: unreadable, and why."""
    return BoardReading.unreadable(f"the board reader failed ({type(exc).__name__}: {exc})")


class InlineBoardReads:
    """BoardReadsPort on the tick thread: the frame is read when it is submitted and its reading
    handed over in the next tick (tests and tools; the rigs read on a worker thread,
    `adapters.board_worker`). One slot, like the worker."""

    def __init__(self, reader: BoardReaderPort) -> None:
        self._reader = reader
        self.failures = 0
        self.last_failure = ""
        self._tickets = 0
        self._ticket: int | None = None
        self._submitted_ns = 0
        self._reading: BoardReading | None = None

    def submit(self, t_ns: int, image: np.ndarray) -> int | None:
        if self._ticket is not None:
            return None
        try:
            reading = self._reader.read(image)
        except Exception as exc:  # a reader that raises must never stop the match
            reading = failed_reading(exc)
            self.failures += 1
            self.last_failure = reading.problem or ""
        self._tickets += 1
        self._ticket, self._submitted_ns, self._reading = self._tickets, t_ns, reading
        return self._ticket

    def take(self, t_ns: int, ticket: int) -> BoardReading | None:
        if ticket != self._ticket or t_ns <= self._submitted_ns:
            return None
        reading, self._reading, self._ticket = self._reading, None, None
        return reading

    def abandon(self, ticket: int) -> None:
        if ticket == self._ticket:
            self._ticket, self._reading = None, None


class FramePoller:
    """Requests a frame at most every `interval_ns` (ns, loop time), hands it to the reader once
    delivered and returns its reading once handed over.

    counters: where the requests, reads and failed reads are counted (`frames_requested`,
    `frames_read`, `read_failures`).
    not_before_ns: no request before this loop time (the rate limit carried over from a last game).
    reads: where frames are read (a worker thread on the rigs); None: on the tick, by `reader`.
    hand_interval_ns: after a frame that shows a hand over the board, the next one this soon (None:
    `interval_ns`): the hand leaving is what the answer waits for, so it is seen sooner.
    """

    def __init__(
        self,
        camera: CameraPort,
        reader: BoardReaderPort,
        interval_ns: int,
        counters: MatchCounters,
        *,
        not_before_ns: int = 0,
        hand_interval_ns: int | None = None,
        reads: BoardReadsPort | None = None,
    ) -> None:
        self._camera = camera
        self._reads: BoardReadsPort = reads if reads is not None else InlineBoardReads(reader)
        self.interval_ns = int(interval_ns)
        self.hand_interval_ns = None if hand_interval_ns is None else int(hand_interval_ns)
        self.counters = counters
        self.next_ns = not_before_ns
        self.pending = False  # a frame asked for, not yet handed to the reader
        self._requested_ns = 0
        self._last_seq: int | None = None
        self._ticket: int | None = None  # the frame being read
        self._submitted_ns = 0
        self._frame_ns = 0
        self._failures = 0  # the reader's failures before this frame was submitted
        self.last_reading: BoardReading | None = None
        self.last_frame_ns: int | None = None  # capture time of the frame last read
        self.read_failed = False  # the reading last returned is a failed read
        self.faults: list[MatchFault] | None = None  # where failed reads are told (the match's faults)
        self._told_failure = ""

    @property
    def reading(self) -> bool:
        """A frame is with the reader and its reading not yet handed over."""
        return self._ticket is not None

    def poll(self, t_ns: int) -> BoardReading | None:
        """The reading of a frame delivered since the last request, once handed over, or None."""
        if self._ticket is not None:
            return self._take(t_ns)
        camera = self._camera
        if not self.pending:
            if t_ns < self.next_ns:
                return None
            camera.request()
            self.counters.frames_requested += 1
            self.pending = True
            self._requested_ns = t_ns
            self.next_ns = t_ns + self.interval_ns
            # A frame delivered at once (a simulated camera renders in `request`) is read from now.
        frame = camera.latest()
        if frame is None or frame.seq == self._last_seq or frame.timestamp_ns < self._requested_ns:
            if t_ns - self._requested_ns > FRAME_TIMEOUT_INTERVALS * self.interval_ns:
                self.pending = False  # the frame never came (a camera fault): ask again
            return None
        self._failures = self._reads.failures
        ticket = self._reads.submit(t_ns, frame.image)
        if ticket is None:
            return None  # the reader is still busy with another frame: this one goes next tick
        self.pending = False
        self._last_seq = frame.seq
        self._ticket, self._submitted_ns, self._frame_ns = ticket, t_ns, frame.timestamp_ns
        return None

    def _take(self, t_ns: int) -> BoardReading | None:
        assert self._ticket is not None
        reads = self._reads
        reading = reads.take(t_ns, self._ticket)
        if reading is None:
            if t_ns - self._submitted_ns > FRAME_TIMEOUT_INTERVALS * self.interval_ns:
                # The reader has not answered: that frame is given up and a new one asked for
                # once the reader is free again (`submit` refuses while it is busy).
                reads.abandon(self._ticket)
                self._ticket = None
                self._failed(t_ns, "the board reader did not answer")
            return None
        self._ticket = None
        self.read_failed = reads.failures != self._failures  # this frame's read failed
        if self.read_failed:
            self._failed(t_ns, reading.problem or "the board reader failed")
        self.counters.frames_read += 1
        if reading.hand_over_board and self.hand_interval_ns is not None:
            self.next_ns = min(self.next_ns, self._requested_ns + self.hand_interval_ns)
        self.last_reading = reading
        self.last_frame_ns = self._frame_ns
        return reading

    def _failed(self, t_ns: int, problem: str) -> None:
        """Count a failed read; tell it in `faults` unless it is the failure told last."""
        self.counters.read_failures += 1
        if self.faults is not None and problem != self._told_failure:
            self._told_failure = problem
            self.faults.append(MatchFault(t_ns, "board_reader", problem))

    def cancel(self) -> None:
        """Forget a request still outstanding (its frame, if it comes, is not read; a reading
        under way is dropped)."""
        self.pending = False
        if self._ticket is not None:
            self._reads.abandon(self._ticket)
            self._ticket = None

    def not_before(self, t_ns: int) -> None:
        """No request before loop time t_ns (a drone has just landed and must settle)."""
        self.next_ns = max(self.next_ns, t_ns)
