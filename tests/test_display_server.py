"""The display server over plain HTTP: what it serves, and what it refuses."""

from __future__ import annotations

import dataclasses
import http.client
import json
import socket
import time
from collections.abc import Iterator
from typing import Any

import pytest

from swarmplay_rt.display.server import DisplayServer
from swarmplay_rt.display.snapshot import DisplaySnapshot

Response = tuple[int, dict[str, str], bytes]


@pytest.fixture
def server() -> Iterator[DisplayServer]:
    display = DisplayServer(port=0)
    display.start()
    yield display
    display.stop()


def _get(port: int, path: str, method: str = "GET", headers: dict[str, str] | None = None) -> Response:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
    try:
        conn.request(method, path, headers=headers or {})
        response = conn.getresponse()
        body = response.read()
        return response.status, {k.lower(): v for k, v in response.getheaders()}, body
    finally:
        conn.close()


def _raw(port: int, data: bytes) -> bytes:
    """Send raw bytes, return everything the server answers until it closes."""
    with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
        sock.sendall(data)
        chunks = []
        while True:
            try:
                chunk = sock.recv(65536)
            except ConnectionResetError:
                break
            if not chunk:
                break
            chunks.append(chunk)
    return b"".join(chunks)


def _status_of(raw: bytes) -> int:
    return int(raw.split(b" ", 2)[1])


def _snap(seq: int, **changes: Any) -> DisplaySnapshot:
    return dataclasses.replace(DisplaySnapshot(seq=seq, t_ns=seq * 1_000_000), **changes)


def _port(display: DisplayServer) -> int:
    assert display.bound_port is not None
    return display.bound_port


# --- what it serves ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("path", "content_type"),
    [
        ("/", "text/html; charset=utf-8"),
        ("/visitor", "text/html; charset=utf-8"),
        ("/operator", "text/html; charset=utf-8"),
        ("/static/live.js", "text/javascript; charset=utf-8"),
        ("/static/display.css", "text/css; charset=utf-8"),
        ("/api/snapshot", "application/json"),
    ],
)
def test_each_resource_has_its_content_type_and_safety_headers(
    server: DisplayServer, path: str, content_type: str
) -> None:
    status, headers, body = _get(_port(server), path)
    assert status == 200
    assert headers["content-type"] == content_type
    assert headers["x-content-type-options"] == "nosniff"
    assert "script-src 'self'" in headers["content-security-policy"]
    assert int(headers["content-length"]) == len(body) > 0
    assert "Python" not in headers.get("server", "")


def test_visitor_page_is_the_root_and_the_operator_page_is_separate(server: DisplayServer) -> None:
    root = _get(_port(server), "/")[2]
    assert b"visitor.js" in root
    assert b"operator.js" in _get(_port(server), "/operator")[2]
    assert server.url() == f"http://127.0.0.1:{_port(server)}/"
    assert server.url("operator") == f"http://127.0.0.1:{_port(server)}/operator"
    with pytest.raises(ValueError):
        server.url("admin")


def test_snapshot_endpoint_serves_the_latest_publish(server: DisplayServer) -> None:
    status, headers, body = _get(_port(server), "/api/snapshot")
    before = json.loads(body)
    assert (status, before["seq"], before["phase"]) == (200, -1, "starting")
    assert headers["cache-control"] == "no-store"

    server.publish(_snap(1, board=(0, 0, 0, 0, -1, 0, 0, 0, 0), turn="drones", cue_text="Drone 1"))
    server.publish(_snap(2, board=(1, 0, 0, 0, -1, 0, 0, 0, 0), turn="human", cue_text="Your turn"))
    after = json.loads(_get(_port(server), "/api/snapshot")[2])
    assert after["seq"] == 2
    assert after["board"] == [1, 0, 0, 0, -1, 0, 0, 0, 0]
    assert after["cue_text"] == "Your turn"
    assert after["boot_id"] == before["boot_id"] == server.boot_id


def test_each_server_has_its_own_boot_id_and_port() -> None:
    with DisplayServer(port=0) as first, DisplayServer(port=0) as second:
        assert first.boot_id != second.boot_id
        assert first.bound_port != second.bound_port
        assert first.bound_port and second.bound_port


def test_publishing_does_not_serialise_and_each_snapshot_is_serialised_once(server: DisplayServer) -> None:
    calls: list[int] = []

    @dataclasses.dataclass(frozen=True)
    class CountingSnapshot(DisplaySnapshot):
        def to_json_dict(self) -> dict[str, Any]:
            calls.append(self.seq)
            return DisplaySnapshot.to_json_dict(self)

    server.publish(CountingSnapshot(seq=7, t_ns=0))
    assert calls == []  # the publisher (the tick loop) pays nothing for JSON
    for _ in range(3):
        assert json.loads(_get(_port(server), "/api/snapshot")[2])["seq"] == 7
    assert calls == [7]


