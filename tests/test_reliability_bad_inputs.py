"""Every bad input is one line on standard error and exit code 2, through the real CLI, with no
traceback, no hang and bounded memory: files of the wrong kind (FIFO, device, directory, huge),
broken encodings, nested or oversized JSON and TOML, zip bombs and corrupt policy archives, image
headers that claim more pixels than a camera has, and command-line numbers out of range.

`CASES` names each kind of bad input; the reliability table counts them.
"""

from __future__ import annotations

import io
import os
import shutil
import socket
import struct
import tracemalloc
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from swarmplay_rt import cli
from swarmplay_rt.strategy.policy import default_policy_path, npz_bytes

REPO = Path(__file__).resolve().parent.parent
CALIB = REPO / "calib"
MEMORY_LIMIT_BYTES = 200 * 1024 * 1024  # what one refused input may cost at most (traced)

Setup = Callable[[Path], list[str]]
CASES: dict[str, Setup] = {}


def case(name: str) -> Callable[[Setup], Setup]:
    def register(setup: Setup) -> Setup:
        assert name not in CASES, name
        CASES[name] = setup
        return setup

    return register


# --- how a file reaches a command -------------------------------------------------------------


def later(run: Callable[..., list[str]], *args: object) -> Setup:
    """A case: `run(tmp, *args)` once the test has its temporary folder."""
    return lambda tmp: run(tmp, *args)


def calib_target(name: str) -> Callable[[Path, Callable[[Path], None]], list[str]]:
    return lambda tmp, make: calib_with(tmp, name, make)


CALIB_FILES = ("arena.toml", "drones.toml", "camera.toml")


def calib_with(tmp: Path, name: str, make: Callable[[Path], None]) -> list[str]:
    """arena and drones through `check --sim`; the camera file through `read-board --calib`."""
    folder = tmp / "calib"
    shutil.copytree(CALIB, folder)
    (folder / name).unlink()
    make(folder / name)
    if name == "camera.toml":
        image = tmp / "board.png"
        image.write_bytes(png_with_data(640, 480))
        return ["read-board", str(image), "--calib", str(folder / name), "--json"]
    return ["check", "--sim", "--calib", str(folder)]


def policy_with(tmp: Path, make: Callable[[Path], None]) -> list[str]:
    path = tmp / "policy.npz"
    make(path)
    return ["eval", str(path), "--json"]


def records_with(tmp: Path, make: Callable[[Path], None], json_out: bool = False) -> list[str]:
    path = tmp / "games.jsonl"
    make(path)
    return ["report", str(path), *(["--json"] if json_out else [])]


def kiosk_records_with(tmp: Path, make: Callable[[Path], None]) -> list[str]:
    path = tmp / "games.jsonl"
    make(path)
    return ["kiosk", "--sim", "--fast", "--max-games", "1", "--records", str(path)]


def image_with(tmp: Path, make: Callable[[Path], None]) -> list[str]:
    path = tmp / "board.png"
    make(path)
    return ["read-board", str(path), "--json"]


TARGETS: dict[str, Callable[[Path, Callable[[Path], None]], list[str]]] = {
    **{f"calib {name}": calib_target(name) for name in CALIB_FILES},
    "policy": policy_with,
    "records (report)": records_with,
    "records (kiosk)": kiosk_records_with,
    "image": image_with,
}

# --- files of the wrong kind, for every file a command reads ----------------------------------


def fifo(path: Path) -> None:
    os.mkfifo(path)


def directory(path: Path) -> None:
    path.mkdir()


def dev_zero(path: Path) -> None:
    path.symlink_to("/dev/zero")


def dev_null(path: Path) -> None:
    path.symlink_to("/dev/null")


def dangling(path: Path) -> None:
    path.symlink_to(path.parent / "nowhere")


def huge_sparse(path: Path) -> None:
    with open(path, "wb") as f:
        f.truncate(3 * 1024**3)  # 3 GiB of holes: costs no disk, must not be read


def unix_socket(path: Path) -> None:
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(path))
    sock.close()


