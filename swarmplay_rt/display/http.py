"""HTTP/1.0 as the display server speaks it: parsed requests, what a route answers, the answers'
bytes (fixed security headers, generic error bodies) and the parser of a request head.

Everything here is pure: bytes in, a request or an answer's bytes out, no sockets.
"""

from __future__ import annotations

import ipaddress
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from http import HTTPStatus
from urllib.parse import urlsplit

MAX_REQUEST_HEAD_BYTES = 16 * 1024
"""Request line plus headers; a browser's GET is well under 2 KiB."""

MAX_REQUEST_LINE_BYTES = 8 * 1024

SECURITY_HEADERS = (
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
class Route:
    """A path served by a handler: the methods it answers and the largest body it takes (bytes)."""

    handler: Callable[[Request], Response]
    methods: tuple[str, ...]
    max_body: int


class CaselessHeaders(Mapping[str, str]):
    """The request's headers (stored lower-case) looked up by any spelling of their names."""

    def __init__(self, headers: dict[str, str]) -> None:
        self._headers = headers

    def __getitem__(self, name: str) -> str:
        return self._headers[name.lower()]

    def __iter__(self) -> Iterator[str]:
        return iter(self._headers)

    def __len__(self) -> int:
        return len(self._headers)


def is_loopback(host: str) -> bool:
    if host in _LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def host_name(header: str) -> str:
    """The host of a Host header, without its port (an IPv6 literal without its brackets)."""
    name = header.strip()
    if name.startswith("["):
        return name[1 : name.find("]")] if "]" in name else name
    return name.rsplit(":", 1)[0] if name.count(":") == 1 else name


def error_bytes(status: HTTPStatus, method: str = "GET") -> bytes:
    """A short, fixed plain-text answer: the status phrase and nothing from the request or the code."""
    body = f"{status.value} {status.phrase}\n".encode("ascii")
    extra: list[tuple[str, str]] = []
    if status is HTTPStatus.METHOD_NOT_ALLOWED:
        extra.append(("Allow", "GET, HEAD"))
    if status is HTTPStatus.SERVICE_UNAVAILABLE:
        extra.append(("Retry-After", "5"))
    return answer_bytes(status.value, body, "text/plain; charset=utf-8", extra, head_only=method == "HEAD")


def answer_bytes(
    status: int,
    body: bytes,
    content_type: str,
    extra: list[tuple[str, str]] | tuple[tuple[str, str], ...] = (),
    *,
    head_only: bool = False,
    length: bool = True,
) -> bytes:
    """A whole answer: status line, the fixed headers, `extra`, then the body (not for HEAD)."""
    phrase = HTTPStatus(status).phrase
    lines = [
        f"HTTP/1.0 {status} {phrase}",
        "Server: SwarmPlay-display",
        f"Content-Type: {content_type}",
        "Cache-Control: no-store",
        "Connection: close",
    ]
    lines += [f"{name}: {value}" for name, value in SECURITY_HEADERS]
    lines += [f"{name}: {value}" for name, value in extra]
    if length:
        lines.append(f"Content-Length: {len(body)}")
    head = ("\r\n".join(lines) + "\r\n\r\n").encode("latin-1")
    return head if head_only else head + body


def parse_request(
    inbox: bytes | bytearray, routes: Mapping[str, Route], loopback_only: bool
) -> Request | bytes | None:
    """The request in what a connection has sent so far: None while its head (or its body) is
    still coming, the bytes of an error answer for a request refused, else the `Request` (its
    `client` left empty). `routes` decides the methods and body size a path takes (GET and HEAD,
    no body, for any other); `loopback_only` refuses Host headers that are not loopback names."""
    end = inbox.find(b"\r\n\r\n")
    sep = 4
    if end < 0:
        end, sep = inbox.find(b"\n\n"), 2
    line_end = inbox.find(b"\n")
    if (line_end < 0 and len(inbox) > MAX_REQUEST_LINE_BYTES) or line_end > MAX_REQUEST_LINE_BYTES:
        return error_bytes(HTTPStatus.REQUEST_URI_TOO_LONG)
    if end < 0:
        if len(inbox) > MAX_REQUEST_HEAD_BYTES:
            return error_bytes(HTTPStatus.REQUEST_HEADER_FIELDS_TOO_LARGE)
        return None
    if end > MAX_REQUEST_HEAD_BYTES:
        return error_bytes(HTTPStatus.REQUEST_HEADER_FIELDS_TOO_LARGE)
    head = bytes(inbox[:end]).decode("latin-1")
    lines = head.replace("\r\n", "\n").split("\n")
    parts = lines[0].split()
    if len(parts) != 3 or not parts[2].startswith("HTTP/"):
        return error_bytes(HTTPStatus.BAD_REQUEST)
    method, target, _ = parts
    headers: dict[str, str] = {}
    for line in lines[1:]:
        name, colon, value = line.partition(":")
        if not colon or not name.strip():
            return error_bytes(HTTPStatus.BAD_REQUEST, method)
        headers[name.strip().lower()] = value.strip()
    split = urlsplit(target)
    route = routes.get(split.path)
    methods = route.methods if route is not None else ("GET", "HEAD")
    max_body = route.max_body if route is not None else 0
    if method not in methods:
        return error_bytes(HTTPStatus.METHOD_NOT_ALLOWED, method)
    if not host_allowed(headers.get("host"), loopback_only):
        return error_bytes(HTTPStatus.FORBIDDEN, method)
    length_text = headers.get("content-length", "0") or "0"
    if "transfer-encoding" in headers:  # chunked bodies are not taken: send a Content-Length
        return error_bytes(HTTPStatus.LENGTH_REQUIRED, method)
    if not length_text.isdigit() or int(length_text) > max_body:
        return error_bytes(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, method)
    length = int(length_text)
    body_start = end + sep
    if len(inbox) - body_start < length:
        return None  # the body is still coming (within the same head deadline)
    body = bytes(inbox[body_start : body_start + length])
    return Request(method, split.path, split.query, headers, body)


def host_allowed(host: str | None, loopback_only: bool) -> bool:
    """Bound to loopback, answer only to loopback names: a rebinding web page gets nothing."""
    if not loopback_only or host is None:
        return True  # HTTP/1.0 clients may omit it; they reached a loopback socket anyway
    return is_loopback(host_name(host).lower())
