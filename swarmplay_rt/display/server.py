"""A small web server for the exhibition display, running inside the kiosk process.

The tick loop calls `DisplayServer.publish(snapshot)` at turn boundaries and for telemetry.
Publishing is one attribute assignment: the loop never takes a lock, never waits for a browser and
never serialises anything. One server thread does all the rest with non-blocking sockets and a
selector: it reads request heads, answers them, turns each new snapshot into JSON once and writes
it to every event stream. No client can hold that thread, so none can lock out the others:
- a request head must arrive whole within `HEAD_TIMEOUT_S`; at the connection cap the oldest
  connection still sending its head is dropped to make room (idle sockets cannot fill the server);
- an answer must be taken within `WRITE_TIMEOUT_S`;
- event streams get a heartbeat every `SSE_PING_S`; a stream whose reader has stopped reading (its
  data stays queued in the kernel across `STALL_PINGS` heartbeats) is closed, as is one older than
  `STREAM_MAX_AGE_S` (the browser reconnects by itself); at the stream cap the most stalled (else
  the oldest) stream makes room for the new one.

Endpoints (GET and HEAD; other methods 405 unless a route allows them):
- `/` and `/visitor`: the visitor page; `/operator`: the operator page;
- `/static/<name>`: the pages' scripts and style sheet, held in memory (never a file path lookup);
  `/static/messages.js` is the visitor texts of the chosen language (`display.messages`);
- `/api/snapshot`: the latest snapshot as JSON, with the server's `boot_id`;
- `/api/events`: server-sent events, one `snapshot` event per new snapshot plus a `ping` now and then;
- more pages through `add_route(path, handler)` (a handler takes a `Request`, returns a `Response`);
- with a survey desk attached (`attach_survey`, the kiosk's questionnaire): `/survey`, the tablet's
  page; `GET /api/survey` and `/api/study`; and the server's one input, `POST /api/survey`.

Defences, for a page that strangers' phones could reach if it were ever bound to a public address:
loopback by default (and then only loopback Host headers, against DNS rebinding), a bounded
request head, no request bodies (unless a route asks for a small one), generic error bodies (no
paths, no tracebacks), explicit Content-Type with nosniff, and a Content-Security-Policy that
allows only the server's own scripts.
"""

from __future__ import annotations

import contextlib
import fcntl
import ipaddress
import json
import logging
import secrets
import selectors
import socket
import termios
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from http import HTTPStatus
from importlib import resources
from urllib.parse import urlsplit

from swarmplay_rt.display.messages import DEFAULT_LANGUAGE, messages_script
from swarmplay_rt.display.snapshot import DisplaySnapshot
from swarmplay_rt.display.survey import MAX_BODY_BYTES, SurveyDesk

_log = logging.getLogger("swarmplay.display")

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8321

MAX_REQUEST_HEAD_BYTES = 16 * 1024
"""Request line plus headers; a browser's GET is well under 2 KiB."""

MAX_REQUEST_LINE_BYTES = 8 * 1024

HEAD_TIMEOUT_S = 5.0
"""A connection must deliver its whole request head (and any body) this soon after it opened."""

WRITE_TIMEOUT_S = 10.0
"""An answer not taken by the client within this time is dropped with its connection."""

SSE_POLL_S = 0.05
"""How often the server looks for a new snapshot: the loop never signals, it only assigns."""

SSE_PING_S = 2.0
"""Heartbeat period of the event streams: the page notices a dead server, the server a dead page."""

SSE_RETRY_MS = 1000
"""What EventSource waits before reconnecting (after a process restart, for instance)."""

STALL_PINGS = 3
"""Heartbeats in a row with data still queued and not shrinking: the reader is gone; close."""

STREAM_MAX_AGE_S = 600.0
"""An event stream is closed after this long; the browser reconnects at once (with its last id)."""

STREAM_BUFFER_BYTES = 256 * 1024
"""Bytes an event stream may have waiting in the server for a slow reader before it is closed."""

PAGES = {"visitor": "/", "operator": "/operator", "survey": "/survey"}

_CONTENT_TYPES = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
}

_SECURITY_HEADERS = (
    ("X-Content-Type-Options", "nosniff"),
    ("X-Frame-Options", "DENY"),
    ("Referrer-Policy", "no-referrer"),
    (
        "Content-Security-Policy",
        "default-src 'none'; script-src 'self'; style-src 'self'; connect-src 'self'; "
        "img-src 'self'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'",
    ),
)

_LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})


@dataclass(frozen=True, slots=True)
class Request:
    """One parsed request: method, path (no query), query string, headers (lower-case names), body."""

    method: str
    path: str
    query: str
    headers: dict[str, str]
    body: bytes = b""
    client: str = ""  # the peer's address, for per-client limits


@dataclass(frozen=True, slots=True)
class Response:
    """What a route answers: status, body, Content-Type and any further headers."""

    status: int = 200
    body: bytes = b""
    content_type: str = "text/plain; charset=utf-8"
    headers: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True, slots=True)
class _Route:
    handler: Callable[[Request], Response]
    methods: tuple[str, ...]
    max_body: int


def _load_static(lang: str) -> dict[str, tuple[bytes, str]]:
    """The pages and their assets, read once at start: URL path -> (body, Content-Type)."""
    folder = resources.files("swarmplay_rt.display") / "static"
    files: dict[str, tuple[bytes, str]] = {}
    for entry in folder.iterdir():
        suffix = "." + entry.name.rsplit(".", 1)[-1] if "." in entry.name else ""
        if entry.is_file() and suffix in _CONTENT_TYPES:
            files[f"/static/{entry.name}"] = (entry.read_bytes(), _CONTENT_TYPES[suffix])
    files["/static/messages.js"] = (messages_script(lang).encode("utf-8"), _CONTENT_TYPES[".js"])
    files["/"] = files["/static/visitor.html"]
    files["/visitor"] = files["/static/visitor.html"]
    files["/operator"] = files["/static/operator.html"]
    return files


class _CaselessHeaders(Mapping[str, str]):
    """The request's headers (stored lower-case) looked up by any spelling of their names."""

    def __init__(self, headers: dict[str, str]) -> None:
        self._headers = headers

    def __getitem__(self, name: str) -> str:
        return self._headers[name.lower()]

    def __iter__(self) -> Iterator[str]:
        return iter(self._headers)

    def __len__(self) -> int:
        return len(self._headers)


def _peer_address(sock: socket.socket) -> str:
    try:
        return str(sock.getpeername()[0])
    except OSError:
        return ""


def _is_loopback(host: str) -> bool:
    if host in _LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _host_name(header: str) -> str:
    name = header.strip()
    if name.startswith("["):
        return name[1 : name.find("]")] if "]" in name else name
    return name.rsplit(":", 1)[0] if name.count(":") == 1 else name


def _unsent_bytes(sock: socket.socket) -> int:
    """Bytes the kernel still holds for the peer (Linux TIOCOUTQ); 0 where it cannot tell."""
    try:
        buf = fcntl.ioctl(sock.fileno(), termios.TIOCOUTQ, b"\0\0\0\0")
    except OSError:
        return 0
    return int.from_bytes(buf, "little", signed=True)


def _error_bytes(status: HTTPStatus, method: str = "GET") -> bytes:
    """A short, fixed plain-text answer: the status phrase and nothing from the request or the code."""
    body = f"{status.value} {status.phrase}\n".encode("ascii")
    extra: list[tuple[str, str]] = []
    if status is HTTPStatus.METHOD_NOT_ALLOWED:
        extra.append(("Allow", "GET, HEAD"))
    if status is HTTPStatus.SERVICE_UNAVAILABLE:
        extra.append(("Retry-After", "5"))
    return _answer_bytes(status.value, body, "text/plain; charset=utf-8", extra, head_only=method == "HEAD")


def _answer_bytes(
    status: int,
    body: bytes,
    content_type: str,
    extra: list[tuple[str, str]] | tuple[tuple[str, str], ...] = (),
    *,
    head_only: bool = False,
    length: bool = True,
) -> bytes:
    phrase = HTTPStatus(status).phrase
    lines = [
        f"HTTP/1.0 {status} {phrase}",
        "Server: SwarmPlay-display",
        f"Content-Type: {content_type}",
        "Cache-Control: no-store",
        "Connection: close",
    ]
    lines += [f"{name}: {value}" for name, value in _SECURITY_HEADERS]
    lines += [f"{name}: {value}" for name, value in extra]
    if length:
        lines.append(f"Content-Length: {len(body)}")
    head = ("\r\n".join(lines) + "\r\n\r\n").encode("latin-1")
    return head if head_only else head + body


@dataclass(eq=False)
class _Conn:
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