def test_head_answers_headers_without_a_body(server: DisplayServer) -> None:
    raw = _raw(_port(server), b"HEAD / HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n")
    head, _, body = raw.partition(b"\r\n\r\n")
    assert _status_of(raw) == 200
    assert b"Content-Type: text/html" in head
    assert body == b""


def test_event_stream_sends_each_new_snapshot_with_its_seq(server: DisplayServer) -> None:
    server.publish(_snap(4, cue_text="Your turn"))
    with socket.create_connection(("127.0.0.1", _port(server)), timeout=5) as sock:
        sock.sendall(b"GET /api/events HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n")
        stream = sock.makefile("rb")
        assert stream.readline().startswith(b"HTTP/1.0 200")
        headers = []
        while (line := stream.readline()) not in (b"\r\n", b""):
            headers.append(line)
        assert b"Content-Type: text/event-stream; charset=utf-8\r\n" in headers

        def next_snapshot() -> tuple[int, dict[str, Any]]:
            """The next `snapshot` event (pings skipped): its id and its data."""
            while True:
                fields: dict[bytes, bytes] = {}
                while (line := stream.readline()) != b"\n":
                    assert line, "stream closed"
                    key, _, value = line.rstrip(b"\n").partition(b": ")
                    fields[key] = value
                if fields.get(b"event") == b"snapshot":
                    return int(fields[b"id"]), json.loads(fields[b"data"])

        assert stream.readline() == b"retry: 1000\n"
        assert stream.readline() == b"\n"
        ident, data = next_snapshot()
        assert (ident, data["seq"], data["cue_text"]) == (4, 4, "Your turn")
        server.publish(_snap(5, cue_text="Drone 2 is coming to cell 9"))
        ident, data = next_snapshot()
        assert (ident, data["cue_text"]) == (5, "Drone 2 is coming to cell 9")


def test_stop_ends_open_event_streams() -> None:
    display = DisplayServer(port=0)
    port = display.start()
    with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
        sock.sendall(b"GET /api/events HTTP/1.0\r\n\r\n")
        assert sock.recv(12) == b"HTTP/1.0 200"
        display.stop()
        received = b""
        while chunk := sock.recv(65536):  # ends (EOF) instead of hanging until the 5 s timeout
            received += chunk
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", port), timeout=1).close()


# --- what it refuses --------------------------------------------------------------------------


def test_binds_to_loopback_by_default() -> None:
    display = DisplayServer(port=0)
    assert display.host == "127.0.0.1"
    display.start()
    try:
        assert display._listener is not None
        assert display._listener.getsockname()[0] == "127.0.0.1"
    finally:
        display.stop()


@pytest.mark.parametrize("method", ["POST", "PUT", "DELETE", "PATCH", "OPTIONS", "TRACE", "BREW"])
def test_every_method_but_get_and_head_is_405(server: DisplayServer, method: str) -> None:
    server.publish(_snap(3, cue_text="Your turn"))
    body = b'{"seq": 99, "cue_text": "hacked"}'
    for path in ("/", "/api/snapshot", "/api/events"):
        request = (
            f"{method} {path} HTTP/1.0\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\n\r\n"
        ).encode() + body
        raw = _raw(_port(server), request)
        assert _status_of(raw) == 405, raw[:200]
        assert b"\r\nAllow: GET, HEAD\r\n" in raw
    assert json.loads(_get(_port(server), "/api/snapshot")[2])["cue_text"] == "Your turn"


@pytest.mark.parametrize(
    "path",
    [
        "/static/",
        "/static",
        "/static/../server.py",
        "/static/%2e%2e/server.py",
        "/static/..%2fsnapshot.py",
        "/../../../../etc/passwd",
        "//etc/passwd",
        "/swarmplay_rt/display/server.py",
        "/server.py",
        "/api/",
        "/static/visitor.html%00.py",
        "/visitor/",
    ],
)
def test_unknown_paths_are_404_with_no_listing_and_no_leak(server: DisplayServer, path: str) -> None:
    raw = _raw(_port(server), f"GET {path} HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n".encode())
    assert _status_of(raw) == 404
    body = raw.partition(b"\r\n\r\n")[2]
    assert body == b"404 Not Found\n"


