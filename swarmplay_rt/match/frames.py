"""Board frames at turn boundaries: a camera frame asked for at most every interval, read in a later
tick once delivered, so each tick's share of the turn-boundary work stays small (a simulated camera
renders inside `request`; the real one captures on its own thread).

The match polls it while it waits on the board; the kiosk's hand guard polls its own while drones
fly to or from the board. Only a frame taken after the request counts, so a stale frame from an
earlier turn or game is never read as the board now.
"""

from __future__ import annotations

from swarmplay_rt.match.config import MatchCounters
from swarmplay_rt.ports import BoardReaderPort, BoardReading, CameraPort

# A requested frame not delivered within this many intervals is asked for again (a camera fault).
FRAME_TIMEOUT_INTERVALS = 4


def reading_cells(reading: BoardReading) -> tuple[int | None, ...]:
    """The nine cells of a board reading as 0 / +1 / -1, None where the reader is unsure."""
    return reading.as_values()


def reading_is_empty(reading: BoardReading) -> bool:
    """The reading shows a clear board: nine empty cells and no hand."""
    return not reading.hand_over_board and all(v == 0 for v in reading.as_values())


class FramePoller:
    """Requests a frame at most every `interval_ns` (ns, loop time) and reads it once delivered.

    counters: where the requests and reads are counted (`frames_requested`, `frames_read`).
    not_before_ns: no request before this loop time (the rate limit carried over from a last game).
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
    ) -> None:
        self._camera = camera
        self._reader = reader
        self.interval_ns = int(interval_ns)
        self.hand_interval_ns = None if hand_interval_ns is None else int(hand_interval_ns)
        self.counters = counters
        self.next_ns = not_before_ns
        self.pending = False
        self._requested_ns = 0
        self._last_seq: int | None = None
        self.last_reading: BoardReading | None = None
        self.last_frame_ns: int | None = None  # capture time of the frame last read

    def poll(self, t_ns: int) -> BoardReading | None:
        """The reading of a frame delivered since the last request, or None (none due or none yet)."""
        camera = self._camera
        if not self.pending:
            if t_ns >= self.next_ns:
                camera.request()
                self.counters.frames_requested += 1
                self.pending = True
                self._requested_ns = t_ns
                self.next_ns = t_ns + self.interval_ns
            return None
        frame = camera.latest()
        if frame is None or frame.seq == self._last_seq or frame.timestamp_ns < self._requested_ns:
            if t_ns - self._requested_ns > FRAME_TIMEOUT_INTERVALS * self.interval_ns:
                self.pending = False  # the frame never came (a camera fault): ask again
            return None
        self.pending = False
        self._last_seq = frame.seq
        self.counters.frames_read += 1
        reading = self._reader.read(frame.image)
        if reading.hand_over_board and self.hand_interval_ns is not None:
            self.next_ns = min(self.next_ns, self._requested_ns + self.hand_interval_ns)
        self.last_reading = reading
        self.last_frame_ns = frame.timestamp_ns
        return reading

    def cancel(self) -> None:
        """Forget a request still outstanding (its frame, if it comes, is not read)."""
        self.pending = False

    def not_before(self, t_ns: int) -> None:
        """No request before loop time t_ns (a drone has just landed and must settle)."""
        self.next_ns = max(self.next_ns, t_ns)
