"""A Crazyflie firmware stand-in behind a CRTP link driver, in process, for "fake://" URIs.

cflib's `Crazyflie` connects to it through its production path (`open_link(uri)` ->
`cflib.crtp.get_link_driver` -> the driver's connect / send_packet / receive_packet), and cflib's
own threads (incoming packet handler, parameter updater, ping) do the real connection set-up
against it: the protocol version, the log and parameter tables (TOC version 2), memories, parameter
values, log blocks. Every packet is kept as cflib encoded it (`FakeFirmware.packets`). The CRTP
ports and commands answered are those of crazyflie-firmware (src/modules/src/crtp*.c, log.c,
param_logic.c) as cflib 0.1.34 asks for them (cflib/crazyflie/toc.py, log.py, param.py, mem/).

Used where a Crazyradio is absent: the radio tests and `swarmplay bench` (the loop beside the
radio adapter's threads). Fault knobs: `silent` (nothing answers), `answer_tables`, a gate that
blocks sends on one port (a weak link), `fail_link` (cflib's "too many packets lost").

    with fake_crazyflies(["fake://cf1", "fake://cf2"]) as firmwares:
        radio = CflibRadio(["fake://cf1", "fake://cf2"], clock)
"""

from __future__ import annotations

import contextlib
import queue
import struct
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import cflib.crtp
from cflib.crtp.crtpdriver import CRTPDriver
from cflib.crtp.crtpstack import CRTPPacket
from cflib.crtp.exceptions import WrongUriType

PORT_PARAM, PORT_COMMANDER, PORT_MEM, PORT_LOG = 2, 3, 4, 5
PORT_LOCALIZATION, PORT_GENERIC, PORT_SUPERVISOR, PORT_PLATFORM, PORT_LINK = 6, 7, 9, 13, 15

LOG_FLOAT, LOG_UINT16 = 0x07, 0x02
PARAM_UINT8, PARAM_UINT16, PARAM_FLOAT = 0x08, 0x09, 0x06
PARAM_PACK = {PARAM_UINT8: "<B", PARAM_UINT16: "<H", PARAM_FLOAT: "<f"}
LOG_PACK = {LOG_FLOAT: "<f", LOG_UINT16: "<H"}

StatsCallback = Callable[[dict[str, float]], None]
ErrorCallback = Callable[[str], None]


