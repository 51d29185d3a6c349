"""A small read-only web server for the exhibition display, running inside the kiosk process.

The tick loop calls `DisplayServer.publish(snapshot)` at turn boundaries (and for telemetry at a
low rate). Publishing is one attribute assignment: the loop never takes a lock, never waits for a
browser and never serialises anything. The server's own threads read the latest snapshot, turn it
into JSON once per snapshot (cached by identity) and serve it.

Endpoints (GET and HEAD only; any other method is 405):
- `/` and `/visitor`: the visitor page; `/operator`: the operator page;
- `/static/<name>`: the pages' scripts and style sheet, held in memory (never a file path lookup);
- `/api/snapshot`: the latest snapshot as JSON, with the server's `boot_id`;
- `/api/events`: server-sent events, one `snapshot` event per new snapshot plus a `ping` now and then.
With a survey desk attached (`attach_survey`, the kiosk's questionnaire): `/survey`, the tablet's
page; `GET /api/survey` and `/api/study`; and the server's one input, `POST /api/survey` (checked
by the desk: same origin, size, rate, a one-time token; see display/survey.py).

Defences, for a page that strangers' phones could reach if it were ever bound to a public address:
loopback by default (and then only loopback Host headers, against DNS rebinding), a bounded
request head, no request bodies, a cap on concurrent connections and on event streams, socket
timeouts, generic error bodies (no paths, no tracebacks), explicit Content-Type with nosniff, and a
Content-Security-Policy that allows only the server's own scripts.
"""

from __future__ import annotations

import contextlib
import http.client
import ipaddress
import json
import logging
import secrets
import select
import socket
import threading
import time
from collections.abc import Callable
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any, ClassVar
from urllib.parse import urlsplit

from swarmplay_rt.display.snapshot import DisplaySnapshot

_log = logging.getLogger("swarmplay.display")

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8321

MAX_REQUEST_HEAD_BYTES = 16 * 1024
"""Request line plus headers; a browser's GET is well under 2 KiB."""

SOCKET_TIMEOUT_S = 10.0
"""A client that sends nothing (or reads nothing) for this long loses its connection and its slot."""

SSE_POLL_S = 0.05
"""How often an event stream looks for a new snapshot: the loop never signals, it only assigns."""

SSE_PING_S = 2.0
"""Keep-alive event period: lets the page notice a dead server and a dead page free its slot."""

SSE_RETRY_MS = 1000
"""What EventSource waits before reconnecting (after a process restart, for instance)."""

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
        "img-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'",
    ),
)

_LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})


def _load_static() -> dict[str, tuple[bytes, str]]:
    """The pages and their assets, read once at start: URL path -> (body, Content-Type)."""
    folder = resources.files("swarmplay_rt.display") / "static"
    files: dict[str, tuple[bytes, str]] = {}
    for entry in folder.iterdir():
        suffix = "." + entry.name.rsplit(".", 1)[-1] if "." in entry.name else ""
        if entry.is_file() and suffix in _CONTENT_TYPES:
            files[f"/static/{entry.name}"] = (entry.read_bytes(), _CONTENT_TYPES[suffix])
    files["/"] = files["/static/visitor.html"]
    files["/visitor"] = files["/static/visitor.html"]
    files["/operator"] = files["/static/operator.html"]
    if "/static/survey.html" in files:
        files["/survey"] = files["/static/survey.html"]
    return files


def _is_loopback(host: str) -> bool:
    if host in _LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class _HeadTooLarge(http.client.LineTooLong):
    """Raised by the bounded reader; http.server answers a LineTooLong with 431."""

    def __init__(self) -> None:
        super().__init__("request head")


class _BoundedReader:
    """Wraps the connection's reader so that one request head can never exceed a byte budget."""

    def __init__(self, raw: Any, budget: int) -> None:
        self._raw = raw
        self._budget = budget
        self.remaining = budget

    def reset(self) -> None:
        self.remaining = self._budget

    def readline(self, size: int = -1) -> bytes:
        if self.remaining <= 0:
            raise _HeadTooLarge
        limit = self.remaining if size is None or size < 0 else min(size, self.remaining)
        line = self._raw.readline(limit)
        self.remaining -= len(line)
        if self.remaining <= 0 and not line.endswith(b"\n"):
            raise _HeadTooLarge
        return line

    def read(self, size: int = -1) -> bytes:
        # Request bodies are refused before anything would read them.
        return b""

    def read_body(self, size: int) -> bytes:
        """The one body the server takes (a survey post), its size already checked by the desk."""
        return self._raw.read(size)

    def close(self) -> None:
        self._raw.close()