def test_a_failing_request_answers_500_without_a_traceback(server: DisplayServer) -> None:
    @dataclasses.dataclass(frozen=True)
    class BrokenSnapshot(DisplaySnapshot):
        def to_json_dict(self) -> dict[str, Any]:
            raise RuntimeError("secret detail in /srv/kiosk/swarmplay_rt/display/server.py")

    server.publish(BrokenSnapshot(seq=1, t_ns=0))
    status, headers, body = _get(_port(server), "/api/snapshot")
    assert status == 500
    assert headers["content-type"] == "text/plain; charset=utf-8"
    assert body == b"500 Internal Server Error\n"
    server.publish(_snap(2))
    assert _get(_port(server), "/api/snapshot")[0] == 200  # and it goes on serving


def test_a_too_long_request_line_is_414(server: DisplayServer) -> None:
    raw = _raw(_port(server), b"GET /" + b"a" * 20_000 + b" HTTP/1.0\r\n\r\n")
    assert _status_of(raw) == 414


def test_too_large_request_headers_are_431(server: DisplayServer) -> None:
    headers = b"".join(b"X-Filler-%d: %s\r\n" % (i, b"b" * 500) for i in range(40))
    raw = _raw(_port(server), b"GET / HTTP/1.0\r\nHost: 127.0.0.1\r\n" + headers + b"\r\n")
    assert _status_of(raw) == 431


def test_a_get_with_a_body_is_refused(server: DisplayServer) -> None:
    raw = _raw(_port(server), b"GET / HTTP/1.0\r\nHost: 127.0.0.1\r\nContent-Length: 5\r\n\r\nhello")
    assert _status_of(raw) == 413


@pytest.mark.parametrize("host", ["evil.example", "evil.example:8321", "192.0.2.7", "127.0.0.1.evil.example"])
def test_a_foreign_host_header_is_refused_on_loopback(server: DisplayServer, host: str) -> None:
    assert _get(_port(server), "/api/snapshot", headers={"Host": host})[0] == 403


@pytest.mark.parametrize(
    "host", ["127.0.0.1", "localhost", "localhost:{port}", "127.0.0.1:{port}", "[::1]:{port}"]
)
def test_loopback_host_headers_are_served(server: DisplayServer, host: str) -> None:
    header = host.format(port=_port(server))
    assert _get(_port(server), "/api/snapshot", headers={"Host": header})[0] == 200


