"""The survey desk behind the display server's one POST endpoint, over real sockets: what it
stores (survey records, through the records' writer) and every post it refuses."""

from __future__ import annotations

import http.client
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from swarmplay_rt.display.server import DisplayServer
from swarmplay_rt.display.survey import MAX_BODY_BYTES, RATE_PER_CLIENT, PlayedGame, SurveyDesk
from swarmplay_rt.match.records import JsonlRecords
from swarmplay_rt.study.records import read_surveys

GAMES = (PlayedGame(7, "rl", "drones", "draw"), PlayedGame(8, "rl", "human", "human"))
ANSWERS = {
    "excitement": 5,
    "engagement": 4,
    "latency": 4,
    "challenge": 3,
    "tiredness": 1,
    "stress": 2,
    "turing": 4,
}


class FakeClock:
    def __init__(self) -> None:
        self.s = 100.0

    def __call__(self) -> float:
        return self.s


@pytest.fixture
def rig(tmp_path: Path) -> Iterator[tuple[DisplayServer, SurveyDesk, Path, FakeClock]]:
    path = tmp_path / "games.surveys.jsonl"
    writer = JsonlRecords(path)
    clock = FakeClock()
    desk = SurveyDesk(writer, epoch_ms=lambda: 1_777_640_592_250, monotonic_s=clock)
    server = DisplayServer(port=0)
    server.attach_survey(desk)
    server.start()
    try:
        yield server, desk, path, clock
    finally:
        server.stop()
        writer.close()