class DisplayServer:
    """Serves the visitor and operator pages and the latest published snapshot.

    host / port: where to listen; loopback by default; port 0 picks a free port (start() returns
    the bound one). max_connections: open connections at once (at the cap, the oldest one still
    sending its request head is dropped for a new one). max_event_streams: concurrent event
    streams (0: none, the pages poll). lang: the visitor page's language (`display.messages`).
    """

    def __init__(
        self,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        *,
        max_connections: int = 1024,
        max_event_streams: int = 64,
        lang: str = DEFAULT_LANGUAGE,
    ) -> None:
        if max_connections < 1:
            raise ValueError("max_connections must be at least 1")
        if not 0 <= port <= 65535:
            raise ValueError(f"port must be 0..65535, got {port}")
        self.host = host
        self.port = port
        self.max_connections = max_connections
        self.max_event_streams = max(0, max_event_streams)
        self.lang = lang
        self.boot_id = secrets.token_hex(8)
        self.loopback_only = _is_loopback(host.strip("[]").lower())
        self.static_files = _load_static(lang)
        self.latest: DisplaySnapshot = DisplaySnapshot(seq=-1, t_ns=0, phase="starting")
        self.stopping = False
        self.routes: dict[str, _Route] = {}
        self.evicted = 0  # connections dropped to make room (half-sent heads, stalled streams)
        self._json_cache: tuple[DisplaySnapshot, bytes] | None = None
        self._listener: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._conns: dict[int, _Conn] = {}
        self._selector: selectors.BaseSelector | None = None
        self.bound_port: int | None = None

    # --- called by the loop ---------------------------------------------------------------

    def publish(self, snapshot: DisplaySnapshot) -> None:
        """Make `snapshot` the one served. O(1), never blocks: a single reference assignment."""
        self.latest = snapshot

    # --- extension ------------------------------------------------------------------------

    def add_route(
        self,
        path: str,
        handler: Callable[[Request], Response],
        *,
        methods: tuple[str, ...] = ("GET", "HEAD"),
        max_body: int = 0,
    ) -> None:
        """Serve `path` with `handler` (called on the server thread: keep it short, never block).

        methods: the methods it answers (others get 405). max_body: the largest request body in
        bytes it accepts (a larger one is 413); 0 refuses bodies.
        """
        if not path.startswith("/"):
            raise ValueError(f"a route path starts with '/', got {path!r}")
        self.routes[path] = _Route(handler, tuple(m.upper() for m in methods), int(max_body))

    def attach_survey(self, desk: SurveyDesk) -> None:
        """Serve the survey page and take its answers through `desk` (the server's one input).

        `/survey` is the tablet's page; `GET /api/survey` the questionnaire waiting to be answered,
        `POST /api/survey` the answers (checked by the desk: same origin, type, size, rate, a one-time
        token); `GET /api/study` the study's group counts for the operator page.
        """
        page = self.static_files.get("/static/survey.html")
        if page is not None:
            self.static_files["/survey"] = page

        def survey_api(request: Request) -> Response:
            if request.method == "POST":
                status, body = desk.handle_post(
                    _CaselessHeaders(request.headers), lambda size: request.body[:size], request.client
                )
                return Response(int(status), body, "application/json")
            return Response(200, desk.pending_json(), "application/json")

        self.add_route("/api/survey", survey_api, methods=("GET", "HEAD", "POST"), max_body=MAX_BODY_BYTES)
        self.add_route("/api/study", lambda _r: Response(200, desk.study_json(), "application/json"))

    # --- lifecycle ------------------------------------------------------------------------

    def start(self) -> int:
        """Bind and serve on a daemon thread; returns the bound port. Raises OSError if it cannot bind."""
        if self._listener is not None:
            return self.bound_port or self.port
        host = self.host.strip("[]")
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        listener = socket.socket(family, socket.SOCK_STREAM)
        try:
            listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            listener.bind((host, self.port))
            listener.listen(128)
            listener.setblocking(False)
        except BaseException:
            listener.close()
            raise
        self.stopping = False
        self._listener = listener
        self.bound_port = int(listener.getsockname()[1])
        self._selector = selectors.DefaultSelector()
        self._selector.register(listener, selectors.EVENT_READ, None)
        self._thread = threading.Thread(target=self._serve, name="display-http", daemon=True)
        self._thread.start()
        _log.info("display at %s", self.url())
        return self.bound_port

    def stop(self, *, drain_s: float = 1.0) -> None:
        """Stop serving and close every connection. Idempotent.

        Open event streams first get the latest snapshot (waiting up to `drain_s` seconds for them
        to take it), so the last thing a session published (its final tally) reaches the screens.
        """
        if self._thread is not None and drain_s > 0:
            deadline = time.monotonic() + drain_s
            while time.monotonic() < deadline and not self._drained():
                time.sleep(SSE_POLL_S)
        self.stopping = True
        thread, self._thread = self._thread, None
        if thread is not None:
            thread.join(timeout=2.0)
        listener, self._listener = self._listener, None
        if listener is not None:
            with contextlib.suppress(OSError):
                listener.close()

    def _drained(self) -> bool:
        latest = self.latest.seq
        return all(c.last_seq == latest and not c.out for c in list(self._conns.values()) if c.stream)

    def __enter__(self) -> DisplayServer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def url(self, page: str = "visitor") -> str:
        """The address of a page ("visitor" or "operator") for a browser on this machine."""
        if page not in PAGES:
            raise ValueError(f"unknown page {page!r}: one of {', '.join(PAGES)}")
        host = self.host.strip("[]")
        if host in ("0.0.0.0", ""):
            host = "127.0.0.1"
        elif host == "::":
            host = "::1"
        if ":" in host:
            host = f"[{host}]"
        port = self.bound_port if self.bound_port is not None else self.port
        return f"http://{host}:{port}{PAGES[page]}"

    @property
    def open_connections(self) -> int:
        return len(self._conns)

    @property
    def open_streams(self) -> int:
        return sum(c.stream for c in list(self._conns.values()))

    def snapshot_json(self, snapshot: DisplaySnapshot | None = None) -> bytes:
        """The JSON of a snapshot (the latest by default), built once per snapshot on the server thread."""
        snap = self.latest if snapshot is None else snapshot
        cached = self._json_cache
        if cached is not None and cached[0] is snap:
            return cached[1]
        data = snap.to_json_dict()
        data["boot_id"] = self.boot_id
        data["lang"] = self.lang
        body = json.dumps(data, allow_nan=False, separators=(",", ":")).encode("utf-8")
        self._json_cache = (snap, body)
        return body

    # --- the server thread ----------------------------------------------------------------

    def _serve(self) -> None:
        selector = self._selector
        assert selector is not None
        try:
            while not self.stopping:
                for key, mask in selector.select(timeout=SSE_POLL_S):
                    if key.data is None:
                        self._accept()
                        continue
                    conn: _Conn = key.data
                    try:
                        if mask & selectors.EVENT_READ:
                            self._on_read(conn)
                        if mask & selectors.EVENT_WRITE and conn.sock.fileno() >= 0:
                            self._flush(conn)
                    except Exception:  # one client's trouble is never the others'
                        _log.debug("display connection failed", exc_info=True)
                        self._close(conn)
                self._push_snapshot()
                self._sweep(time.monotonic())
        finally:
            for conn in list(self._conns.values()):
                self._close(conn)
            selector.close()

    def _accept(self) -> None:
        listener = self._listener
        assert listener is not None and self._selector is not None
        while True:
            try:
                sock, _ = listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # out of file descriptors, say: make room and try at the next event
                self._evict_one_pending()
                return
            sock.setblocking(False)
            if len(self._conns) >= self.max_connections and not self._evict_one_pending():
                with contextlib.suppress(OSError):
                    sock.send(_error_bytes(HTTPStatus.SERVICE_UNAVAILABLE))
                sock.close()
                continue
            conn = _Conn(sock, time.monotonic())
            self._conns[sock.fileno()] = conn
            self._selector.register(sock, selectors.EVENT_READ, conn)

    def _evict_one_pending(self) -> bool:
        """Drop the oldest connection that has not finished sending its request head."""
        pending = [c for c in self._conns.values() if not c.answered]
        if not pending:
            return False
        self._close(min(pending, key=lambda c: c.opened))
        self.evicted += 1
        return True

    def _on_read(self, conn: _Conn) -> None:
        try:
            data = conn.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            self._close(conn)
            return
        if not data:
            if conn.answered and conn.out and not conn.stream:
                conn.peer_done = True  # a half-close after the request: the answer still goes out
                assert self._selector is not None
                self._selector.modify(conn.sock, selectors.EVENT_WRITE, conn)
                return
            self._close(conn)  # the peer closed: a closed tab frees its stream at once
            return
        if conn.answered:
            return  # nothing more is read from a connection once it has its answer
        conn.inbox += data
        self._try_request(conn)

    def _try_request(self, conn: _Conn) -> None:
        inbox = conn.inbox
        end = inbox.find(b"\r\n\r\n")
        sep = 4
        if end < 0:
            end, sep = inbox.find(b"\n\n"), 2
        line_end = inbox.find(b"\n")
        if (line_end < 0 and len(inbox) > MAX_REQUEST_LINE_BYTES) or line_end > MAX_REQUEST_LINE_BYTES:
            self._answer(conn, _error_bytes(HTTPStatus.REQUEST_URI_TOO_LONG))
            return
        if end < 0:
            if len(inbox) > MAX_REQUEST_HEAD_BYTES:
                self._answer(conn, _error_bytes(HTTPStatus.REQUEST_HEADER_FIELDS_TOO_LARGE))
            return
        if end > MAX_REQUEST_HEAD_BYTES:
            self._answer(conn, _error_bytes(HTTPStatus.REQUEST_HEADER_FIELDS_TOO_LARGE))
            return
        head = bytes(inbox[:end]).decode("latin-1")
        lines = head.replace("\r\n", "\n").split("\n")
        parts = lines[0].split()
        if len(parts) != 3 or not parts[2].startswith("HTTP/"):
            self._answer(conn, _error_bytes(HTTPStatus.BAD_REQUEST))
            return
        method, target, _ = parts
        headers: dict[str, str] = {}
        for line in lines[1:]:
            name, colon, value = line.partition(":")
            if not colon or not name.strip():
                self._answer(conn, _error_bytes(HTTPStatus.BAD_REQUEST, method))
                return
            headers[name.strip().lower()] = value.strip()
        split = urlsplit(target)
        route = self.routes.get(split.path)
        methods = route.methods if route is not None else ("GET", "HEAD")
        max_body = route.max_body if route is not None else 0
        if method not in methods:
            self._answer(conn, _error_bytes(HTTPStatus.METHOD_NOT_ALLOWED, method))
            return
        if not self._host_allowed(headers.get("host")):
            self._answer(conn, _error_bytes(HTTPStatus.FORBIDDEN, method))
            return
        length_text = headers.get("content-length", "0") or "0"
        if "transfer-encoding" in headers:  # chunked bodies are not taken: send a Content-Length
            self._answer(conn, _error_bytes(HTTPStatus.LENGTH_REQUIRED, method))
            return
        if not length_text.isdigit() or int(length_text) > max_body:
            self._answer(conn, _error_bytes(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, method))
            return
        length = int(length_text)
        body_start = end + sep
        if len(inbox) - body_start < length:
            return  # the body is still coming (within the same head deadline)
        request = Request(
            method,
            split.path,
            split.query,
            headers,
            bytes(inbox[body_start : body_start + length]),
            _peer_address(conn.sock),
        )
        conn.inbox = bytearray()
        self._dispatch(conn, request, route)

    def _host_allowed(self, host: str | None) -> bool:
        """Bound to loopback, answer only to loopback names: a rebinding web page gets nothing."""
        if not self.loopback_only or host is None:
            return True  # HTTP/1.0 clients may omit it; they reached a loopback socket anyway
        return _is_loopback(_host_name(host).lower())

    def _dispatch(self, conn: _Conn, request: Request, route: _Route | None) -> None:
        head_only = request.method == "HEAD"
        try:
            if route is not None:
                answer = route.handler(request)
                data = _answer_bytes(
                    answer.status, answer.body, answer.content_type, answer.headers, head_only=head_only
                )
            elif request.path == "/api/snapshot":
                data = _answer_bytes(200, self.snapshot_json(), "application/json", head_only=head_only)
            elif request.path == "/api/events":
                self._open_stream(conn, head_only)
                return
            elif request.path in self.static_files:
                body, content_type = self.static_files[request.path]
                data = _answer_bytes(200, body, content_type, head_only=head_only)
            else:
                data = _error_bytes(HTTPStatus.NOT_FOUND, request.method)
        except Exception:
            # Logged here with the traceback; the client only ever sees a generic 500.
            _log.exception("display request failed: %s %s", request.method, request.path)
            data = _error_bytes(HTTPStatus.INTERNAL_SERVER_ERROR, request.method)
        self._answer(conn, data)

    def _answer(self, conn: _Conn, data: bytes) -> None:
        conn.answered = True
        conn.out += data
        self._flush(conn)

    def _open_stream(self, conn: _Conn, head_only: bool) -> None:
        if self.max_event_streams == 0 or (
            self.open_streams >= self.max_event_streams and not self._evict_one_stream()
        ):
            self._answer(conn, _error_bytes(HTTPStatus.SERVICE_UNAVAILABLE))
            return
        data = _answer_bytes(
            200, b"", "text/event-stream; charset=utf-8", (("X-Accel-Buffering", "no"),), length=False
        )
        if head_only:
            self._answer(conn, data)
            return
        conn.answered = conn.stream = True
        conn.last_ping = time.monotonic()
        conn.opened = conn.last_ping
        conn.out += data + f"retry: {SSE_RETRY_MS}\n\n".encode("ascii")
        self._send_snapshot(conn, self.latest)

    def _evict_one_stream(self) -> bool:
        streams = [c for c in self._conns.values() if c.stream]
        if not streams:
            return False
        victim = max(streams, key=lambda c: (c.stall_pings, len(c.out), -c.opened))
        self._close(victim)
        self.evicted += 1
        return True

    def _send_snapshot(self, conn: _Conn, snap: DisplaySnapshot) -> None:
        try:
            payload = self.snapshot_json(snap)
        except Exception:
            _log.exception("display snapshot %d could not be serialised", snap.seq)
            conn.last_seq = snap.seq
            return
        conn.out += b"event: snapshot\nid: %d\ndata: " % snap.seq + payload + b"\n\n"
        conn.last_seq = snap.seq
        self._flush(conn)

    def _push_snapshot(self) -> None:
        latest = self.latest
        for conn in [c for c in self._conns.values() if c.stream and c.last_seq != latest.seq]:
            self._send_snapshot(conn, latest)

    def _flush(self, conn: _Conn) -> None:
        if conn.sock.fileno() < 0:
            return
        if conn.out:
            try:
                sent = conn.sock.send(conn.out)
            except (BlockingIOError, InterruptedError):
                sent = 0
            except OSError:
                self._close(conn)
                return
            del conn.out[:sent]
        selector = self._selector
        assert selector is not None
        if conn.out:
            if conn.write_since is None:
                conn.write_since = time.monotonic()
            events = selectors.EVENT_WRITE if conn.peer_done else selectors.EVENT_READ | selectors.EVENT_WRITE
            selector.modify(conn.sock, events, conn)
            if conn.stream and len(conn.out) > STREAM_BUFFER_BYTES:
                self._close(conn)  # a reader this far behind is not reading
        else:
            conn.write_since = None
            if conn.answered and not conn.stream:
                self._close(conn)  # HTTP/1.0: one answer per connection
                return
            selector.modify(conn.sock, selectors.EVENT_READ, conn)

    def _sweep(self, now: float) -> None:
        for conn in list(self._conns.values()):
            if conn.sock.fileno() < 0:
                continue
            if not conn.answered:
                if now - conn.opened > HEAD_TIMEOUT_S:
                    self._close(conn)  # half-sent or silent: its slot goes to someone else
            elif conn.write_since is not None and now - conn.write_since > WRITE_TIMEOUT_S:
                self._close(conn)
            elif conn.stream:
                if now - conn.opened > STREAM_MAX_AGE_S:
                    self._close(conn)
                elif now - conn.last_ping >= SSE_PING_S:
                    self._heartbeat(conn, now)

    def _heartbeat(self, conn: _Conn, now: float) -> None:
        unsent = _unsent_bytes(conn.sock) + len(conn.out)
        if unsent > 0 and unsent >= conn.last_unsent:
            conn.stall_pings += 1
        else:
            conn.stall_pings = 0
        conn.last_unsent = unsent
        if conn.stall_pings >= STALL_PINGS:
            self._close(conn)
            self.evicted += 1
            return
        conn.last_ping = now
        conn.out += b"event: ping\ndata: {}\n\n"
        self._flush(conn)

    def _close(self, conn: _Conn) -> None:
        sock = conn.sock
        fd = sock.fileno()
        if fd < 0:
            return
        self._conns.pop(fd, None)
        if self._selector is not None:
            with contextlib.suppress(KeyError, ValueError, OSError):
                self._selector.unregister(sock)
        with contextlib.suppress(OSError):
            sock.close()
