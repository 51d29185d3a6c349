"""The display server's connections: non-blocking sockets on one selector, and the limits that keep
any one client from holding the server thread or its slots.

- a request head must arrive whole within `HEAD_TIMEOUT_S`; at the connection cap the oldest
  connection still sending its head is dropped to make room (idle sockets cannot fill the server);
- an answer must be taken within `WRITE_TIMEOUT_S`;
- event streams get a heartbeat every `SSE_PING_S`; a stream whose reader has stopped reading (its
  data stays queued in the kernel across `STALL_PINGS` heartbeats) is closed, as is one older than
  `STREAM_MAX_AGE_S` (the browser reconnects by itself); at the stream cap the most stalled (else
  the oldest) stream makes room for the new one.

Only the server thread calls into a `ConnectionPool`.
"""

from __future__ import annotations

import contextlib
import fcntl
import selectors
import socket
import termios
import time
from dataclasses import dataclass, field
from http import HTTPStatus

from swarmplay_rt.display.http import error_bytes

HEAD_TIMEOUT_S = 5.0
"""A connection must deliver its whole request head (and any body) this soon after it opened."""

WRITE_TIMEOUT_S = 10.0
"""An answer not taken by the client within this time is dropped with its connection."""

SSE_PING_S = 2.0
"""Heartbeat period of the event streams: the page notices a dead server, the server a dead page."""

STALL_PINGS = 3
"""Heartbeats in a row with data still queued and not shrinking: the reader is gone; close."""

STREAM_MAX_AGE_S = 600.0
"""An event stream is closed after this long; the browser reconnects at once (with its last id)."""

STREAM_BUFFER_BYTES = 256 * 1024
"""Bytes an event stream may have waiting in the server for a slow reader before it is closed."""


@dataclass(eq=False)
class Conn:
    """One client connection: what it sent, what waits to be sent, and its stream's state."""

    sock: socket.socket
    opened: float
    inbox: bytearray = field(default_factory=bytearray)
    out: bytearray = field(default_factory=bytearray)
    answered: bool = False  # the request was read; only writing remains (or streaming)
    stream: bool = False
    write_since: float | None = None
    last_ping: float = 0.0
    stall_pings: int = 0
    last_unsent: int = 0
    last_seq: int | None = None
    peer_done: bool = False  # the client shut its sending side: finish writing, read no more


def peer_address(sock: socket.socket) -> str:
    try:
        return str(sock.getpeername()[0])
    except OSError:
        return ""


def unsent_bytes(sock: socket.socket) -> int:
    """Bytes the kernel still holds for the peer (Linux TIOCOUTQ); 0 where it cannot tell."""
    try:
        buf = fcntl.ioctl(sock.fileno(), termios.TIOCOUTQ, b"\0\0\0\0")
    except OSError:
        return 0
    return int.from_bytes(buf, "little", signed=True)