class FakeFirmware:
    """Answers the CRTP requests cflib 0.1.34 makes while connecting, logging and setting parameters."""

    def __init__(self, protocol_version: int = 12, vbat: float = 4.05) -> None:
        self.protocol_version = protocol_version
        self.answer_tables = True  # False: a drone that answers pings but never sends its tables
        self.log_vars: list[tuple[str, str, int, float]] = [
            ("pm", "vbat", LOG_FLOAT, vbat),
            ("pm", "state", LOG_UINT16, 0),
        ]
        self.params: list[list[Any]] = [  # [group, name, type, value]
            ["ring", "effect", PARAM_UINT8, 0],
            ["ring", "solidRed", PARAM_UINT8, 0],
            ["ring", "solidGreen", PARAM_UINT8, 0],
            ["ring", "solidBlue", PARAM_UINT8, 0],
            ["sound", "effect", PARAM_UINT8, 0],
            ["sound", "freq", PARAM_UINT16, 0],
            ["stabilizer", "estimator", PARAM_UINT8, 2],
        ]
        self.lock = threading.Lock()
        self.sent: list[tuple[int, bytes]] = []  # (header byte, payload) as cflib handed them to the link
        self.in_queue: queue.Queue[CRTPPacket] = queue.Queue()
        self.silent = False
        self.log_blocks: dict[int, list[tuple[int, int]]] = {}  # id -> [(toc id, fetch type)]
        self.started_blocks: set[int] = set()
        self.link_stats_cb: StatsCallback | None = None
        self.link_error_cb: ErrorCallback | None = None
        # Blocking sends: packets on `block_port` wait at the gate while it is closed.
        self.block_port: int | None = None
        self.gate = threading.Event()
        self.gate.set()
        self.blocked_in_send = threading.Event()
        self.idle_receives = 0  # receive waits that found nothing while silent

    # --- what the tests read ---

    def packets(self, header: int | None = None) -> list[bytes]:
        with self.lock:
            return [data for h, data in self.sent if header is None or h == header]

    def param_value(self, group: str, name: str) -> float:
        with self.lock:
            return next(p[3] for p in self.params if p[0] == group and p[1] == name)

    # --- what the tests do ---

    def emit_log(self) -> None:
        """Send one log-data packet for every started block (the firmware does this each period)."""
        for block_id in sorted(self.started_blocks):
            payload = bytes([block_id, 1, 0, 0])
            for toc_id, fetch in self.log_blocks[block_id]:
                payload += struct.pack(LOG_PACK[fetch], self.log_vars[toc_id][3])
            self._reply(PORT_LOG, 2, payload)

    def report_link_quality(self, percent: float) -> None:
        with self.lock:
            if self.link_stats_cb is not None and not self.silent:
                self.link_stats_cb({"link_quality": percent})

    def go_silent(self) -> None:
        with self.lock:
            self.silent = True
            self.idle_receives = 0

    def fail_link(self) -> None:
        """What cflib's radio driver does after 100 lost packets."""
        callback = self.link_error_cb
        assert callback is not None
        callback("Too many packets lost")

    # --- the link side ---

    def attach(self, stats_cb: StatsCallback | None, error_cb: ErrorCallback | None) -> None:
        with self.lock:
            self.link_stats_cb = stats_cb
            self.link_error_cb = error_cb
            self.silent = False

    def receive(self, wait: float, link_closed: Callable[[], bool]) -> CRTPPacket | None:
        # Waits in short slices so that a closed link lets cflib's incoming thread go at once.
        end = time.monotonic() + (wait if wait >= 0 else 3600.0)
        try:
            while True:
                try:
                    return self.in_queue.get(wait != 0, 0.01)
                except queue.Empty:
                    with self.lock:
                        if self.silent:
                            self.idle_receives += 1
                    if wait == 0 or link_closed() or time.monotonic() >= end:
                        raise
        except queue.Empty:
            return None

    def handle(self, pk: CRTPPacket) -> None:
        data = bytes(pk.data)
        with self.lock:
            self.sent.append((pk.header, data))
        if self.block_port is not None and pk.port == self.block_port and not self.gate.is_set():
            self.blocked_in_send.set()
            self.gate.wait()
            self.blocked_in_send.clear()
        with self.lock:
            if self.silent:
                return
            if self.link_stats_cb is not None:
                self.link_stats_cb({"link_quality": 100.0})
        self._answer(pk.port, pk.channel, data)

    def _reply(self, port: int, channel: int, payload: bytes) -> None:
        with self.lock:
            if self.silent:
                return
        self.in_queue.put(CRTPPacket((port << 4) | channel, payload))

    def _answer(self, port: int, channel: int, data: bytes) -> None:
        if port == PORT_LINK and channel == 1 and data[:1] == b"\x00":
            self._reply(PORT_LINK, 1, b"Bitcraze Crazyflie")
        elif port == PORT_LINK and channel == 0:
            self._reply(PORT_LINK, 0, data)  # ping echo
        elif port == PORT_PLATFORM and channel == 1 and data[:1] == b"\x00":
            self._reply(PORT_PLATFORM, 1, bytes([0, self.protocol_version]))
        elif port in (PORT_LOG, PORT_PARAM) and channel == 0:
            if self.answer_tables:
                self._answer_toc(port, data)
        elif port == PORT_LOG and channel == 1:
            self._answer_log_settings(data)
        elif port == PORT_PARAM and channel == 1:
            toc_id = struct.unpack("<H", data[:2])[0]
            _, _, kind, value = self.params[toc_id]
            self._reply(PORT_PARAM, 1, data[:2] + b"\x00" + struct.pack(PARAM_PACK[kind], value))
        elif port == PORT_PARAM and channel == 2:
            toc_id = struct.unpack("<H", data[:2])[0]
            kind = self.params[toc_id][2]
            with self.lock:
                self.params[toc_id][3] = struct.unpack(PARAM_PACK[kind], data[2:])[0]
            self._reply(PORT_PARAM, 2, data)
        elif port == PORT_MEM and channel == 0 and data[:1] == b"\x01":
            self._reply(PORT_MEM, 0, bytes([1, 0]))  # no memories

    def _answer_toc(self, port: int, data: bytes) -> None:
        entries = (
            [(g, n, kind) for g, n, kind, _ in self.log_vars]
            if port == PORT_LOG
            else [(g, n, kind) for g, n, kind, _ in self.params]
        )
        if data[0] == 3:  # TOC info, version 2
            crc = 0x5A5A0000 + port
            self._reply(port, 0, bytes([3]) + struct.pack("<HI", len(entries), crc) + bytes([16, 128]))
        elif data[0] == 2:  # TOC item, version 2
            index = data[1] | data[2] << 8
            group, name, kind = entries[index]
            item = bytes([kind]) + group.encode() + b"\x00" + name.encode() + b"\x00"
            self._reply(port, 0, bytes([2]) + struct.pack("<H", index) + item)

    def _answer_log_settings(self, data: bytes) -> None:
        command = data[0]
        if command == 5:  # reset
            self.log_blocks.clear()
            self.started_blocks.clear()
            self._reply(PORT_LOG, 1, bytes([5, 0, 0]))
        elif command == 6:  # create block, version 2: (type, id lo, id hi) per variable
            block_id = data[1]
            items = data[2:]
            self.log_blocks[block_id] = [
                (items[i + 1] | items[i + 2] << 8, items[i] & 0x0F) for i in range(0, len(items), 3)
            ]
            self._reply(PORT_LOG, 1, bytes([6, block_id, 0]))
        elif command == 3:  # start
            self.started_blocks.add(data[1])
            self._reply(PORT_LOG, 1, bytes([3, data[1], 0]))
        elif command in (2, 4):  # delete, stop
            self.started_blocks.discard(data[1])
            self._reply(PORT_LOG, 1, bytes([command, data[1], 0]))


