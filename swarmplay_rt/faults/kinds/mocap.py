"""Faults of the motion capture: drones unseen for a moment or for good, frames that lie."""

from __future__ import annotations

import numpy as np

from swarmplay_rt.events import EventKind
from swarmplay_rt.faults.kinds.base import Fault, Verdict
from swarmplay_rt.faults.kinds.landing import SentHomeSpareFlies
from swarmplay_rt.match.flight_port import DronePhase
from swarmplay_rt.ports import MocapFrame
from swarmplay_rt.units import NS_PER_MS as MS
from swarmplay_rt.units import NS_PER_S


class MocapDropout(Fault):
    """Hold on the prediction while unseen (HOLD_POSE), then carry on to the goal."""

    name = "mocap_dropout_one"
    every_drone = False
    blocked_ns = 200 * MS

    def fire(self, t_ns: int) -> bool:
        d = self.inj.drone_in(DronePhase.TRANSIT, over_board=False)
        if d is None:
            return False
        self.run.drone = d
        blocked = self.inj.sim.mocap.blocked
        if self.every_drone:
            blocked[:] = True
        else:
            blocked[d] = True
        self._undo.append(lambda: blocked.__setitem__(slice(None), False))
        self.until_ns = t_ns + self.blocked_ns
        return True

    def judge(self, t_ns: int) -> Verdict | None:
        d = self.drone
        if self.released_ns is None:
            return None
        held = self.saw(EventKind.HOLD_POSE, d)
        if not held and t_ns - self.released_ns > 2 * NS_PER_S:
            return False, f"drone {d + 1} did not hold while unseen"
        arrived = self.saw(EventKind.LANDED_ON_CELL, d, self.released_ns) or self.saw(
            EventKind.HOME_ON_PAD, d, self.released_ns
        )
        if held and arrived:
            ok = self.no_internal_error()
            return ok, f"drone {d + 1} held on its prediction, then flew on to its goal"
        return None


class MocapDropoutAll(MocapDropout):
    name = "mocap_dropout_all"
    every_drone = True


class MocapLost(SentHomeSpareFlies):
    name = "mocap_lost_one"
    landing_kind = EventKind.POSE_LOST_BLIND

    def apply(self, d: int, t_ns: int) -> None:
        blocked = self.inj.sim.mocap.blocked
        blocked[d] = True
        self._undo.append(lambda: blocked.__setitem__(slice(None), False))
        self.until_ns = t_ns + 800 * MS

    def judge(self, t_ns: int) -> Verdict | None:
        """Either branch of the definition: seen again while still in the air, the drone is
        replanned from where it is and flies on to its own cell (REPLANNED before it came down,
        then LANDED_ON_CELL and its move); or it comes down blind and is sent home, a spare flying."""
        d = self.drone
        blind = self.first(EventKind.POSE_LOST_BLIND, d)
        if blind is not None:
            replanned = self.first(EventKind.REPLANNED, d, blind.t_ns)
            landed = self.first(EventKind.LANDED_ON_CELL, d, blind.t_ns)
            if replanned is not None and (landed is None or replanned.t_ns < landed.t_ns):
                movers = self.moves_since(self.fired_ns)
                if landed is not None and movers:
                    ok = movers[0] == d
                    return (
                        ok,
                        f"drone {d + 1}: pose lost, landing blind; seen again in the air, "
                        "flew on to its cell",
                    )
                # Not on its cell (yet): it may still come down elsewhere, go home, a spare flying.
        return super().judge(t_ns)


class CorruptFrames(Fault):
    """Frames that lie about one flying drone for a few frames (passed through the injector)."""

    frames = 3

    def fire(self, t_ns: int) -> bool:
        d = self.inj.drone_in(DronePhase.TRANSIT)
        if d is None:
            return False
        self.run.drone = d
        self.left = self.frames
        self.last_seq: int | None = None
        self.rejected_before = int(self.inj.rig.flight.est.outliers_rejected)
        self.inj.frame_hook = self.corrupt
        self._undo.append(lambda: setattr(self.inj, "frame_hook", None))
        return True

    def step(self, t_ns: int) -> None:
        if self.left <= 0 and self.released_ns is None:
            self.release()
            self.released_ns = t_ns

    def corrupt(self, frame: MocapFrame) -> MocapFrame:
        if self.left <= 0:
            return frame
        d = self.drone
        if self.last_seq != frame.seq:
            self.last_seq = frame.seq
            # A frame the drone is missing from (a dropout of the simulated mocap) carries no
            # lie to the filter: it does not count towards the frames corrupted.
            if frame.seen[d]:
                self.left -= 1
        pos = frame.positions_m.copy()
        quat = frame.quaternions_xyzw.copy()
        seen = frame.seen.copy()
        self.lie(d, pos, quat, seen)
        return MocapFrame(frame.timestamp_ns, frame.seq, pos, quat, seen)

    def lie(self, d: int, pos: np.ndarray, quat: np.ndarray, seen: np.ndarray) -> None:
        raise NotImplementedError

    def arrived(self) -> bool:
        d, t0 = self.drone, self.released_ns
        return self.saw(EventKind.LANDED_ON_CELL, d, t0) or self.saw(EventKind.HOME_ON_PAD, d, t0)


class MocapOutlier(CorruptFrames):
    """Gated out (the filter's rejection count), and the flight goes on undisturbed."""

    name = "mocap_outlier"
    frames = 3

    def lie(self, d: int, pos: np.ndarray, quat: np.ndarray, seen: np.ndarray) -> None:
        pos[d, 0] += 0.25

    def judge(self, t_ns: int) -> Verdict | None:
        if self.released_ns is None:
            return None
        d = self.drone
        rejected = int(self.inj.rig.flight.est.outliers_rejected) - self.rejected_before
        if rejected < self.frames:
            return False, f"only {rejected} of {self.frames} outlier frames gated out"
        if self.saw(EventKind.POSE_LOST_BLIND, d) or self.saw(EventKind.HOLD_POSE, d):
            return False, f"drone {d + 1}'s flight was disturbed by the outliers"
        if self.arrived():
            return self.no_internal_error(), f"{rejected} outlier frames gated out; drone {d + 1} flew on"
        return None


class MocapNan(CorruptFrames):
    """NaN poses count as missing: HOLD_POSE, then the flight goes on."""

    name = "mocap_nan"
    frames = 15

    def lie(self, d: int, pos: np.ndarray, quat: np.ndarray, seen: np.ndarray) -> None:
        pos[d] = np.nan
        quat[d] = np.nan
        seen[d] = True  # a broken source that claims to see the body

    def judge(self, t_ns: int) -> Verdict | None:
        if self.released_ns is None:
            return None
        d = self.drone
        held = self.saw(EventKind.HOLD_POSE, d)
        if not held and t_ns - self.released_ns > 2 * NS_PER_S:
            return False, f"drone {d + 1} did not hold on NaN poses"
        if held and self.arrived():
            return self.no_internal_error(), f"drone {d + 1} held on NaN poses, then flew on"
        return None
