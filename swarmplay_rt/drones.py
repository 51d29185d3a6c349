"""The drone roster: calib/drones.toml, which Crazyflie is which drone and which Vicon body tracks it.

Drone numbers are the ones people read (1..n, painted on the drone); inside the loop drone `number`
is index `number - 1` of every per-drone array (MocapFrame, SetpointBatch, LinkStatus).

The file also holds the radio settings, the motion-capture connection and the battery level a
drone needs before a game. Every mistake in it raises InputError naming the file, the entry and
the field, in operator words.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarmplay_rt import bounded
from swarmplay_rt.errors import InputError

FORMAT_VERSION = 1
MOCAP_TYPES = ("vicon", "vrpn", "optitrack", "qualisys", "mock")
_RADIO_URI = re.compile(
    r"^radio://(?P<dongle>[0-9A-Fa-f]+)/(?P<channel>\d+)(/(?P<rate>250K|1M|2M))?(/(?P<addr>[0-9A-Fa-f]{1,10}))?$"
)
_ANY_URI = re.compile(r"^[a-z][a-z0-9+.-]*://\S+$")


@dataclass(frozen=True, slots=True)
class DroneSpec:
    """One Crazyflie. number: 1-based drone number; uri: its cflib link URI; rigid_body: its mocap name."""

    number: int
    uri: str
    rigid_body: str

    @property
    def index(self) -> int:
        """Position of this drone in the loop's per-drone arrays."""
        return self.number - 1


@dataclass(frozen=True, slots=True)
class RadioSettings:
    """How the radio adapter talks to the drones (rates in hertz, times in the unit of the name)."""

    send_rate_hz: float = 100.0
    link_timeout_ms: float = 100.0
    connect_timeout_s: float = 10.0
    reconnect_interval_s: float = 1.0
    submit_timeout_ms: float = 250.0
    battery_log_period_ms: int = 100
    toc_cache_dir: str | None = None


@dataclass(frozen=True, slots=True)
class MocapSettings:
    """The motion-capture connection. options: extra motioncapture.connect() settings, as strings."""

    type: str = "vicon"
    host: str = ""
    expected_rate_hz: float = 100.0
    connect_timeout_s: float = 5.0
    latency_ms: float = 0.0
    options: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class BatterySettings:
    """ready_v: the resting voltage (pm.vbat, on the pad) a drone needs to be sent into a game."""

    ready_v: float = 3.8


@dataclass(frozen=True, slots=True)
class DronesConfig:
    drones: tuple[DroneSpec, ...]
    radio: RadioSettings
    mocap: MocapSettings
    battery: BatterySettings
    source: str = "drones.toml"

    @property
    def uris(self) -> tuple[str, ...]:
        return tuple(d.uri for d in self.drones)

    @property
    def rigid_bodies(self) -> tuple[str, ...]:
        return tuple(d.rigid_body for d in self.drones)

    def __len__(self) -> int:
        return len(self.drones)


def load_drones(path: Path | str) -> DronesConfig:
    """Read and check calib/drones.toml. Raises InputError if it is missing or wrong."""
    path = Path(path)
    source = str(path)
    if not path.exists():
        raise InputError(
            "file not found (copy calib/drones.toml from the repository and edit it)", source=source
        )
    data = bounded.load_toml(path, "drones file")  # bounded: size, UTF-8, depth (bounded.py)
    return parse_drones(data, source=source)


def parse_drones(data: Mapping[str, Any], *, source: str = "drones.toml") -> DronesConfig:
    """Check an already-parsed drones table (the contents of drones.toml)."""
    _only_keys(data, {"format_version", "radio", "mocap", "battery", "drone"}, "the file", source)
    version = data.get("format_version")
    if version != FORMAT_VERSION:
        raise InputError(f"format_version must be {FORMAT_VERSION}, found {version!r}", source=source)
    radio = _parse_radio(_table(data, "radio", source), source)
    mocap = _parse_mocap(_table(data, "mocap", source), source)
    battery = _parse_battery(_table(data, "battery", source), source)

    entries = data.get("drone")
    if not isinstance(entries, list) or not entries:
        raise InputError("needs at least one [[drone]] entry (number, uri, rigid_body)", source=source)
    drones = [_parse_drone(entry, i, source) for i, entry in enumerate(entries)]
    drones.sort(key=lambda d: d.number)
    numbers = [d.number for d in drones]
    if numbers != list(range(1, len(drones) + 1)):
        raise InputError(
            f"drone numbers must be 1..{len(drones)} with none missing or repeated, found {numbers}",
            source=source,
        )
    _unique([d.uri for d in drones], "uri", source)
    _unique([d.rigid_body for d in drones], "rigid_body", source)
    return DronesConfig(tuple(drones), radio, mocap, battery, source)


# ---------------------------------------------------------------------------------------------


def _parse_drone(entry: Any, position: int, source: str) -> DroneSpec:
    where = f"[[drone]] entry {position + 1}"
    if not isinstance(entry, Mapping):
        raise InputError(f"{where} must be a table", source=source)
    _only_keys(entry, {"number", "uri", "rigid_body"}, where, source)
    number = entry.get("number")
    if not isinstance(number, int) or isinstance(number, bool) or number < 1:
        raise InputError(f"{where}: number must be a whole number from 1, found {number!r}", source=source)
    where = f"drone {number}"
    uri = entry.get("uri")
    if not isinstance(uri, str) or not _ANY_URI.match(uri):
        raise InputError(
            f"{where}: uri must look like radio://0/80/2M/E7E7E7E701, found {uri!r}", source=source
        )
    if uri.startswith("radio://"):
        match = _RADIO_URI.match(uri)
        if not match:
            raise InputError(
                f"{where}: uri {uri!r} is not radio://DONGLE/CHANNEL/RATE/ADDRESS "
                "(for example radio://0/80/2M/E7E7E7E701)",
                source=source,
            )
        channel = int(match["channel"])
        if channel > 125:
            raise InputError(f"{where}: radio channel {channel} is out of range 0..125", source=source)
    body = entry.get("rigid_body")
    if not isinstance(body, str) or not body.strip():
        raise InputError(
            f"{where}: rigid_body must be the drone's object name in the mocap software", source=source
        )
    return DroneSpec(number=number, uri=uri, rigid_body=body)


