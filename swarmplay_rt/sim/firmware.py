"""How a Crazyflie reads cflib's attitude setpoints: the bytes on the radio and the firmware's decode.

The simulated drones never see the loop's `SetpointBatch`. The simulated radio turns each setpoint
into the packet cflib's `Commander.send_setpoint` would put on the air, and the simulated firmware
decodes that packet as the real one does, so a sign or unit mistake in the controller shows up in
simulation exactly as it would on a real drone.

Sources (crazyflie-firmware tag 2026.08, commit 2a18fc29; cflib 0.1.34):
- cflib/crazyflie/commander.py:75-97, `send_setpoint(roll, pitch, yawrate, thrust)`: thrust must be
  0..0xFFFF, x-mode off (the default), payload `struct.pack('<fffH', roll, -pitch, yawrate, thrust)`
  on port COMMANDER (3) channel 0; cflib/crtp/crtpstack.py: header = (port << 4) | 0x0C | channel,
  so 0x3C.
- src/modules/src/crtp_commander_rpyt.c:
  - 38-39: MIN_THRUST 1000, MAX_THRUST 60000;
  - 125-130: the thrust lock: set while the commander priority is "disabled" (only at boot since
    the watchdog moved to the supervisor), released by a packet with thrust 0;
  - 135-139: thrust 0 while locked or below MIN_THRUST, else capped at MAX_THRUST;
  - 192-194, 202-204 (angle mode, the default for roll and pitch): attitude.roll and
    attitude.pitch are the packet's values, unchanged;
  - 211-218 (rate mode, the default for yaw): attitudeRate.yaw = -packet yaw ("legacy rate input
    is inverted").
- src/modules/src/controller/controller_pid.c:87-88: attitudeDesired.yaw integrates attitudeRate.yaw
  (yaw counter-clockwise positive seen from above, world z up).
- src/modules/src/controller/position_controller_pid.c:251-252: the firmware's own position
  controller sets attitude.pitch = -PID(vx) and attitude.roll = -PID(vy): attitude.pitch < 0 (nose
  down) accelerates towards +x, attitude.roll < 0 towards +y. With cflib's negation: a positive cflib
  pitch is nose down and accelerates +x at yaw 0; a positive cflib roll accelerates -y.
- src/modules/src/supervisor.c:58-59 and 481-487: the setpoint watchdog, COMMANDER_WDT_TIMEOUT_STABILIZE
  500 ms and COMMANDER_WDT_TIMEOUT_SHUTDOWN 2000 ms of setpoint age; 625-634: past 500 ms the drone
  levels (roll = pitch = 0, yaw rate 0) and keeps its thrust ("Keep Z as it is");
  supervisor_state_machine.c:195-207, 286-295, 316-324: past 2000 ms a flying drone goes to
  "exception free fall" and then "locked": motors off until the drone is rebooted.

- Restart: cflib/utils/power_switch.py `PowerSwitch.stm_power_cycle`: stm_power_down (the nRF51
  cuts the STM32 and the decks: motors stop), time.sleep(1), stm_power_up; the STM32 boots as at
  power-on (the supervisor starts unlocked, crtp_commander_rpyt.c's thrust lock set again). The
  time the boot and the reconnection take, 2 s on top of cflib's 1 s, is a stated assumption.

The simulated firmware's internal attitude keeps the firmware's own legacy sign: pitch positive =
nose up (attitude.pitch), roll positive = right side down, yaw counter-clockwise.
"""

from __future__ import annotations

import struct
from typing import Any

from swarmplay_rt.units import NS_PER_MS

CRTP_PORT_COMMANDER = 0x03
CRTP_CHANNEL_RPYT = 0
# cflib/crtp/crtpstack.py: (port << 4) | 0x0C | channel (bits 2-3 kept set for the bootloader).
RPYT_HEADER = (CRTP_PORT_COMMANDER << 4) | 0x0C | CRTP_CHANNEL_RPYT
# struct CommanderCrtpLegacyValues (crtp_commander_rpyt.c:44-50): float roll, pitch, yaw; uint16 thrust.
RPYT_PACKET = struct.Struct("<fffH")
THRUST_RAW_MAX = 0xFFFF
MIN_THRUST = 1000  # crtp_commander_rpyt.c:38
MAX_THRUST = 60000  # crtp_commander_rpyt.c:39
WDT_STABILIZE_NS = 500 * NS_PER_MS  # supervisor.c:58
WDT_SHUTDOWN_NS = 2000 * NS_PER_MS  # supervisor.c:59
# cflib's stm_power_cycle sleeps 1 s between off and on; boot and reconnection about 2 s more.
RESTART_NS = 3000 * NS_PER_MS


def cflib_setpoint_payload(roll_deg: float, pitch_deg: float, yaw_rate_dps: float, thrust: int) -> bytes:
    """The payload of `Commander.send_setpoint(roll, pitch, yawrate, thrust)` (cflib 0.1.34,
    commander.py:75-97, x-mode off), byte for byte; sent with header RPYT_HEADER."""
    if thrust > THRUST_RAW_MAX or thrust < 0:
        raise ValueError("Thrust must be between 0 and 0xFFFF")
    return RPYT_PACKET.pack(roll_deg, -pitch_deg, yaw_rate_dps, thrust)


ZERO_PAYLOAD = cflib_setpoint_payload(0.0, 0.0, 0.0, 0)


def decode_rpyt(payload: bytes) -> tuple[float, float, float, int]:
    """The packet's fields as the firmware stores them (crtp_commander_rpyt.c, angle mode for roll
    and pitch, rate mode for yaw): attitude.roll (deg), attitude.pitch (deg, positive nose up),
    attitudeRate.yaw (deg/s, counter-clockwise positive) and the raw thrust 0..65535."""
    roll, pitch, yaw, thrust = RPYT_PACKET.unpack(payload)
    return roll, pitch, -yaw, thrust


def setpoint_thrust(raw_thrust: int, thrust_locked: bool) -> int:
    """setpoint.thrust from the packet's thrust (crtp_commander_rpyt.c:135-139)."""
    if thrust_locked or raw_thrust < MIN_THRUST:
        return 0
    return min(raw_thrust, MAX_THRUST)


def power_down(physics: Any, drone: int) -> None:
    """The STM32 loses power (the start of `stm_power_cycle`): motors stop at once."""
    physics.estopped[drone] = True


def boot(physics: Any, drone: int, never_ns: int) -> None:
    """The STM32 boots again: the supervisor unlocked, the thrust lock set (released by the next
    zero-thrust setpoint, crtp_commander_rpyt.c:125-130), no setpoint yet."""
    physics.estopped[drone] = False
    physics.thrust_locked[drone] = True
    physics.sp_roll_deg[drone] = physics.sp_pitch_deg[drone] = physics.sp_yaw_rate_dps[drone] = 0.0
    physics.sp_thrust[drone] = 0.0
    physics.sp_time_ns[drone] = never_ns


__all__ = [
    "MAX_THRUST",
    "MIN_THRUST",
    "RESTART_NS",
    "RPYT_HEADER",
    "WDT_SHUTDOWN_NS",
    "WDT_STABILIZE_NS",
    "ZERO_PAYLOAD",
    "boot",
    "cflib_setpoint_payload",
    "decode_rpyt",
    "power_down",
    "setpoint_thrust",
]