class _Handler(BaseHTTPRequestHandler):
    """One connection: one GET/HEAD request (HTTP/1.0, no keep-alive)."""

    server_version = "SwarmPlay-display"
    sys_version = ""
    protocol_version = "HTTP/1.0"
    timeout = SOCKET_TIMEOUT_S
    display: ClassVar[DisplayServer]  # set on a per-server subclass

    # --- plumbing -------------------------------------------------------------------------

    _response_started = False

    def setup(self) -> None:
        super().setup()
        self.rfile = _BoundedReader(self.rfile, MAX_REQUEST_HEAD_BYTES)  # type: ignore[assignment]

    def handle_one_request(self) -> None:
        try:
            self.rfile.reset()  # type: ignore[attr-defined]
            try:
                self.raw_requestline = self.rfile.readline(MAX_REQUEST_HEAD_BYTES + 1)
            except _HeadTooLarge:
                self.requestline, self.request_version, self.command = "", "", ""
                self.send_error(HTTPStatus.REQUEST_URI_TOO_LONG)
                return
            if not self.raw_requestline:
                self.close_connection = True
                return
            if not self.parse_request():
                return
            self._dispatch()
            self.wfile.flush()
        except (TimeoutError, ConnectionError):
            self.close_connection = True
        except Exception:
            # Logged here with the traceback; the client only ever sees a generic 500.
            _log.exception("display request failed: %r", self.requestline)
            self.close_connection = True
            if not self._response_started:
                with contextlib.suppress(OSError):
                    self.send_error(HTTPStatus.INTERNAL_SERVER_ERROR)

    def send_response(self, code: int, message: str | None = None) -> None:
        self._response_started = True
        super().send_response(code, message)

    def _dispatch(self) -> None:
        survey = self.display.survey
        if self.command == "POST" and survey is not None and urlsplit(self.path).path == "/api/survey":
            self._serve_survey_post(survey)
            return
        if self.command not in ("GET", "HEAD"):
            self.send_error(HTTPStatus.METHOD_NOT_ALLOWED)
            return
        if not self._host_allowed():
            self.send_error(HTTPStatus.FORBIDDEN)
            return
        length = self.headers.get("Content-Length", "0").strip() or "0"
        if length != "0" or "Transfer-Encoding" in self.headers:
            self.send_error(HTTPStatus.REQUEST_ENTITY_TOO_LARGE)
            return
        path = urlsplit(self.path).path
        if path == "/api/snapshot":
            self._send_body(self.display.snapshot_json(), "application/json", cache=False)
        elif path == "/api/events":
            self._serve_events()
        elif path in ("/api/survey", "/api/study") and self.display.survey is not None:
            desk = self.display.survey
            body = desk.pending_json() if path == "/api/survey" else desk.study_json()
            self._send_body(body, "application/json", cache=False)
        elif path in self.display.static_files:
            body, content_type = self.display.static_files[path]
            self._send_body(body, content_type, cache=False)
        else:
            self.send_error(HTTPStatus.NOT_FOUND)

    def _serve_survey_post(self, survey: Any) -> None:
        if not self._host_allowed():
            self.send_error(HTTPStatus.FORBIDDEN)
            return
        status, body = survey.handle_post(self.headers, self.rfile.read_body, self.client_address[0])
        self.close_connection = True
        self.send_response(status)
        self._common_headers("application/json", cache=False)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def _host_allowed(self) -> bool:
        """Bound to loopback, answer only to loopback names: a rebinding web page gets nothing."""
        if not self.display.loopback_only:
            return True
        host = self.headers.get("Host")
        if host is None:
            return True  # HTTP/1.0 clients may omit it; they reached a loopback socket anyway
        name = host.strip()
        if name.startswith("["):
            name = name[1 : name.find("]")] if "]" in name else name
        else:
            name = name.rsplit(":", 1)[0] if name.count(":") == 1 else name
        return _is_loopback(name.lower())

    def _common_headers(self, content_type: str, *, cache: bool) -> None:
        self.send_header("Content-Type", content_type)
        self.send_header("Cache-Control", "max-age=60" if cache else "no-store")
        for name, value in _SECURITY_HEADERS:
            self.send_header(name, value)

    def _send_body(self, body: bytes, content_type: str, *, cache: bool) -> None:
        self.send_response(HTTPStatus.OK)
        self._common_headers(content_type, cache=cache)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def send_error(self, code: int, message: str | None = None, explain: str | None = None) -> None:
        """A short, fixed plain-text body: the status phrase and nothing from the request or the code."""
        status = HTTPStatus(code)
        body = f"{status.value} {status.phrase}\n".encode("ascii")
        self.close_connection = True
        self.send_response(status.value, status.phrase)
        self._common_headers("text/plain; charset=utf-8", cache=False)
        if status is HTTPStatus.METHOD_NOT_ALLOWED:
            self.send_header("Allow", "GET, HEAD")
        if status is HTTPStatus.SERVICE_UNAVAILABLE:
            self.send_header("Retry-After", "5")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def __getattr__(self, name: str) -> Callable[[], None]:
        # http.server looks up do_<METHOD> and answers 501 when it is missing; every method is
        # routed through _dispatch instead, so that anything but GET/HEAD is a plain 405.
        if name.startswith("do_"):
            return self._dispatch
        raise AttributeError(name)

    def log_message(self, format: str, *args: Any) -> None:
        _log.debug("display %s: " + format, self.address_string(), *args)

    # --- server-sent events ---------------------------------------------------------------

    def _client_went_away(self, wait_s: float) -> bool:
        return _peer_closed(self.connection, wait_s)

    def _serve_events(self) -> None:
        display = self.display
        if not display.acquire_event_slot():
            self.send_error(HTTPStatus.SERVICE_UNAVAILABLE)
            return
        try:
            self.send_response(HTTPStatus.OK)
            self._common_headers("text/event-stream; charset=utf-8", cache=False)
            self.send_header("X-Accel-Buffering", "no")
            self.end_headers()
            if self.command == "HEAD":
                return
            self.wfile.write(f"retry: {SSE_RETRY_MS}\n\n".encode("ascii"))
            sent: DisplaySnapshot | None = None
            last_write = time.monotonic()
            while not display.stopping:
                latest = display.latest
                now = time.monotonic()
                if latest is not sent:
                    payload = display.snapshot_json(latest)
                    self.wfile.write(b"event: snapshot\nid: %d\ndata: " % latest.seq + payload + b"\n\n")
                    self.wfile.flush()
                    sent, last_write = latest, now
                elif now - last_write >= SSE_PING_S:
                    self.wfile.write(b"event: ping\ndata: {}\n\n")
                    self.wfile.flush()
                    last_write = now
                if self._client_went_away(SSE_POLL_S):
                    break
        finally:
            display.release_event_slot()
            self.close_connection = True