def _parse_radio(table: Mapping[str, Any], source: str) -> RadioSettings:
    where = "[radio]"
    _only_keys(
        table,
        {
            "send_rate_hz",
            "link_timeout_ms",
            "connect_timeout_s",
            "reconnect_interval_s",
            "submit_timeout_ms",
            "battery_log_period_ms",
            "toc_cache_dir",
        },
        where,
        source,
    )
    defaults = RadioSettings()
    cache = table.get("toc_cache_dir", defaults.toc_cache_dir)
    if cache is not None and (not isinstance(cache, str) or not cache):
        raise InputError(f"{where}: toc_cache_dir must be a folder path", source=source)
    period = _number(
        table,
        "battery_log_period_ms",
        defaults.battery_log_period_ms,
        low=10,
        high=2540,
        where=where,
        source=source,
    )
    return RadioSettings(
        send_rate_hz=_number(
            table, "send_rate_hz", defaults.send_rate_hz, low=10, high=500, where=where, source=source
        ),
        link_timeout_ms=_number(
            table, "link_timeout_ms", defaults.link_timeout_ms, low=20, high=1000, where=where, source=source
        ),
        connect_timeout_s=_number(
            table,
            "connect_timeout_s",
            defaults.connect_timeout_s,
            low=1,
            high=120,
            where=where,
            source=source,
        ),
        reconnect_interval_s=_number(
            table,
            "reconnect_interval_s",
            defaults.reconnect_interval_s,
            low=0.1,
            high=60,
            where=where,
            source=source,
        ),
        submit_timeout_ms=_number(
            table,
            "submit_timeout_ms",
            defaults.submit_timeout_ms,
            low=20,
            high=450,
            where=where,
            source=source,
        ),
        battery_log_period_ms=int(period),
        toc_cache_dir=cache,
    )


def _parse_mocap(table: Mapping[str, Any], source: str) -> MocapSettings:
    where = "[mocap]"
    _only_keys(
        table,
        {"type", "host", "expected_rate_hz", "connect_timeout_s", "latency_ms", "options"},
        where,
        source,
    )
    defaults = MocapSettings()
    kind = table.get("type", defaults.type)
    if kind not in MOCAP_TYPES:
        raise InputError(
            f"{where}: type must be one of {', '.join(MOCAP_TYPES)}, found {kind!r}", source=source
        )
    host = table.get("host", "")
    if not isinstance(host, str):
        raise InputError(f"{where}: host must be a host name or IP address in quotes", source=source)
    if kind != "mock" and not host:
        raise InputError(
            f"{where}: host is needed for a {kind} system (the IP address of its PC)", source=source
        )
    options = table.get("options", {})
    if not isinstance(options, Mapping) or not all(
        isinstance(v, str | int | float | bool) for v in options.values()
    ):
        raise InputError(f"{where}: options must be a table of simple values", source=source)
    return MocapSettings(
        type=kind,
        host=host,
        expected_rate_hz=_number(
            table, "expected_rate_hz", defaults.expected_rate_hz, low=1, high=2000, where=where, source=source
        ),
        connect_timeout_s=_number(
            table,
            "connect_timeout_s",
            defaults.connect_timeout_s,
            low=0.1,
            high=120,
            where=where,
            source=source,
        ),
        latency_ms=_number(
            table, "latency_ms", defaults.latency_ms, low=0, high=200, where=where, source=source
        ),
        options={str(k): _option_text(v) for k, v in options.items()},
    )


def _parse_battery(table: Mapping[str, Any], source: str) -> BatterySettings:
    where = "[battery]"
    _only_keys(table, {"ready_v"}, where, source)
    return BatterySettings(
        ready_v=_number(
            table, "ready_v", BatterySettings().ready_v, low=3.0, high=4.35, where=where, source=source
        )
    )


def _option_text(value: str | int | float | bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def _table(data: Mapping[str, Any], key: str, source: str) -> Mapping[str, Any]:
    table = data.get(key, {})
    if not isinstance(table, Mapping):
        raise InputError(f"[{key}] must be a table", source=source)
    return table


def _only_keys(table: Mapping[str, Any], allowed: set[str], where: str, source: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise InputError(
            f"{where}: unknown setting {', '.join(unknown)} (known: {', '.join(sorted(allowed))})",
            source=source,
        )


def _number(
    table: Mapping[str, Any], key: str, default: float, *, low: float, high: float, where: str, source: str
) -> float:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not low <= value <= high:
        raise InputError(
            f"{where}: {key} must be a number from {low:g} to {high:g}, found {value!r}", source=source
        )
    return float(value)


def _unique(values: list[str], name: str, source: str) -> None:
    seen: set[str] = set()
    for value in values:
        if value in seen:
            raise InputError(
                f"two drones share the {name} {value!r}; each drone needs its own", source=source
            )
        seen.add(value)
