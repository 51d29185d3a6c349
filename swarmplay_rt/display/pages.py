"""The display's pages and their assets, read from the package once at start and held in memory
(the server never looks a request's path up on disk)."""

from __future__ import annotations

from importlib import resources

from swarmplay_rt.display.messages import messages_script

# A page's name -> its path (DisplayServer.url).
PAGES = {"visitor": "/", "operator": "/operator", "survey": "/survey"}

CONTENT_TYPES = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
}


def load_static(lang: str) -> dict[str, tuple[bytes, str]]:
    """The pages and their assets: URL path -> (body, Content-Type). `/static/messages.js` is the
    visitor texts in `lang` (`display.messages`)."""
    folder = resources.files("swarmplay_rt.display") / "static"
    files: dict[str, tuple[bytes, str]] = {}
    for entry in folder.iterdir():
        suffix = "." + entry.name.rsplit(".", 1)[-1] if "." in entry.name else ""
        if entry.is_file() and suffix in CONTENT_TYPES:
            files[f"/static/{entry.name}"] = (entry.read_bytes(), CONTENT_TYPES[suffix])
    files["/static/messages.js"] = (messages_script(lang).encode("utf-8"), CONTENT_TYPES[".js"])
    files["/"] = files["/static/visitor.html"]
    files["/visitor"] = files["/static/visitor.html"]
    files["/operator"] = files["/static/operator.html"]
    return files