def _peer_closed(sock: socket.socket, wait_s: float) -> bool:
    """Wait up to wait_s; True if the peer closed its side (a closed tab frees its stream slot now)."""
    readable, _, _ = select.select([sock], [], [], wait_s)
    if not readable:
        return False
    try:
        # A stream client sends nothing after its request: readable means EOF, or junk to drop.
        return sock.recv(1024) == b""
    except OSError:
        return True


class _Server(ThreadingHTTPServer):
    """ThreadingHTTPServer with a cap on concurrent connections (a slot per handler thread)."""

    daemon_threads = True
    block_on_close = False  # stop() must not wait for a slow client's socket timeout
    request_queue_size = 16

    def __init__(self, address: tuple[str, int], handler: type[_Handler], max_connections: int) -> None:
        self.address_family = socket.AF_INET6 if ":" in address[0] else socket.AF_INET
        self._slots = threading.BoundedSemaphore(max_connections)
        super().__init__(address, handler)

    def process_request(self, request: Any, client_address: Any) -> None:
        if not self._slots.acquire(blocking=False):
            # Full: answer on the accepting thread without spawning one; a short timeout keeps
            # a client that never reads from holding the accept loop.
            try:
                request.settimeout(0.5)
                request.sendall(
                    b"HTTP/1.0 503 Service Unavailable\r\nContent-Type: text/plain; charset=utf-8\r\n"
                    b"Retry-After: 5\r\nContent-Length: 24\r\n\r\n503 Service Unavailable\n"
                )
            except OSError:
                pass
            self.shutdown_request(request)
            return
        try:
            super().process_request(request, client_address)
        except Exception:
            self._slots.release()
            raise

    def process_request_thread(self, request: Any, client_address: Any) -> None:
        try:
            super().process_request_thread(request, client_address)
        finally:
            self._slots.release()

    def handle_error(self, request: Any, client_address: Any) -> None:
        _log.debug("display connection from %s failed", client_address, exc_info=True)


