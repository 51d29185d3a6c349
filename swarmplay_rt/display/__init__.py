"""The exhibition display: a read-only web page for visitors and a status page for the operator.

The tick loop publishes an immutable `DisplaySnapshot` at turn boundaries (and telemetry at a low
rate) to a `DisplayServer`; the server's own threads serialise it and serve it to browsers.
"""

from swarmplay_rt.display.snapshot import (
    CameraStatus,
    DisplaySnapshot,
    DroneStatus,
    LoopStatus,
)

__all__ = ["CameraStatus", "DisplaySnapshot", "DroneStatus", "LoopStatus"]