FIRMWARES: dict[str, FakeFirmware] = {}


class FakeLink(CRTPDriver):
    """A CRTP link to a FakeFirmware: what cflib calls on a link (see cflib/crtp/crtpdriver.py)."""

    def __init__(self, firmware: FakeFirmware | None = None) -> None:
        super().__init__()
        self.needs_resending = False  # like a safelink radio: cflib arms no resend timers
        self.firmware = firmware
        self.closed = False

    def connect(
        self, uri: str, radio_link_statistics_callback: StatsCallback, link_error_callback: ErrorCallback
    ) -> None:
        if not uri.startswith("fake://"):
            raise WrongUriType("not a fake URI")
        self.firmware = FIRMWARES[uri]
        self.firmware.attach(radio_link_statistics_callback, link_error_callback)

    def send_packet(self, pk: CRTPPacket) -> bool:
        assert self.firmware is not None
        if not self.closed:
            self.firmware.handle(pk)
        return True

    def receive_packet(self, wait: float = 0) -> CRTPPacket | None:
        if self.closed or self.firmware is None:
            if wait:
                time.sleep(min(abs(wait), 0.01))
            return None
        return self.firmware.receive(wait, lambda: self.closed)

    def get_name(self) -> str:
        return "fake"

    def close(self) -> None:
        self.closed = True


@contextlib.contextmanager
def fake_crazyflies(uris: Sequence[str], **firmware_options: Any) -> Iterator[list[FakeFirmware]]:
    """A FakeFirmware behind each of `uris` ("fake://..."), the driver registered first in cflib's
    list for the duration (cflib's own drivers, registered later, stay behind it)."""
    firmwares = []
    for uri in uris:
        if not uri.startswith("fake://"):
            raise ValueError(f"not a fake URI: {uri!r}")
        firmwares.append(FakeFirmware(**firmware_options))
        FIRMWARES[uri] = firmwares[-1]
    cflib.crtp.CLASSES.insert(0, FakeLink)
    try:
        yield firmwares
    finally:
        for fw in firmwares:
            fw.gate.set()
        cflib.crtp.CLASSES.remove(FakeLink)
        for uri in uris:
            FIRMWARES.pop(uri, None)