class DisplayServer:
    """Serves the visitor and operator pages and the latest published snapshot.

    host / port: where to listen; loopback by default; port 0 picks a free port (start() returns
    the bound one). max_connections: concurrent connections (each holds one thread); beyond it a
    client gets 503 at once. max_event_streams: concurrent server-sent-event streams (default half
    the connections, at least one); beyond it /api/events is 503 and the page falls back to polling.
    """

    def __init__(
        self,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        *,
        max_connections: int = 16,
        max_event_streams: int | None = None,
    ) -> None:
        if max_connections < 1:
            raise ValueError("max_connections must be at least 1")
        if not 0 <= port <= 65535:
            raise ValueError(f"port must be 0..65535, got {port}")
        self.host = host
        self.port = port
        self.max_connections = max_connections
        self.max_event_streams = (
            max(1, max_connections // 2) if max_event_streams is None else max(0, max_event_streams)
        )
        self.boot_id = secrets.token_hex(8)
        self.loopback_only = _is_loopback(host.strip("[]").lower())
        self.static_files = _load_static()
        self.latest: DisplaySnapshot = DisplaySnapshot(seq=-1, t_ns=0, phase="starting")
        self.stopping = False
        self._json_cache: tuple[DisplaySnapshot, bytes] | None = None
        self._event_slots = threading.BoundedSemaphore(self.max_event_streams or 1)
        self._httpd: _Server | None = None
        self._thread: threading.Thread | None = None
        self.bound_port: int | None = None
        self.survey: Any = None  # a display.survey.SurveyDesk when the kiosk asks the questionnaire

    def attach_survey(self, desk: Any) -> None:
        """Serve the survey page and take its answers (the one POST endpoint) through `desk`."""
        self.survey = desk

    # --- called by the loop ---------------------------------------------------------------

    def publish(self, snapshot: DisplaySnapshot) -> None:
        """Make `snapshot` the one served. O(1), never blocks: a single reference assignment."""
        self.latest = snapshot

    # --- lifecycle ------------------------------------------------------------------------

    def start(self) -> int:
        """Bind and serve on daemon threads; returns the bound port. Raises OSError if it cannot bind."""
        if self._httpd is not None:
            return self.bound_port or self.port
        handler = type("DisplayHandler", (_Handler,), {"display": self})
        self.stopping = False
        httpd = _Server((self.host.strip("[]"), self.port), handler, self.max_connections)
        self._httpd = httpd
        self.bound_port = int(httpd.server_address[1])
        self._thread = threading.Thread(
            target=httpd.serve_forever, kwargs={"poll_interval": 0.05}, name="display-http", daemon=True
        )
        self._thread.start()
        _log.info("display at %s", self.url())
        return self.bound_port

    def stop(self) -> None:
        """Stop serving; event streams end within one poll period. Idempotent."""
        httpd, self._httpd = self._httpd, None
        self.stopping = True
        if httpd is None:
            return
        httpd.shutdown()
        httpd.server_close()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None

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

    # --- used by the handler threads ------------------------------------------------------

    def snapshot_json(self, snapshot: DisplaySnapshot | None = None) -> bytes:
        """The JSON of a snapshot (the latest by default), built once per snapshot on a server thread."""
        snap = self.latest if snapshot is None else snapshot
        cached = self._json_cache
        if cached is not None and cached[0] is snap:
            return cached[1]
        data = snap.to_json_dict()
        data["boot_id"] = self.boot_id
        body = json.dumps(data, allow_nan=False, separators=(",", ":")).encode("utf-8")
        self._json_cache = (snap, body)  # one tuple swap; a race only costs a duplicate dump
        return body

    def acquire_event_slot(self) -> bool:
        return self.max_event_streams > 0 and self._event_slots.acquire(blocking=False)

    def release_event_slot(self) -> None:
        self._event_slots.release()
