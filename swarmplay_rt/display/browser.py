"""A minimal headless-Chromium driver over the DevTools protocol, standard library only.

Used by the display's browser tests and by tools/screenshot_display.py (the product itself never
starts a browser). Chromium is started with `--remote-debugging-pipe`: it reads protocol commands
from file descriptor 3 and writes replies and events to descriptor 4, each message a JSON object
followed by a NUL byte. That needs no websocket client and opens no debugging port.

The flags below keep Chromium off the network (no updates, sync, QUIC or first-run fetches), which
matters on a closed network where such fetches would hang or fail.
"""

from __future__ import annotations

import base64
import contextlib
import fcntl
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from collections import deque
from pathlib import Path
from typing import Any

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")

QUIET_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--hide-scrollbars",
    "--mute-audio",
)

AUTOPLAY_FLAG = "--autoplay-policy=no-user-gesture-required"
"""Lets a page start audio without a touch; without it Chromium keeps audio suspended, as a kiosk
browser does until a visitor taps the screen."""


class BrowserError(RuntimeError):
    """Chromium did not start, did not answer in time, or a page script failed."""


def find_chromium() -> str | None:
    """The path of a Chromium executable on PATH, or None."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


class HeadlessChromium:
    """One headless Chromium with one page, driven through the DevTools pipe.

    width / height: the page's viewport in CSS pixels (screenshots have this size).
    timeout_s: how long one protocol command may take before BrowserError.
    """

    def __init__(
        self,
        executable: str | None = None,
        *,
        width: int = 1280,
        height: int = 800,
        timeout_s: float = 20.0,
        autoplay: bool = True,
    ) -> None:
        found = executable or find_chromium()
        if found is None:
            raise BrowserError("no Chromium found on PATH (Debian: apt-get install chromium)")
        self.executable: str = found
        self.width = width
        self.height = height
        self.timeout_s = timeout_s
        self.autoplay = autoplay
        self.exceptions: list[str] = []
        """Uncaught script errors reported by the page, in order."""
        self._process: subprocess.Popen[bytes] | None = None
        self._profile: str | None = None
        self._to_browser: int | None = None
        self._from_browser: int | None = None
        self._buffer = b""
        self._next_id = 0
        self._session: str | None = None
        self._events: deque[dict[str, Any]] = deque(maxlen=200)

    # --- lifecycle ------------------------------------------------------------------------

    def start(self) -> HeadlessChromium:
        self._profile = tempfile.mkdtemp(prefix="swarmplay-chromium-")
        cmd_read, cmd_write = os.pipe()  # we write commands, Chromium reads them on fd 3
        res_read, res_write = os.pipe()  # Chromium writes replies on fd 4, we read them
        # Move the child's ends out of the way of 3 and 4, then let bash place them there:
        # doing the dup2 in Python (preexec_fn) could clobber subprocess's own error pipe.
        child_in = fcntl.fcntl(cmd_read, fcntl.F_DUPFD, 100)
        child_out = fcntl.fcntl(res_write, fcntl.F_DUPFD, 100)
        for fd in (cmd_read, res_write):
            os.close(fd)
        args = [
            *QUIET_FLAGS,
            *((AUTOPLAY_FLAG,) if self.autoplay else ()),
            f"--user-data-dir={self._profile}",
            f"--window-size={self.width},{self.height}",
            "--remote-debugging-pipe",
            "about:blank",
        ]
        # bash, not sh: dash cannot redirect descriptors above 9.
        shell = shutil.which("bash") or "/bin/bash"
        script = f'exec "$0" "$@" 3<&{child_in} 4>&{child_out} {child_in}<&- {child_out}>&-'
        try:
            self._process = subprocess.Popen(
                [shell, "-c", script, self.executable, *args],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                pass_fds=(child_in, child_out),
            )
        finally:
            os.close(child_in)
            os.close(child_out)
        self._to_browser, self._from_browser = cmd_write, res_read
        try:
            self._open_page()
        except BaseException:
            self.close()  # no stray browser or profile folder when the start fails
            raise
        return self

    def _open_page(self) -> None:
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        self._session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        self.send("Page.enable")
        self.send("Runtime.enable")
        self.send(
            "Emulation.setDeviceMetricsOverride",
            {"width": self.width, "height": self.height, "deviceScaleFactor": 1, "mobile": False},
        )

    def close(self) -> None:
        process, self._process = self._process, None
        if process is not None:
            with contextlib.suppress(BrowserError, OSError):
                self.send("Browser.close", session=False, timeout_s=3.0)
            try:
                process.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=5.0)
        for fd in (self._to_browser, self._from_browser):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._to_browser = self._from_browser = None
        if self._profile is not None:
            shutil.rmtree(self._profile, ignore_errors=True)
            self._profile = None

    def __enter__(self) -> HeadlessChromium:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- page operations ------------------------------------------------------------------

    def open(self, url: str, *, timeout_s: float | None = None) -> None:
        """Navigate the page to url and wait until it has loaded."""
        self.send("Page.navigate", {"url": url})
        self.wait_for("document.readyState === 'complete'", timeout_s=timeout_s)

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page (JSON-able values only)."""
        reply = self.send(
            "Runtime.evaluate", {"expression": expression, "returnByValue": True, "awaitPromise": True}
        )
        if "exceptionDetails" in reply:
            raise BrowserError(f"page script failed: {reply['exceptionDetails'].get('text', '?')}")
        return reply.get("result", {}).get("value")

    def wait_for(self, expression: str, *, timeout_s: float | None = None, interval_s: float = 0.05) -> Any:
        """Evaluate expression until it is truthy; return that value. BrowserError on timeout."""
        deadline = time.monotonic() + (self.timeout_s if timeout_s is None else timeout_s)
        value = None
        while time.monotonic() < deadline:
            value = self.evaluate(expression)
            if value:
                return value
            time.sleep(interval_s)
        raise BrowserError(f"timed out waiting for {expression!r} (last value {value!r})")

    def click(self, x: float, y: float) -> None:
        """A real mouse click (press and release) at viewport coordinates x, y (CSS pixels)."""
        for kind in ("mousePressed", "mouseReleased"):
            self.send(
                "Input.dispatchMouseEvent", {"type": kind, "x": x, "y": y, "button": "left", "clickCount": 1}
            )

    def screenshot(self, path: str | Path) -> Path:
        """Save a PNG of the viewport."""
        reply = self.send("Page.captureScreenshot", {"format": "png"})
        out = Path(path)
        out.write_bytes(base64.b64decode(reply["data"]))
        return out

    # --- protocol -------------------------------------------------------------------------

    def send(
        self,
        method: str,
        params: dict[str, Any] | None = None,
        *,
        session: bool = True,
        timeout_s: float | None = None,
    ) -> dict[str, Any]:
        """Send one command and wait for its reply (events that arrive meanwhile are kept aside)."""
        if self._to_browser is None:
            raise BrowserError("the browser is not running")
        self._next_id += 1
        message: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if session and self._session is not None:
            message["sessionId"] = self._session
        data = json.dumps(message).encode("utf-8") + b"\0"
        try:
            while data:
                written = os.write(self._to_browser, data)
                data = data[written:]
        except OSError as exc:  # EPIPE: the browser is gone (or never started)
            raise BrowserError(f"Chromium closed the DevTools pipe ({exc.strerror})") from None
        deadline = time.monotonic() + (self.timeout_s if timeout_s is None else timeout_s)
        while True:
            reply = self._receive(deadline)
            if reply.get("id") == message["id"]:
                if "error" in reply:
                    raise BrowserError(f"{method} failed: {reply['error'].get('message', reply['error'])}")
                result: dict[str, Any] = reply.get("result", {})
                return result
            self._note_event(reply)

    def _note_event(self, event: dict[str, Any]) -> None:
        self._events.append(event)
        if event.get("method") == "Runtime.exceptionThrown":
            details = event.get("params", {}).get("exceptionDetails", {})
            description = details.get("exception", {}).get("description") or details.get("text", "?")
            self.exceptions.append(str(description))

    def _receive(self, deadline: float) -> dict[str, Any]:
        assert self._from_browser is not None
        while b"\0" not in self._buffer:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise BrowserError("Chromium did not answer in time")
            ready, _, _ = select.select([self._from_browser], [], [], remaining)
            if not ready:
                continue
            chunk = os.read(self._from_browser, 1 << 16)
            if not chunk:
                raise BrowserError("Chromium closed the DevTools pipe (did it start?)")
            self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        message: dict[str, Any] = json.loads(raw)
        return message