def _wait_until_served(port: int, path: str = "/api/snapshot", timeout_s: float = 10.0) -> None:
    """Waits (not a timing assertion) until the server answers 200 again."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        raw = _raw(port, f"GET {path} HTTP/1.0\r\n\r\n".encode() if path != "/api/events" else b"")
        if raw and _status_of(raw) == 200:
            return
        time.sleep(0.05)
    raise AssertionError(f"{path} never answered 200 again")


def _idle(port: int, n: int, first_bytes: bytes = b"") -> list[socket.socket]:
    """n connections that send `first_bytes` (a head never finished) and then nothing."""
    socks = []
    for _ in range(n):
        sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        if first_bytes:
            sock.sendall(first_bytes)
        socks.append(sock)
    return socks


def test_the_page_is_served_while_300_idle_connections_are_held() -> None:
    with DisplayServer(port=0) as display:
        port = _port(display)
        idle = _idle(port, 150) + _idle(port, 150, b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")
        try:
            answers = [_get(port, "/")[0] for _ in range(20)] + [
                _get(port, "/api/snapshot")[0] for _ in range(20)
            ]
            assert answers == [200] * 40
        finally:
            for sock in idle:
                sock.close()


def test_at_the_cap_a_new_client_takes_the_slot_of_the_oldest_half_sent_request() -> None:
    with DisplayServer(port=0, max_connections=16) as display:
        port = _port(display)
        idle = _idle(port, 16, b"GET / HTTP/1.0\r\n")
        try:
            assert [_get(port, "/api/snapshot")[0] for _ in range(5)] == [200] * 5
            assert display.evicted >= 1  # the first new client made room; its slot then came back
            assert display.open_connections <= 16
        finally:
            for sock in idle:
                sock.close()


def test_a_half_sent_request_is_dropped_after_the_head_timeout(monkeypatch: pytest.MonkeyPatch) -> None:
    from swarmplay_rt.display import connections as module

    monkeypatch.setattr(module, "HEAD_TIMEOUT_S", 0.3)
    with DisplayServer(port=0) as display:
        (sock,) = _idle(_port(display), 1, b"GET / HTTP/1.0\r\nHost: 127.0.0.1\r\n")
        with sock:
            sock.settimeout(10)  # an anti-hang guard: the server closes first
            assert sock.recv(100) == b""


def _open_stream(port: int) -> tuple[socket.socket, bytes]:
    sock = socket.create_connection(("127.0.0.1", port), timeout=5)
    sock.sendall(b"GET /api/events HTTP/1.0\r\n\r\n")
    return sock, sock.recv(12)


def test_event_streams_are_refused_when_there_are_none() -> None:
    with DisplayServer(port=0, max_event_streams=0) as display:
        sock, status = _open_stream(_port(display))
        sock.close()
        assert status == b"HTTP/1.0 503"
        assert _get(_port(display), "/api/snapshot")[0] == 200  # plain requests still work: pages poll


def test_a_new_stream_reclaims_the_slot_of_an_old_one() -> None:
    with DisplayServer(port=0, max_event_streams=2) as display:
        port = _port(display)
        held = [_open_stream(port) for _ in range(2)]
        try:
            assert [status for _, status in held] == [b"HTTP/1.0 200"] * 2
            newest, status = _open_stream(port)
            newest.close()
            assert status == b"HTTP/1.0 200"
            assert display.evicted == 1
        finally:
            for sock, _ in held:
                sock.close()


def test_a_stream_whose_reader_stopped_reading_is_reclaimed_by_the_heartbeat(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from swarmplay_rt.display import connections as module

    monkeypatch.setattr(module, "SSE_PING_S", 0.05)
    with DisplayServer(port=0) as display:
        port = _port(display)
        sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        sock.sendall(b"GET /api/events HTTP/1.0\r\n\r\n")
        try:
            big = "x" * 50_000
            deadline = time.monotonic() + 30  # an anti-hang guard, not a timing claim
            seq = 0
            while display.open_streams and time.monotonic() < deadline:
                seq += 1
                display.publish(_snap(seq, cue_text=big))  # never read: the kernel queues fill
                time.sleep(0.02)
            assert display.open_streams == 0
        finally:
            sock.close()


def test_head_on_the_event_stream_answers_headers_only_and_frees_its_slot() -> None:
    with DisplayServer(port=0, max_event_streams=1) as display:
        port = _port(display)
        raw = _raw(port, b"HEAD /api/events HTTP/1.0\r\n\r\n")
        head, _, body = raw.partition(b"\r\n\r\n")
        assert _status_of(raw) == 200 and b"text/event-stream" in head and body == b""
        sock, status = _open_stream(port)  # the one stream slot is free again
        sock.close()
        assert status == b"HTTP/1.0 200"


def test_a_snapshot_published_before_start_is_served_after_it() -> None:
    display = DisplayServer(port=0)
    assert display.url() == "http://127.0.0.1:0/"
    display.publish(_snap(9, cue_text="Your turn"))
    port = display.start()
    try:
        assert display.url("operator") == f"http://127.0.0.1:{port}/operator"
        assert json.loads(_get(port, "/api/snapshot")[2])["seq"] == 9
    finally:
        display.stop()
        display.stop()  # idempotent


def test_a_route_added_by_another_module_is_served_with_its_methods_and_body_limit() -> None:
    from swarmplay_rt.display.server import Request, Response

    seen: list[Request] = []

    def answer(request: Request) -> Response:
        seen.append(request)
        return Response(200, b'{"ok": true}', "application/json")

    with DisplayServer(port=0) as display:
        display.add_route("/survey/answer", answer, methods=("POST",), max_body=64)
        port = _port(display)
        raw = _raw(port, b'POST /survey/answer?x=1 HTTP/1.0\r\nContent-Length: 9\r\n\r\n{"a": 1}\n')
        assert _status_of(raw) == 200 and raw.endswith(b'{"ok": true}')
        assert (seen[0].body, seen[0].query) == (b'{"a": 1}\n', "x=1")
        assert _status_of(_raw(port, b"GET /survey/answer HTTP/1.0\r\n\r\n")) == 405
        too_big = b"POST /survey/answer HTTP/1.0\r\nContent-Length: 65\r\n\r\n" + b"x" * 65
        assert _status_of(_raw(port, too_big)) == 413
        assert len(seen) == 1


def test_the_request_parser_waits_for_the_whole_head_and_body_and_refuses_without_sockets() -> None:
    """display/http.py's parser alone: bytes in, nothing yet, a refusal's bytes, or the request."""
    from swarmplay_rt.display.http import Request, Response, Route, parse_request

    routes = {"/in": Route(lambda r: Response(), ("POST",), 8)}
    post = b"POST /in?k=v HTTP/1.0\r\nHost: localhost:8321\r\nContent-Length: 4\r\n\r\n"
    assert parse_request(post[:-2], routes, loopback_only=True) is None  # head not whole yet
    assert parse_request(post + b"ab", routes, loopback_only=True) is None  # body still coming
    got = parse_request(post + b"abcd", routes, loopback_only=True)
    assert got == Request("POST", "/in", "k=v", {"host": "localhost:8321", "content-length": "4"}, b"abcd")
    rebound = post.replace(b"localhost", b"evil.example")
    forbidden = parse_request(rebound + b"abcd", routes, loopback_only=True)
    assert isinstance(forbidden, bytes) and forbidden.startswith(b"HTTP/1.0 403")
    assert parse_request(rebound + b"abcd", routes, loopback_only=False) is not None
    refused = parse_request(b"GET /in HTTP/1.0\r\n\r\n", routes, loopback_only=True)
    assert isinstance(refused, bytes) and refused.startswith(b"HTTP/1.0 405")


def test_every_language_has_every_text_with_the_same_placeholders() -> None:
    import re

    from swarmplay_rt.display.messages import LANGUAGES, MESSAGES, messages_script
    from swarmplay_rt.errors import InputError

    assert len(LANGUAGES) >= 2
    english = MESSAGES["en"]
    for lang in LANGUAGES:
        assert set(MESSAGES[lang]) == set(english), lang
        for key, text in MESSAGES[lang].items():
            assert sorted(re.findall(r"\{\w+\}", text)) == sorted(re.findall(r"\{\w+\}", english[key])), key
            assert text.strip() and (
                lang == "en" or key == "page_title" or text != english[key] or "{" in text
            )
    assert '"lang": "de"' in messages_script("de")
    with pytest.raises(InputError, match="--lang must be one of en, de"):
        messages_script("fr")
    with DisplayServer(port=0, lang="de") as display:
        body = _get(_port(display), "/static/messages.js")[2].decode()
        assert "Drohne {drone} kommt zu Feld {cell}" in body
        assert json.loads(_get(_port(display), "/api/snapshot")[2])["lang"] == "de"


def test_stop_first_hands_the_last_snapshot_to_open_streams() -> None:
    display = DisplayServer(port=0)
    port = display.start()
    with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
        sock.sendall(b"GET /api/events HTTP/1.0\r\n\r\n")
        assert sock.recv(12) == b"HTTP/1.0 200"
        display.publish(_snap(77, cue_text="final tally"))
        display.stop()  # at once: the session just ended
        received = b""
        while chunk := sock.recv(65536):
            received += chunk
    assert b"id: 77\n" in received and b"final tally" in received


def test_publishing_never_waits_for_a_wedged_server_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    import threading

    release = threading.Event()
    entered = threading.Event()
    with DisplayServer(port=0) as display:
        original = display.snapshot_json

        def wedged(snapshot: DisplaySnapshot | None = None) -> bytes:
            entered.set()
            release.wait(30)  # the server thread is stuck (a huge snapshot, a slow machine)
            return original(snapshot)

        monkeypatch.setattr(display, "snapshot_json", wedged)
        idle = [socket.create_connection(("127.0.0.1", _port(display)), timeout=5) for _ in range(50)]
        poll = threading.Thread(target=_raw, args=(_port(display), b"GET /api/snapshot HTTP/1.0\r\n\r\n"))
        poll.start()
        try:
            assert entered.wait(10)
            published = threading.Thread(target=lambda: [display.publish(_snap(i)) for i in range(1000)])
            published.start()
            published.join(10)  # an anti-hang guard: publish is an assignment, it cannot wait
            assert not published.is_alive()
            assert display.latest.seq == 999
        finally:
            release.set()
            poll.join(10)
            for sock in idle:
                sock.close()


def test_a_client_that_half_closes_after_its_request_still_gets_the_whole_page(server: DisplayServer) -> None:
    big = b"x" * 3_000_000  # larger than the socket buffers: the answer goes out over many writes
    server.static_files["/static/big.js"] = (big, "text/javascript; charset=utf-8")
    with socket.create_connection(("127.0.0.1", _port(server)), timeout=10) as sock:
        sock.sendall(b"GET /static/big.js HTTP/1.0\r\n\r\n")
        sock.shutdown(socket.SHUT_WR)
        time.sleep(0.2)  # let the server see the end of the request before anything is read
        received = bytearray()
        while chunk := sock.recv(1 << 16):
            received += chunk
    assert received.endswith(big)