WRONG_KIND = {
    "a FIFO": fifo,
    "a directory": directory,
    "a symlink to /dev/zero": dev_zero,
    "a dangling symlink": dangling,
    "a 3 GiB file": huge_sparse,
    "a socket": unix_socket,
}
for target, via in TARGETS.items():
    for kind, make in WRONG_KIND.items():
        CASES[f"{target}: {kind}"] = later(via, make)
for target in ("calib arena.toml", "policy", "image"):
    CASES[f"{target}: /dev/null (empty)"] = later(TARGETS[target], dev_null)


# --- text files: encodings and TOML limits -------------------------------------------------------


def writes(data: bytes) -> Callable[[Path], None]:
    return lambda path: path.write_bytes(data)


def edited(name: str, transform: Callable[[bytes], bytes]) -> Callable[[Path], None]:
    original = (CALIB / name).read_bytes()
    return lambda path: path.write_bytes(transform(original))


TEXT_BREAKS: dict[str, Callable[[bytes], bytes]] = {
    "invalid UTF-8": lambda b: b"\xff\xfe" + b,
    "a NUL byte": lambda b: b.replace(b"\n", b"\n\x00", 1),
    "cut in the middle": lambda b: b[: len(b) // 2] + b"[x",
    "deeply nested arrays": lambda b: b + b"\nbomb = " + b"[" * 100_000 + b"]" * 100_000 + b"\n",
    "deeply nested tables": lambda b: b + b"\n" + b"a = {b = " * 5000 + b"1" + b"}" * 5000 + b"\n",
    "empty": lambda b: b"",
    "binary noise": lambda b: bytes(range(256)) * 4,
    "UTF-16": lambda b: b.decode().encode("utf-16"),
}
for name in CALIB_FILES:
    for kind, transform in TEXT_BREAKS.items():
        CASES[f"calib {name}: {kind}"] = later(calib_with, name, edited(name, transform))


def replaced(name: str, old: str, new: str) -> Callable[[Path], None]:
    text = (CALIB / name).read_text()
    assert old in text, f"{name} changed: update the case ({old!r})"
    return lambda path: path.write_text(text.replace(old, new, 1))


VALUE_BREAKS = {
    "arena.toml": {
        "cruise altitude NaN": ("cruise_altitude_m = ", "cruise_altitude_m = nan #"),
        "cruise altitude infinite": ("cruise_altitude_m = ", "cruise_altitude_m = inf #"),
        "pad radius negative": ("radius_m = 0.08", "radius_m = -0.08"),
        "pad radius a 400-digit number": ("radius_m = 0.08", "radius_m = " + "9" * 400),
        "no pads": ("positions_m = [", "positions_m = [] #"),
    },
    "drones.toml": {
        "uri empty": ('uri = "radio://0/80/2M/E7E7E7E701"', 'uri = ""'),
        "uri with a 300-character address": (
            'uri = "radio://0/80/2M/E7E7E7E701"',
            'uri = "radio://0/80/2M/' + "E7" * 150 + '"',
        ),
        "rigid body empty": ('rigid_body = "cf1"', 'rigid_body = ""'),
        "format version a 400-digit number": ("format_version = 1", "format_version = " + "9" * 400),
    },
    "camera.toml": {
        "image width zero": ("width = 640", "width = 0"),
        "image width a 400-digit number": ("width = 640", "width = " + "9" * 400),
        "image width 10^12": ("width = 640", "width = 1000000000000"),
        "corners NaN": ("[147.2, 34.8]", "[nan, 34.8]"),
    },
}
for name, breaks in VALUE_BREAKS.items():
    for kind, (old, new) in breaks.items():
        CASES[f"calib {name}: {kind}"] = later(calib_with, name, replaced(name, old, new))


# --- policy archives ------------------------------------------------------------------------------


def policy_arrays() -> dict[str, np.ndarray]:
    with np.load(default_policy_path(), allow_pickle=False) as npz:
        return {name: npz[name] for name in npz.files}


def zip_member(name: str, payload: bytes, *, declared: int | None = None, deflate: bool = True) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(
        buffer, "w", compression=zipfile.ZIP_DEFLATED if deflate else zipfile.ZIP_STORED
    ) as zf:
        zf.writestr(name, payload)
    data = bytearray(buffer.getvalue())
    if declared is not None:  # rewrite the uncompressed size in the local and the central header
        local = data.index(b"PK\x03\x04")
        struct.pack_into("<I", data, local + 22, declared)
        central = data.index(b"PK\x01\x02")
        struct.pack_into("<I", data, central + 24, declared)
    return bytes(data)


def npy_header(shape: tuple[int, ...], descr: str = "<f8") -> bytes:
    header = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}".encode()
    header += b" " * (63 - len(header) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header


def zip_bomb(path: Path) -> None:
    buffer = io.BytesIO()
    with (
        zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as zf,
        zf.open("q.npy", "w", force_zip64=True) as member,
    ):
        member.write(npy_header((2**27,)))
        chunk = bytes(16 * 1024 * 1024)
        for _ in range(64):  # 1 GiB of zeros, a megabyte compressed
            member.write(chunk)
    path.write_bytes(buffer.getvalue())


def corrupt_member(path: Path) -> None:
    good = npz_bytes(policy_arrays())
    data = bytearray(good)
    start = data.index(b"PK\x03\x04") + 30 + len("q.npy") + 200
    data[start : start + 64] = b"\x00" * 64  # the deflate stream of q is broken
    path.write_bytes(bytes(data))


def huge_header_claim(path: Path) -> None:
    arrays = {k: v for k, v in policy_arrays().items() if k != "q"}
    good = zipfile.ZipFile(io.BytesIO(npz_bytes(arrays)))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for info in good.infolist():
            zf.writestr(info.filename, good.read(info))
        zf.writestr("q.npy", npy_header((10**12, 9)) + bytes(1024))
    path.write_bytes(buffer.getvalue())


def header_too_long(path: Path) -> None:
    header = b"{'descr': '<f8', 'fortran_order': False, 'shape': (1,), " + b" " * 200_000 + b"}\n"
    npy = b"\x93NUMPY\x02\x00" + struct.pack("<I", len(header)) + header + bytes(8)
    path.write_bytes(zip_member("q.npy", npy))


def lying_declared_size(path: Path) -> None:
    path.write_bytes(zip_member("q.npy", npy_header((4,)) + bytes(32), declared=2**31))


def many_members(path: Path) -> None:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        for i in range(5000):
            zf.writestr(f"m{i}.npy", b"")
    path.write_bytes(buffer.getvalue())


def policy_saved(
    transform: Callable[[dict[str, np.ndarray]], dict[str, np.ndarray]],
) -> Callable[[Path], None]:
    return lambda path: path.write_bytes(npz_bytes(transform(policy_arrays())))


def with_q(q: np.ndarray) -> Callable[[dict[str, np.ndarray]], dict[str, np.ndarray]]:
    return lambda arrays: {**arrays, "q": q}


POLICY_BREAKS: dict[str, Callable[[Path], None]] = {
    "a 1 GiB zip-bomb member": zip_bomb,
    "a corrupt compressed member": corrupt_member,
    "a header claiming 10^12 values": huge_header_claim,
    "an array header of 200 kB": header_too_long,
    "a member declaring 2 GiB": lying_declared_size,
    "5000 members": many_members,
    "truncated archive": lambda p: p.write_bytes(npz_bytes(policy_arrays())[:5000]),
    "q of complex numbers": policy_saved(lambda a: {**a, "q": a["q"].astype(np.complex64)}),
    "q of strings": policy_saved(with_q(np.full((19683, 9), "x"))),
    "q infinite": policy_saved(with_q(np.full((19683, 9), np.inf))),
    "q one-dimensional": policy_saved(with_q(np.zeros(19683 * 9))),
    "metadata missing": policy_saved(lambda a: {"q": a["q"]}),
    "metadata array instead of scalar": policy_saved(lambda a: {**a, "episodes": np.arange(3)}),
    "empty archive": lambda p: p.write_bytes(zip_member("nothing.txt", b"")[:0] or b"PK\x05\x06" + bytes(18)),
}
for kind, make in POLICY_BREAKS.items():
    CASES[f"policy: {kind}"] = later(policy_with, make)


# --- records files (report, kiosk) ------------------------------------------------------------------

GOOD_LINE = b'{"game":1,"outcome":"draw","first_mover":"drones","strategy":"rl","moves":[]}\n'
RECORD_BREAKS: dict[str, bytes] = {
    "an array 100000 deep": GOOD_LINE + b"[" * 100_000 + b"]" * 100_000 + b"\n",
    "an object 100000 deep": GOOD_LINE + b'{"a":' * 100_000 + b"1" + b"}" * 100_000 + b"\n",
    "nested 40 deep": GOOD_LINE + b'{"a":' * 40 + b"1" + b"}" * 40 + b"\n",
    "a 5000-digit number": GOOD_LINE + b'{"game":' + b"9" * 5000 + b"}\n",
    "a 5000-digit float": GOOD_LINE + b'{"t":1.' + b"5" * 5000 + b"}\n",
    "NaN": GOOD_LINE + b'{"game":2,"t":NaN}\n',
    "Infinity": GOOD_LINE + b'{"game":2,"t":-Infinity}\n',
    "1e999": GOOD_LINE + b'{"game":2,"t":1e999}\n',
    "invalid UTF-8": GOOD_LINE + b'{"game":2,"who":"\xff\xfe"}\n',
    "a line of 2 MiB": GOOD_LINE + b'{"game":2,"pad":"' + b"x" * (2 * 1024 * 1024) + b'"}\n',
    "a line that is not an object": GOOD_LINE + b"[1,2,3]\n",
    "garbage mid-file": GOOD_LINE + b"garbage\n" + GOOD_LINE,
}
for kind, data in RECORD_BREAKS.items():
    CASES[f"records (report): {kind}"] = later(records_with, writes(data))
for kind in ("an array 100000 deep", "a 5000-digit number", "NaN", "invalid UTF-8"):
    CASES[f"records (kiosk): {kind}"] = later(kiosk_records_with, writes(RECORD_BREAKS[kind]))


# --- images: headers checked before decoding ---------------------------------------------------------


def png_header(width: int, height: int) -> bytes:
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    return b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + chunk + struct.pack(">I", zlib.crc32(chunk))


def png_with_data(width: int, height: int) -> bytes:
    raw = zlib.compress(b"\x00" * (1 + 3 * width) * height, 9)
    idat = b"IDAT" + raw
    end = b"IEND"
    return (
        png_header(width, height)
        + struct.pack(">I", len(raw)) + idat + struct.pack(">I", zlib.crc32(idat))
        + struct.pack(">I", 0) + end + struct.pack(">I", zlib.crc32(end))
    )  # fmt: skip


def jpeg_header(width: int, height: int) -> bytes:
    sof = b"\xff\xc0" + struct.pack(">HBHHB", 11, 8, height, width, 1) + b"\x01\x11\x00"
    return b"\xff\xd8\xff\xe0" + struct.pack(">H", 16) + b"JFIF\x00\x01\x01\x00\x00\x01\x00\x01\x00\x00" + sof


def bmp_header(width: int, height: int) -> bytes:
    return (
        b"BM"
        + struct.pack("<IHHI", 54, 0, 0, 54)
        + struct.pack("<IiiHHIIiiII", 40, width, height, 1, 24, 0, 0, 0, 0, 0, 0)
    )


IMAGE_BREAKS: dict[str, bytes] = {
    "a PNG header claiming 60000 x 60000": png_header(60000, 60000) + bytes(64),
    "a PNG of 20000 x 20000 (compressed small)": png_with_data(20000, 20000),
    "a PNG header claiming 0 x 0": png_header(0, 0),
    "a PNG cut after its header": png_header(640, 480),
    "a JPEG header claiming 65000 x 65000": jpeg_header(65000, 65000) + bytes(64),
    "a JPEG cut after its header": jpeg_header(640, 480),
    "a BMP header claiming 100000 x 100000": bmp_header(100000, 100000) + bytes(64),
    "a GIF": b"GIF89a" + bytes(64),
    "a TIFF": b"II*\x00" + bytes(64),
    "text": b"this is not an image\n",
    "an empty file": b"",
}
for kind, data in IMAGE_BREAKS.items():
    CASES[f"image: {kind}"] = later(image_with, writes(data))


# --- command-line numbers ---------------------------------------------------------------------------


def argv(*args: str) -> Setup:
    return lambda tmp: list(args)


NUMBERS: dict[str, list[str]] = {
    "demo: negative seed": ["demo", "--seed", "-5"],
    "demo: seed above 2^32": ["demo", "--seed", str(2**40)],
    "demo: more drones than pads": ["demo", "--drones", "8"],
    "demo: 1000 drones": ["demo", "--drones", "1000"],
    "demo: think time infinite": ["demo", "--think", "inf"],
    "demo: think time NaN": ["demo", "--think", "nan"],
    "demo: think time negative": ["demo", "--think", "-1"],
    "demo: think time of a day": ["demo", "--think", "86400"],
    "demo: mistakes NaN": ["demo", "--mistakes", "nan"],
    "demo: a billion games": ["demo", "--games", "1000000000"],
    "demo: faults all,bogus": ["demo", "--faults", "all,bogus"],
    "demo: faults empty": ["demo", "--faults", ","],
    "demo: display port out of range": ["demo", "--display", "--display-port", "65536"],
    "kiosk: negative seed": ["kiosk", "--sim", "--seed", "-1"],
    "kiosk: more drones than pads": ["kiosk", "--sim", "--drones", "8"],
    "kiosk: think time infinite": ["kiosk", "--sim", "--think", "inf"],
    "kiosk: abandon-after infinite": ["kiosk", "--sim", "--abandon-after", "inf"],
    "kiosk: abandon-after NaN": ["kiosk", "--sim", "--abandon-after", "nan"],
    "kiosk: connect-timeout zero": ["kiosk", "--connect-timeout", "0"],
    "kiosk: connect-timeout NaN": ["kiosk", "--connect-timeout", "nan"],
    "kiosk: max games zero": ["kiosk", "--sim", "--max-games", "0"],
    "kiosk: mistakes negative": ["kiosk", "--sim", "--mistakes", "-0.1"],
    "kiosk: display host unresolvable": [
        "kiosk",
        "--sim",
        "--display",
        "--display-host",
        "no.such.host.invalid",
    ],
    "check: negative seed": ["check", "--sim", "--seed", "-1"],
    "check: timeout NaN": ["check", "--sim", "--timeout", "nan"],
    "check: timeout infinite": ["check", "--sim", "--timeout", "inf"],
    "train: negative seed": ["train", "--seed", "-1", "--episodes", "10"],
    "train: zero episodes": ["train", "--episodes", "0"],
    "train: alpha NaN": ["train", "--alpha", "nan", "--episodes", "10"],
    "train: reward infinite": ["train", "--reward-win", "inf", "--episodes", "10"],
    "seed not a number": ["demo", "--seed", "0x10"],
}
for name, args in NUMBERS.items():
    CASES[name] = argv(*args)


@case("demo: display port in use")
def busy_port(tmp: Path) -> list[str]:
    holder = socket.socket()
    holder.bind(("127.0.0.1", 0))
    holder.listen()
    busy_port.holder = holder  # type: ignore[attr-defined]  # kept open for the case
    return ["demo", "--display", "--display-port", str(holder.getsockname()[1])]


@case("kiosk: display port in use")
def busy_port_kiosk(tmp: Path) -> list[str]:
    return ["kiosk", *busy_port(tmp)[1:]]


# --- the test -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, name):
    args = CASES[name](tmp_path)
    tracemalloc.start()
    try:
        try:
            code = cli.main(args)
        except SystemExit as stop:  # argparse's usage errors
            code = stop.code
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
        holder = getattr(busy_port, "holder", None)
        if holder is not None:
            holder.close()
            del busy_port.holder  # type: ignore[attr-defined]
    err = capsys.readouterr().err.strip()
    assert code == 2, (name, err)
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    assert peak < MEMORY_LIMIT_BYTES, f"{name}: {peak / 1e6:.0f} MB traced"


def test_there_are_at_least_100_kinds_of_bad_input():
    assert len(CASES) >= 100, len(CASES)