def _request(
    server: DisplayServer,
    method: str,
    path: str,
    body: bytes | None = None,
    headers: dict[str, str] | None = None,
) -> tuple[int, bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", server.bound_port, timeout=5)
    try:
        conn.putrequest(method, path, skip_host=True, skip_accept_encoding=True)
        for name, value in (headers or {}).items():
            conn.putheader(name, value)
        conn.endheaders(body)
        response = conn.getresponse()
        return response.status, response.read()
    finally:
        conn.close()


def _origin(server: DisplayServer) -> str:
    return f"127.0.0.1:{server.bound_port}"


def _post(server: DisplayServer, payload: Any, **overrides: str) -> tuple[int, bytes]:
    body = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
    headers = {
        "Host": _origin(server),
        "Origin": f"http://{_origin(server)}",
        "Content-Type": "application/json",
        "Content-Length": str(len(body)),
        "Sec-Fetch-Site": "same-origin",
    }
    headers.update(overrides)
    headers = {k: v for k, v in headers.items() if v != ""}
    return _request(server, "POST", "/api/survey", body, headers)


def _pending(server: DisplayServer) -> dict[str, Any]:
    status, body = _request(server, "GET", "/api/survey", headers={"Host": _origin(server)})
    assert status == 200
    return json.loads(body)


def test_answers_stored_once_per_game_in_the_design_format(rig: Any) -> None:
    server, desk, path, _ = rig
    assert _pending(server)["open"] is False
    token = desk.open(GAMES)
    pending = _pending(server)
    assert pending["open"] is True and pending["token"] == token and pending["games"] == [7, 8]
    assert pending["questions"][0]["key"] == "excitement"
    status, body = _post(
        server, {"token": token, "answers": ANSWERS, "experience": "several", "age_band": "25-34"}
    )
    assert status == 200 and json.loads(body) == {"ok": True, "games": 2}
    read = read_surveys(path)  # the study command's own reader accepts what the desk wrote
    assert read.torn_lines == []
    assert [r["game"] for r in read.records] == [7, 8]
    first = read.records[0]
    assert first == {
        "survey_version": 1,
        "t": "2026-05-01T13:03:12.250Z",
        "game": 7,
        "strategy": "rl",
        "first_mover": "drones",
        "outcome": "draw",
        "experience": "several",
        "answers": ANSWERS,
    }
    assert read.records[1]["t"] == first["t"] and read.records[1]["outcome"] == "human"
    assert "25-34" not in path.read_text()  # asked, never stored
    assert _pending(server)["open"] is False
    # The same token again: refused, nothing more written.
    status, _ = _post(server, {"token": token, "answers": ANSWERS})
    assert status == 409
    assert len(read_surveys(path).records) == 2


def test_skipped_questions_are_absent(rig: Any) -> None:
    server, desk, path, _ = rig
    token = desk.open(GAMES[:1])
    assert _post(server, {"token": token, "answers": {"turing": 2}, "experience": None})[0] == 200
    record = read_surveys(path).records[0]
    assert record["answers"] == {"turing": 2} and record["experience"] is None


def test_a_new_game_replaces_the_open_survey(rig: Any) -> None:
    server, desk, path, _ = rig
    old = desk.open(GAMES[:1])
    new = desk.open(GAMES[1:])
    assert _post(server, {"token": old, "answers": ANSWERS})[0] == 409
    assert _post(server, {"token": new, "answers": ANSWERS})[0] == 200
    assert [r["game"] for r in read_surveys(path).records] == [8]


def test_unfinished_games_get_no_survey(rig: Any) -> None:
    _, desk, _, _ = rig
    assert desk.open([PlayedGame(3, "rl", "drones", "interrupted")]) is None


@pytest.mark.parametrize(
    ("headers", "status"),
    [
        ({"Origin": "http://evil.example"}, 403),
        ({"Origin": "http://127.0.0.1:1"}, 403),
        ({"Origin": "null"}, 403),
        ({"Origin": ""}, 403),
        ({"Sec-Fetch-Site": "cross-site"}, 403),
        ({"Content-Type": "text/plain"}, 415),
        ({"Content-Type": "application/x-www-form-urlencoded"}, 415),
        ({"Host": "evil.example"}, 403),  # rebinding: a foreign name on the loopback socket
    ],
)
def test_cross_origin_and_form_posts_refused(rig: Any, headers: dict[str, str], status: int) -> None:
    server, desk, path, _ = rig
    token = desk.open(GAMES)
    assert _post(server, {"token": token, "answers": ANSWERS}, **headers)[0] == status
    assert read_surveys(path).records == []
    assert _pending(server)["open"] is True  # a refused post does not use the token up


@pytest.mark.parametrize(
    "payload",
    [
        b"{not json",
        b"\xff\xfe",
        b"[1, 2, 3]",
        {"answers": {"excitement": 5}},  # no token
        {"token": "wrong", "answers": {"excitement": 5}},
        "TOKEN:answers:excitement=6",
        "TOKEN:answers:excitement=0",
        "TOKEN:answers:excitement=4.5",
        "TOKEN:answers:excitement=str",
        "TOKEN:answers:fun=3",
        "TOKEN:answers:none",
        "TOKEN:experience=often",
        "TOKEN:age_band=12",
        "TOKEN:extra=1",
    ],
)
def test_malformed_posts_refused(rig: Any, payload: Any) -> None:
    server, desk, path, _ = rig
    token = desk.open(GAMES)
    if isinstance(payload, str):
        _, field, *rest = payload.split(":")
        body: dict[str, Any] = {"token": token, "answers": {"excitement": 5}}
        if field == "answers":
            spec = rest[0]
            if spec == "none":
                body["answers"] = {}
            else:
                key, raw = spec.split("=")
                body["answers"] = {
                    key: {"str": "5", "4.5": 4.5}.get(raw, raw if not raw.isdigit() else int(raw))
                }
        else:
            key, raw = field.split("=")
            body[key] = raw
        payload = body
    status, _ = _post(server, payload)
    assert status in (400, 409)
    assert read_surveys(path).records == []


def test_oversize_and_lengthless_posts_refused(rig: Any) -> None:
    server, desk, path, _ = rig
    token = desk.open(GAMES)
    padded = json.dumps({"token": token, "answers": ANSWERS, "experience": " " * MAX_BODY_BYTES}).encode()
    assert _post(server, padded)[0] == 413
    body = json.dumps({"token": token, "answers": ANSWERS}).encode()
    assert _post(server, body, **{"Content-Length": ""})[0] == 411
    assert _post(server, body, **{"Content-Length": "", "Transfer-Encoding": "chunked"})[0] == 411
    assert read_surveys(path).records == []


def test_rate_limited_per_client(rig: Any) -> None:
    server, desk, _, clock = rig
    desk.open(GAMES)
    for _ in range(RATE_PER_CLIENT):
        assert _post(server, {"token": "guess", "answers": {"excitement": 5}})[0] == 409
    assert _post(server, {"token": desk.pending()["token"], "answers": ANSWERS})[0] == 429
    clock.s += 61.0  # the window has passed
    assert _post(server, {"token": desk.pending()["token"], "answers": ANSWERS})[0] == 200


def test_other_methods_and_pages_stay_read_only(rig: Any) -> None:
    server, _, _, _ = rig
    for method, path in (
        ("PUT", "/api/survey"),
        ("POST", "/api/snapshot"),
        ("POST", "/"),
        ("DELETE", "/survey"),
    ):
        assert _request(server, method, path, b"", {"Host": _origin(server), "Content-Length": "0"})[0] == 405
    status, body = _request(server, "GET", "/survey", headers={"Host": _origin(server)})
    assert status == 200 and b"survey.js" in body


def test_without_a_desk_nothing_is_taken() -> None:
    with DisplayServer(port=0) as server:
        status, _ = _post(server, {"token": "x", "answers": {"excitement": 5}})
        assert status == 405
        assert _request(server, "GET", "/api/survey", headers={"Host": _origin(server)})[0] == 404


def test_a_rebound_name_is_refused_even_when_origin_and_host_agree(tmp_path: Path) -> None:
    """Bound to every address (a tablet on the exhibition network), the server's loopback Host check
    is off; a page whose DNS name was rebound to the kiosk sends agreeing Origin and Host."""
    writer = JsonlRecords(tmp_path / "s.jsonl")
    desk = SurveyDesk(writer)
    server = DisplayServer(host="0.0.0.0", port=0)
    server.attach_survey(desk)
    server.start()
    try:
        token = desk.open(GAMES)
        name = f"rebind.example:{server.bound_port}"
        status, _ = _post(server, {"token": token, "answers": ANSWERS}, Host=name, Origin=f"http://{name}")
        assert status == 403
        status, _ = _post(server, {"token": token, "answers": ANSWERS})  # by address: taken
        assert status == 200
    finally:
        server.stop()
        writer.close()


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A real 8 KiB tmpfs (needs the right to mount; skipped without it)."""
    import subprocess

    mount_point = tmp_path / "disk"
    mount_point.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=8k", "tmpfs", str(mount_point)], capture_output=True, check=False
    )
    if done.returncode != 0:
        pytest.skip("cannot mount a tmpfs here (needs root)")
    try:
        yield mount_point
    finally:
        subprocess.run(["umount", str(mount_point)], check=False)


def test_a_full_disk_refuses_the_answers_and_keeps_the_token(small_disk: Path) -> None:
    path = small_disk / "surveys.jsonl"
    writer = JsonlRecords(path)
    desk = SurveyDesk(writer)
    server = DisplayServer(port=0)
    server.attach_survey(desk)
    server.start()
    filler = small_disk / "filler"
    try:
        fd = os.open(filler, os.O_WRONLY | os.O_CREAT)
        try:  # fill the disk to the last byte
            while os.write(fd, b"x" * 512):
                pass
        except OSError:
            pass
        finally:
            os.close(fd)
        token = desk.open(GAMES)
        status, body = _post(server, {"token": token, "answers": ANSWERS})
        assert status == 503 and b"could not store" in body
        assert path.read_bytes() == b""  # no partial line behind
        assert _pending(server)["open"] is True  # the participant can send again
        filler.unlink()
        assert _post(server, {"token": token, "answers": ANSWERS})[0] == 200
        assert [r["game"] for r in read_surveys(path).records] == [7, 8]
    finally:
        server.stop()
        writer.close()


class _FailingOnce:
    """A writer whose second append fails once (the disk filled between the two games' lines)."""

    def __init__(self, inner: JsonlRecords) -> None:
        self.inner = inner
        self.calls = 0

    def append(self, record: Any) -> None:
        self.calls += 1
        if self.calls == 2:
            raise OSError(28, "No space left on device")
        self.inner.append(record)


def test_a_write_failing_between_two_games_lines_is_finished_on_retry(tmp_path: Path) -> None:
    path = tmp_path / "surveys.jsonl"
    inner = JsonlRecords(path)
    desk = SurveyDesk(_FailingOnce(inner), epoch_ms=iter([1_000, 2_000, 3_000]).__next__)
    server = DisplayServer(port=0)
    server.attach_survey(desk)
    server.start()
    try:
        token = desk.open(GAMES)
        assert _post(server, {"token": token, "answers": ANSWERS})[0] == 503
        assert _post(server, {"token": token, "answers": {"excitement": 1}})[0] == 200
        records = read_surveys(path).records
        assert [r["game"] for r in records] == [7, 8]  # each game once
        assert records[0]["t"] == records[1]["t"] and records[1]["answers"] == ANSWERS
    finally:
        server.stop()
        inner.close()
