"""The survey desk: the display server's one input, the paper's questionnaire on a tablet.

After a game (in study mode after a participant's last match) the kiosk opens a survey for the
games just played (`SurveyDesk.open`, on the tick thread: one reference assignment, no lock, no
I/O). The survey page (`/survey`) polls `GET /api/survey`, shows the seven questions with a one-time
token, and posts the answers to `POST /api/survey`; the desk checks them and writes one survey record
per game (the contracts of docs/ARCHITECTURE.md) with the records' writer, on the server's thread.

A post is refused unless all of these hold (the status in brackets):
- same origin: an `Origin` header naming this server's own Host, by IP address or `localhost`
  (a DNS name could be rebound to the kiosk by a foreign page), and `Sec-Fetch-Site` (when the
  browser sends it) `same-origin` [403];
- `Content-Type: application/json` (which a cross-site form cannot send without a preflight, and
  a preflight OPTIONS is refused) and a `Content-Length` of at most MAX_BODY_BYTES [415, 411, 413];
- the rate: RATE_PER_CLIENT posts per client address per RATE_WINDOW_S, RATE_TOTAL in all [429];
- a JSON object with only the known keys, `answers` with known questions and integers 1..5, at
  least one answered, `experience` and `age_band` from their lists or null [400];
- the token of the survey open now, not answered yet [409].
The age band is asked but not stored: the survey record format has no field for it.
"""

from __future__ import annotations

import ipaddress
import json
import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from http import HTTPStatus
from typing import Any
from urllib.parse import urlsplit

from swarmplay_rt.study.questions import AGE_BANDS, EXPERIENCE, page_text
from swarmplay_rt.study.records import PlayedGame, check_answers, iso_utc_ms, make_record

__all__ = ["PlayedGame", "PostRefusedError", "SurveyDesk"]

_log = logging.getLogger("swarmplay.survey")

SURVEY_PATH = "/api/survey"
STUDY_PATH = "/api/study"
MAX_BODY_BYTES = 2048
"""Seven answers, two optional fields and a token are under 300 bytes of JSON."""
RATE_WINDOW_S = 60.0
RATE_PER_CLIENT = 6
RATE_TOTAL = 30
SUBMISSION_KEYS = frozenset({"token", "answers", "experience", "age_band"})


@dataclass(frozen=True, slots=True)
class _OpenSurvey:
    token: str
    games: tuple[PlayedGame, ...]


def _is_address(name: str) -> bool:
    if name == "localhost":
        return True
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


class PostRefusedError(Exception):
    """A post the desk does not take; `status` is the HTTP answer."""

    def __init__(self, status: HTTPStatus, reason: str) -> None:
        super().__init__(reason)
        self.status = status


