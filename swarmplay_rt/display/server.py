"""A small web server for the exhibition display, running inside the kiosk process.

The tick loop calls `DisplayServer.publish(snapshot)` at turn boundaries and for telemetry.
Publishing is one attribute assignment: the loop never takes a lock, never waits for a browser and
never serialises anything. One server thread does all the rest with non-blocking sockets and a
selector: it reads request heads, answers them, turns each new snapshot into JSON once and writes
it to every event stream. No client can hold that thread, so none can lock out the others (the
limits are in `display/connections.py`).

The jobs: this module serves (the pages, the snapshot, the event streams, the routes);
`display/http.py` parses request heads and builds the answers' bytes; `display/connections.py`
keeps the sockets and their limits; `display/pages.py` holds the pages in memory.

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
import json
import logging
import secrets
import selectors
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from http import HTTPStatus

from swarmplay_rt.display.connections import Conn, ConnectionPool, peer_address
from swarmplay_rt.display.http import (
    CaselessHeaders,
    Request,
    Response,
    Route,
    answer_bytes,
    error_bytes,
    is_loopback,
    parse_request,
)
from swarmplay_rt.display.messages import DEFAULT_LANGUAGE
from swarmplay_rt.display.pages import PAGES, load_static
from swarmplay_rt.display.snapshot import DisplaySnapshot
from swarmplay_rt.display.survey import MAX_BODY_BYTES, SurveyDesk

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "PAGES", "DisplayServer", "Request", "Response"]

_log = logging.getLogger("swarmplay.display")

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8321

SSE_POLL_S = 0.05
"""How often the server looks for a new snapshot: the loop never signals, it only assigns."""

SSE_RETRY_MS = 1000
"""What EventSource waits before reconnecting (after a process restart, for instance)."""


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
        self.loopback_only = is_loopback(host.strip("[]").lower())
        self.static_files = load_static(lang)
        self.latest: DisplaySnapshot = DisplaySnapshot(seq=-1, t_ns=0, phase="starting")
        self.stopping = False
        self.routes: dict[str, Route] = {}
        self._json_cache: tuple[DisplaySnapshot, bytes] | None = None
        self._listener: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._pool = ConnectionPool(max_connections)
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
        self.routes[path] = Route(handler, tuple(m.upper() for m in methods), int(max_body))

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
                    CaselessHeaders(request.headers), lambda size: request.body[:size], request.client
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
        self._pool.listen(listener)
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
        return all(c.last_seq == latest and not c.out for c in self._pool.streams())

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
        return len(self._pool.conns)

    @property
    def open_streams(self) -> int:
        return len(self._pool.streams())

    @property
    def evicted(self) -> int:
        """Connections dropped to make room (half-sent heads, stalled streams)."""
        return self._pool.evicted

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
        pool = self._pool
        selector = pool.selector
        try:
            while not self.stopping:
                for key, mask in selector.select(timeout=SSE_POLL_S):
                    if key.data is None:
                        pool.accept()
                        continue
                    conn: Conn = key.data
                    try:
                        if mask & selectors.EVENT_READ and pool.receive(conn):
                            self._try_request(conn)
                        if mask & selectors.EVENT_WRITE and conn.sock.fileno() >= 0:
                            pool.flush(conn)
                    except Exception:  # one client's trouble is never the others'
                        _log.debug("display connection failed", exc_info=True)
                        pool.close(conn)
                self._push_snapshot()
                pool.sweep(time.monotonic())
        finally:
            pool.close_all()

    def _try_request(self, conn: Conn) -> None:
        parsed = parse_request(conn.inbox, self.routes, self.loopback_only)
        if parsed is None:
            return  # the head or the body is still coming
        if isinstance(parsed, bytes):
            self._pool.answer(conn, parsed)  # refused
            return
        conn.inbox = bytearray()
        request = replace(parsed, client=peer_address(conn.sock))
        self._dispatch(conn, request, self.routes.get(request.path))

    def _dispatch(self, conn: Conn, request: Request, route: Route | None) -> None:
        head_only = request.method == "HEAD"
        try:
            if route is not None:
                answer = route.handler(request)
                data = answer_bytes(
                    answer.status, answer.body, answer.content_type, answer.headers, head_only=head_only
                )
            elif request.path == "/api/snapshot":
                data = answer_bytes(200, self.snapshot_json(), "application/json", head_only=head_only)
            elif request.path == "/api/events":
                self._open_stream(conn, head_only)
                return
            elif request.path in self.static_files:
                body, content_type = self.static_files[request.path]
                data = answer_bytes(200, body, content_type, head_only=head_only)
            else:
                data = error_bytes(HTTPStatus.NOT_FOUND, request.method)
        except Exception:
            # Logged here with the traceback; the client only ever sees a generic 500.
            _log.exception("display request failed: %s %s", request.method, request.path)
            data = error_bytes(HTTPStatus.INTERNAL_SERVER_ERROR, request.method)
        self._pool.answer(conn, data)

    # --- event streams --------------------------------------------------------------------

    def _open_stream(self, conn: Conn, head_only: bool) -> None:
        pool = self._pool
        if self.max_event_streams == 0 or (
            self.open_streams >= self.max_event_streams and not pool.evict_one_stream()
        ):
            pool.answer(conn, error_bytes(HTTPStatus.SERVICE_UNAVAILABLE))
            return
        data = answer_bytes(
            200, b"", "text/event-stream; charset=utf-8", (("X-Accel-Buffering", "no"),), length=False
        )
        if head_only:
            pool.answer(conn, data)
            return
        conn.answered = conn.stream = True
        conn.last_ping = time.monotonic()
        conn.opened = conn.last_ping
        conn.out += data + f"retry: {SSE_RETRY_MS}\n\n".encode("ascii")
        self._send_snapshot(conn, self.latest)

    def _send_snapshot(self, conn: Conn, snap: DisplaySnapshot) -> None:
        try:
            payload = self.snapshot_json(snap)
        except Exception:
            _log.exception("display snapshot %d could not be serialised", snap.seq)
            conn.last_seq = snap.seq
            return
        conn.out += b"event: snapshot\nid: %d\ndata: " % snap.seq + payload + b"\n\n"
        conn.last_seq = snap.seq
        self._pool.flush(conn)

    def _push_snapshot(self) -> None:
        latest = self.latest
        for conn in [c for c in self._pool.streams() if c.last_seq != latest.seq]:
            self._send_snapshot(conn, latest)
