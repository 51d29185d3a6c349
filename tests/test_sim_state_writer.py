"""The simulated world's state file: the snapshot handed over at `close` is the one on disk, even
when the writer thread is still writing an older one at that moment (a race a loaded machine hits)."""

from __future__ import annotations

import json
import threading

from swarmplay_rt.sim import saved_state


def test_close_during_a_slow_write_still_leaves_the_final_snapshot(tmp_path, monkeypatch):
    taken = iter(range(1, 100))
    monkeypatch.setattr(saved_state, "snapshot", lambda rig: {"n": next(taken)})
    first_write_started = threading.Event()
    release_first_write = threading.Event()
    real_write = saved_state.SimStateWriter._write

    def slow_first_write(self, state):
        if state["n"] == 1:
            first_write_started.set()
            release_first_write.wait(timeout=10.0)
        real_write(self, state)

    monkeypatch.setattr(saved_state.SimStateWriter, "_write", slow_first_write)
    path = tmp_path / "world.json"
    writer = saved_state.SimStateWriter(path, rig=None)
    writer._hand_over()  # snapshot 1, now being written slowly
    assert first_write_started.wait(timeout=10.0)
    closer = threading.Thread(target=writer.close)
    closer.start()  # hands over snapshot 2 while 1 is still being written
    while writer._latest is None and closer.is_alive():
        pass
    release_first_write.set()
    closer.join(timeout=10.0)
    assert json.loads(path.read_text()) == {"n": 2}
    assert writer.writes == 2