class ConnectionPool:
    """The open connections of the listening socket, on one selector (the listener's key carries
    no data; a connection's key carries its `Conn`). max_connections: open at once."""

    def __init__(self, max_connections: int) -> None:
        self.max_connections = max_connections
        self.conns: dict[int, Conn] = {}
        self.evicted = 0  # connections dropped to make room (half-sent heads, stalled streams)
        self._listener: socket.socket | None = None
        self._selector: selectors.BaseSelector | None = None

    def listen(self, listener: socket.socket) -> None:
        """Take connections from `listener` (bound, listening, non-blocking) on a new selector."""
        self._listener = listener
        self._selector = selectors.DefaultSelector()
        self._selector.register(listener, selectors.EVENT_READ, None)

    @property
    def selector(self) -> selectors.BaseSelector:
        assert self._selector is not None, "listen() first"
        return self._selector

    def streams(self) -> list[Conn]:
        return [c for c in list(self.conns.values()) if c.stream]

    def accept(self) -> None:
        """Take every waiting connection (at the cap, one still sending its head makes room)."""
        listener = self._listener
        assert listener is not None, "listen() first"
        while True:
            try:
                sock, _ = listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # out of file descriptors, say: make room and try at the next event
                self.evict_one_pending()
                return
            sock.setblocking(False)
            if len(self.conns) >= self.max_connections and not self.evict_one_pending():
                with contextlib.suppress(OSError):
                    sock.send(error_bytes(HTTPStatus.SERVICE_UNAVAILABLE))
                sock.close()
                continue
            conn = Conn(sock, time.monotonic())
            self.conns[sock.fileno()] = conn
            self.selector.register(sock, selectors.EVENT_READ, conn)

    def evict_one_pending(self) -> bool:
        """Drop the oldest connection that has not finished sending its request head."""
        pending = [c for c in self.conns.values() if not c.answered]
        if not pending:
            return False
        self.close(min(pending, key=lambda c: c.opened))
        self.evicted += 1
        return True

    def evict_one_stream(self) -> bool:
        """Drop the most stalled event stream (else the one with most waiting, else the oldest)."""
        streams = [c for c in self.conns.values() if c.stream]
        if not streams:
            return False
        victim = max(streams, key=lambda c: (c.stall_pings, len(c.out), -c.opened))
        self.close(victim)
        self.evicted += 1
        return True

    def receive(self, conn: Conn) -> bool:
        """Read what the client sent into `conn.inbox`; True when there is new request data to
        look at (the connection may have been closed or half-closed instead)."""
        try:
            data = conn.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return False
        except OSError:
            self.close(conn)
            return False
        if not data:
            if conn.answered and conn.out and not conn.stream:
                conn.peer_done = True  # a half-close after the request: the answer still goes out
                self.selector.modify(conn.sock, selectors.EVENT_WRITE, conn)
                return False
            self.close(conn)  # the peer closed: a closed tab frees its stream at once
            return False
        if conn.answered:
            return False  # nothing more is read from a connection once it has its answer
        conn.inbox += data
        return True

    def answer(self, conn: Conn, data: bytes) -> None:
        """Send `data` as the connection's answer (it is closed once the answer has gone)."""
        conn.answered = True
        conn.out += data
        self.flush(conn)

    def flush(self, conn: Conn) -> None:
        """Send what the socket takes now; wait for it to take the rest (or close an answered
        plain connection, HTTP/1.0, once all has gone)."""
        if conn.sock.fileno() < 0:
            return
        if conn.out:
            try:
                sent = conn.sock.send(conn.out)
            except (BlockingIOError, InterruptedError):
                sent = 0
            except OSError:
                self.close(conn)
                return
            del conn.out[:sent]
        selector = self.selector
        if conn.out:
            if conn.write_since is None:
                conn.write_since = time.monotonic()
            events = selectors.EVENT_WRITE if conn.peer_done else selectors.EVENT_READ | selectors.EVENT_WRITE
            selector.modify(conn.sock, events, conn)
            if conn.stream and len(conn.out) > STREAM_BUFFER_BYTES:
                self.close(conn)  # a reader this far behind is not reading
        else:
            conn.write_since = None
            if conn.answered and not conn.stream:
                self.close(conn)  # HTTP/1.0: one answer per connection
                return
            selector.modify(conn.sock, selectors.EVENT_READ, conn)

    def sweep(self, now: float) -> None:
        """Close what overstayed its limit; send the streams' heartbeats."""
        for conn in list(self.conns.values()):
            if conn.sock.fileno() < 0:
                continue
            if not conn.answered:
                if now - conn.opened > HEAD_TIMEOUT_S:
                    self.close(conn)  # half-sent or silent: its slot goes to someone else
            elif conn.write_since is not None and now - conn.write_since > WRITE_TIMEOUT_S:
                self.close(conn)
            elif conn.stream:
                if now - conn.opened > STREAM_MAX_AGE_S:
                    self.close(conn)
                elif now - conn.last_ping >= SSE_PING_S:
                    self.heartbeat(conn, now)

    def heartbeat(self, conn: Conn, now: float) -> None:
        unsent = unsent_bytes(conn.sock) + len(conn.out)
        if unsent > 0 and unsent >= conn.last_unsent:
            conn.stall_pings += 1
        else:
            conn.stall_pings = 0
        conn.last_unsent = unsent
        if conn.stall_pings >= STALL_PINGS:
            self.close(conn)
            self.evicted += 1
            return
        conn.last_ping = now
        conn.out += b"event: ping\ndata: {}\n\n"
        self.flush(conn)

    def close(self, conn: Conn) -> None:
        sock = conn.sock
        fd = sock.fileno()
        if fd < 0:
            return
        self.conns.pop(fd, None)
        if self._selector is not None:
            with contextlib.suppress(KeyError, ValueError, OSError):
                self._selector.unregister(sock)
        with contextlib.suppress(OSError):
            sock.close()

    def close_all(self) -> None:
        """Close every connection and the selector (the listener is its owner's to close)."""
        for conn in list(self.conns.values()):
            self.close(conn)
        self.selector.close()
        self._listener = None