class SurveyDesk:
    """Holds the survey open now (one tablet, one survey) and takes its answers.

    writer: the survey records' port (`append(record)`, `close()`), e.g. `match.records.JsonlRecords`.
    token_factory: a new one-time token (secrets.token_urlsafe by default).
    epoch_ms: the wall clock in milliseconds for the records' `t` (injected for tests).
    monotonic_s: the clock of the rate limit.
    lang: the page's language (`study.questions.LANGUAGES`; the display's `--lang`).
    """

    def __init__(
        self,
        writer: Any,
        *,
        token_factory: Callable[[], str] | None = None,
        epoch_ms: Callable[[], int] | None = None,
        monotonic_s: Callable[[], float] = time.monotonic,
        lang: str = "en",
    ) -> None:
        import secrets

        self._writer = writer
        self.lang = lang
        self._token_factory = token_factory or (lambda: secrets.token_urlsafe(18))
        self._epoch_ms = epoch_ms or (lambda: time.time_ns() // 1_000_000)
        self._monotonic_s = monotonic_s
        self._open: _OpenSurvey | None = None
        self._answered: set[str] = set()
        self._answered_order: deque[str] = deque(maxlen=64)
        self._lock = threading.Lock()  # server threads only; the tick thread never takes it
        self._posts: dict[str, deque[float]] = {}
        self._all_posts: deque[float] = deque()
        self._last_t_ms = 0
        self._partial: tuple[str, list[dict[str, Any]], int] | None = None
        self.submitted = 0
        self.study_status: Mapping[str, Any] | None = None
        """What the operator page shows of a study (groups' counts); set by study mode."""

    # --- the kiosk side (tick thread) ------------------------------------------------------

    def open(self, games: Sequence[PlayedGame]) -> str | None:
        """Offer the survey for these games (replacing one still open); returns its token."""
        finished = tuple(g for g in games if g.outcome in ("drones", "human", "draw"))
        if not finished:
            return None
        token = self._token_factory()
        self._open = _OpenSurvey(token, finished)
        return token

    # --- the page side (server threads) ----------------------------------------------------

    def pending(self) -> dict[str, Any]:
        """What `GET /api/survey` answers: the open survey's token and games, and the questions."""
        current = self._open
        body: dict[str, Any] = {"open": False, **page_text(self.lang)}
        if current is not None and current.token not in self._answered:
            body.update({"open": True, "token": current.token, "games": [g.game for g in current.games]})
        return body

    def pending_json(self) -> bytes:
        return json.dumps(self.pending(), separators=(",", ":")).encode("utf-8")

    def study_json(self) -> bytes:
        status = {"study": self.study_status, "surveys_submitted": self.submitted}
        return json.dumps(status, separators=(",", ":")).encode("utf-8")

    def handle_post(
        self, headers: Mapping[str, str], read_body: Callable[[int], bytes], client: str
    ) -> tuple[HTTPStatus, bytes]:
        """One `POST /api/survey`: (status, JSON body). Never raises for a bad request."""
        try:
            self._check_origin(headers)
            length = self._check_length(headers)
            self._check_rate(client)
            body = read_body(length)
            if len(body) != length:
                raise PostRefusedError(HTTPStatus.BAD_REQUEST, "the body is shorter than its Content-Length")
            count = self._take(body)
        except PostRefusedError as refused:
            _log.info("survey post from %s refused: %s", client, refused)
            return refused.status, json.dumps({"ok": False, "error": str(refused)}).encode("utf-8")
        return HTTPStatus.OK, json.dumps({"ok": True, "games": count}).encode("utf-8")

    # --- checks ----------------------------------------------------------------------------

    @staticmethod
    def _check_origin(headers: Mapping[str, str]) -> None:
        origin = headers.get("Origin")
        host = headers.get("Host")
        if not origin or not host:
            raise PostRefusedError(HTTPStatus.FORBIDDEN, "no Origin or Host header")
        parts = urlsplit(origin)
        if parts.scheme != "http" or parts.netloc.lower() != host.strip().lower():
            raise PostRefusedError(HTTPStatus.FORBIDDEN, "cross-origin post")
        if not _is_address(parts.hostname or ""):
            # A tablet reaches the kiosk by its address. A DNS name could be rebound by a foreign
            # page to this address, and then its Origin and Host would agree.
            raise PostRefusedError(HTTPStatus.FORBIDDEN, "the page was not reached by address")
        site = headers.get("Sec-Fetch-Site")
        if site is not None and site != "same-origin":
            raise PostRefusedError(HTTPStatus.FORBIDDEN, f"Sec-Fetch-Site {site}")

    @staticmethod
    def _check_length(headers: Mapping[str, str]) -> int:
        content_type = (headers.get("Content-Type") or "").split(";", 1)[0].strip().lower()
        if content_type != "application/json":
            raise PostRefusedError(HTTPStatus.UNSUPPORTED_MEDIA_TYPE, "not application/json")
        if "Transfer-Encoding" in headers:
            raise PostRefusedError(HTTPStatus.LENGTH_REQUIRED, "chunked bodies are not taken")
        raw = (headers.get("Content-Length") or "").strip()
        if not raw.isdigit():
            raise PostRefusedError(HTTPStatus.LENGTH_REQUIRED, "no Content-Length")
        length = int(raw)
        if length > MAX_BODY_BYTES:
            raise PostRefusedError(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, f"body over {MAX_BODY_BYTES} bytes")
        return length

    def _check_rate(self, client: str) -> None:
        now = self._monotonic_s()
        with self._lock:
            for stamps in (self._all_posts, self._posts.setdefault(client, deque())):
                while stamps and now - stamps[0] > RATE_WINDOW_S:
                    stamps.popleft()
            if len(self._posts[client]) >= RATE_PER_CLIENT or len(self._all_posts) >= RATE_TOTAL:
                raise PostRefusedError(HTTPStatus.TOO_MANY_REQUESTS, "too many posts")
            self._posts[client].append(now)
            self._all_posts.append(now)
            if len(self._posts) > 256:  # forget idle clients: the table stays small
                for key in [k for k, v in self._posts.items() if not v]:
                    del self._posts[key]

    def _take(self, body: bytes) -> int:
        try:
            value = json.loads(body.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError):
            raise PostRefusedError(HTTPStatus.BAD_REQUEST, "not JSON") from None
        if not isinstance(value, dict):
            raise PostRefusedError(HTTPStatus.BAD_REQUEST, "not a JSON object")
        unknown = sorted(set(value) - SUBMISSION_KEYS)
        if unknown:
            raise PostRefusedError(HTTPStatus.BAD_REQUEST, f"unknown key {unknown[0]!r}")
        try:
            answers = check_answers(value.get("answers"))
        except ValueError as exc:
            raise PostRefusedError(HTTPStatus.BAD_REQUEST, str(exc)) from None
        if not answers:
            raise PostRefusedError(HTTPStatus.BAD_REQUEST, "no question answered")
        experience = value.get("experience")
        if experience is not None and experience not in EXPERIENCE:
            raise PostRefusedError(HTTPStatus.BAD_REQUEST, "experience must be never, several or regular")
        age_band = value.get("age_band")
        if age_band is not None and age_band not in AGE_BANDS:
            raise PostRefusedError(HTTPStatus.BAD_REQUEST, "unknown age band")
        token = value.get("token")
        with self._lock:
            current = self._open
            if not isinstance(token, str) or current is None or token != current.token:
                raise PostRefusedError(HTTPStatus.CONFLICT, "no open survey with this token")
            if token in self._answered:
                raise PostRefusedError(HTTPStatus.CONFLICT, "this survey was answered already")
            partial = self._partial
            if partial is not None and partial[0] == token:
                # A retry after a write failed part-way: finish the lines already made (same t,
                # same answers), so no game is written twice and none is missing.
                records, written = partial[1], partial[2]
            else:
                t_ms = max(self._epoch_ms(), self._last_t_ms + 1)  # one submission, one t
                self._last_t_ms = t_ms
                t = iso_utc_ms(t_ms)
                records = [
                    make_record(
                        t=t,
                        game=g.game,
                        strategy=g.strategy,
                        first_mover=g.first_mover,
                        outcome=g.outcome,
                        experience=experience,
                        answers=answers,
                    )
                    for g in current.games
                ]
                written = 0
            try:
                while written < len(records):
                    self._writer.append(records[written])
                    written += 1
            except Exception:  # a full disk: the participant is told, the kiosk plays on
                _log.exception("could not write a survey record")
                self._partial = (token, records, written)
                raise PostRefusedError(
                    HTTPStatus.SERVICE_UNAVAILABLE, "could not store the answers"
                ) from None
            self._partial = None
            _log.info("survey answered for game(s) %s", ", ".join(str(r["game"]) for r in records))
            if len(self._answered_order) == self._answered_order.maxlen:
                self._answered.discard(self._answered_order[0])
            self._answered_order.append(token)
            self._answered.add(token)
            self.submitted += 1
            return len(records)
