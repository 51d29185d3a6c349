"""Board reading on a thread of its own (BoardReadsPort): the tick hands a frame over and picks
its reading up in a later tick, so a read of several milliseconds never stalls a tick.

One slot, never a queue: while a frame is being read (or its reading waits to be picked up)
`submit` refuses the next one, and the match asks again in a later tick. The reader runs only
on the worker's thread, one frame after the other, so a reader that remembers earlier frames
(`BoardReader` keeps the board as last confirmed) sees them in the order they were submitted.
OpenCV gives the interpreter lock up inside its calls, so on two cores the read overlaps with
the tick.

When the reading is handed over:
- `handover_after_ns=None` (the real rig): at the first `take` after it is done, at the earliest
  in the tick after its submission; `take` never waits.
- `handover_after_ns=D` (a simulated rig): exactly at the first `take` at least D ns of loop time
  after the submission (and in a later tick), waiting there for the reader if it is not done yet,
  so every run of a seed hands each reading over in the same tick. The wait is bounded by
  `wait_timeout_s` of wall time, an anti-hang guard: a reader that does not answer by then comes
  back as an unreadable reading, and its slot stays taken until it does answer.

A read that raises comes back as an unreadable reading whose problem names the exception; it is
counted (`failures`, `last_failure`), and the worker goes on with the next frame.
"""

from __future__ import annotations

import atexit
import threading
import weakref
from enum import StrEnum

import numpy as np

from swarmplay_rt.match.frames import failed_reading
from swarmplay_rt.ports import BoardReaderPort, BoardReading

DEFAULT_WAIT_TIMEOUT_S = 5.0  # a simulated rig's wait for a read (wall time; a read takes ~5 ms)
IDLE_EXIT_S = 2.0  # a worker with nothing to read for this long (wall time) lets its thread end


class ReadsState(StrEnum):
    IDLE = "idle"  # the slot is free
    READING = "reading"  # a frame is being read
    DONE = "done"  # its reading waits to be picked up
    STUCK = "stuck"  # a read given up on has not returned yet: the slot stays taken
    CLOSED = "closed"


class BoardReadWorker:
    """BoardReadsPort over `reader` on a worker thread (see the module docstring).

    reader: the board reader; only the worker's thread calls it once frames are submitted.
    handover_after_ns: None (hand over when done, never wait) or loop ns after submission at
      which the reading is handed over, waiting for it then (deterministic, for simulation).
    wait_timeout_s: how long a simulated rig's `take` waits at most (wall seconds).
    """

    def __init__(
        self,
        reader: BoardReaderPort,
        *,
        handover_after_ns: int | None = None,
        wait_timeout_s: float = DEFAULT_WAIT_TIMEOUT_S,
        name: str = "board-reader",
    ) -> None:
        self._reader = reader
        self.handover_after_ns = None if handover_after_ns is None else int(handover_after_ns)
        self.wait_timeout_s = float(wait_timeout_s)
        self._name = name
        self._cv = threading.Condition()
        self._thread: threading.Thread | None = None
        self._tickets = 0
        self._slot: int | None = None  # the ticket holding the slot
        self._image: np.ndarray | None = None  # submitted, not yet started
        self._reading: BoardReading | None = None  # done, not yet picked up
        self._given_up = False  # the slot's read was abandoned or timed out: freed when it returns
        self._submitted_ns = 0
        self._closed = False
        self.failures = 0
        self.last_failure = ""
        self.reads = 0  # reads done on the worker
        self.waits = 0  # takes that had to wait for the worker (simulation only)
        _open_workers.add(self)

    @property
    def reader(self) -> BoardReaderPort:
        return self._reader

    @property
    def state(self) -> ReadsState:
        with self._cv:
            if self._closed:
                return ReadsState.CLOSED
            if self._slot is None:
                return ReadsState.IDLE
            if self._given_up:
                return ReadsState.STUCK
            return ReadsState.DONE if self._reading is not None else ReadsState.READING

    def submit(self, t_ns: int, image: np.ndarray) -> int | None:
        with self._cv:
            if self._closed or self._slot is not None:
                return None
            self._tickets += 1
            self._slot = self._tickets
            self._image, self._reading, self._given_up = image, None, False
            self._submitted_ns = int(t_ns)
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
                self._thread.start()
            self._cv.notify_all()
            return self._slot

    def take(self, t_ns: int, ticket: int) -> BoardReading | None:
        delay = self.handover_after_ns
        with self._cv:
            if ticket != self._slot or self._given_up or t_ns <= self._submitted_ns:
                return None
            if delay is not None:
                if t_ns - self._submitted_ns < delay:
                    return None
                if self._reading is None:
                    self.waits += 1
                    self._cv.wait_for(lambda: self._reading is not None or self._closed, self.wait_timeout_s)
            reading = self._reading
            if reading is None:
                if delay is None or self._closed:
                    return None
                # The reader has not answered within the guard: the frame reads as unknown.
                self._given_up = True
                problem = f"the board reader did not answer within {self.wait_timeout_s:g} s"
                self.failures += 1
                self.last_failure = problem
                return BoardReading.unreadable(problem)
            self._slot, self._reading = None, None
            return reading

    def abandon(self, ticket: int) -> None:
        with self._cv:
            if ticket != self._slot:
                return
            if self._image is not None or self._reading is not None:  # not started, or done
                self._slot, self._image, self._reading = None, None, None
            else:
                self._given_up = True  # being read: the slot is freed when it returns

    def close(self, timeout_s: float = 2.0) -> None:
        """Stop the worker (a read under way is let finish, up to `timeout_s`)."""
        with self._cv:
            self._closed = True
            self._image = None
            self._cv.notify_all()
            thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout_s)
        _open_workers.discard(self)

    def _run(self) -> None:
        cv = self._cv
        while True:
            with cv:
                cv.wait_for(lambda: self._image is not None or self._closed, IDLE_EXIT_S)
                if self._closed:
                    return
                if self._image is None:  # idle: the thread ends, the next `submit` starts one
                    self._thread = None
                    return
                image, self._image = self._image, None
                ticket = self._slot
            assert image is not None
            failure = ""
            try:
                reading = self._reader.read(image)
            except Exception as exc:  # a reader that raises must never stop the worker
                reading = failed_reading(exc)
                failure = reading.problem or ""
            with cv:
                self.reads += 1
                if failure:
                    self.failures += 1
                    self.last_failure = failure
                if self._slot == ticket and self._given_up:
                    self._slot, self._given_up = None, False  # nobody waits for it any more
                elif self._slot == ticket:
                    self._reading = reading
                cv.notify_all()


# Workers still open when the interpreter exits are closed first, so no reader thread is cut off
# in the middle of OpenCV.
_open_workers: weakref.WeakSet[BoardReadWorker] = weakref.WeakSet()


@atexit.register
def _close_open_workers() -> None:
    for worker in list(_open_workers):
        worker.close(timeout_s=0.5)
