"""Every bad input is one line on standard error and exit code 2, through the real CLI, with no
traceback, no hang and bounded memory, before anything flies: files of the wrong kind (FIFO,
device, directory, huge), broken encodings, nested or oversized JSON and TOML, zip bombs, corrupt
policy archives and policies that carry a pickle (refused without running it), calibration files
with bad values, image headers that claim more pixels than a camera has, command-line misuse and
numbers out of range; and a drone whose rigid body the motion capture never sees is never sent.

`CASES` names each kind of bad input that needs only the one-line check; the policy, calibration
and motion-capture cases that check more have tests of their own. The reliability table counts
every case of this file (tools/reliability_table.py).
"""

from __future__ import annotations

import io
import os
import pickle
import shutil
import socket
import struct
import subprocess
import sys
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


# Command-line misuse: what argparse or the commands refuse before anything runs.
MISUSE: dict[str, list[str]] = {
    "demo: zero games": ["demo", "--games", "0"],
    "demo: games not a number": ["demo", "--games", "many"],
    "demo: unknown strategy": ["demo", "--strategy", "luck"],
    "demo: too few drones": ["demo", "--drones", "2"],
    "demo: mistake rate above 1": ["demo", "--mistakes", "1.5"],
    "demo: unknown fault": ["demo", "--faults", "meteor"],
    "kiosk: unknown schedule": ["kiosk", "--sim", "--schedule", "sometimes"],
    "kiosk: negative max games": ["kiosk", "--sim", "--max-games", "-1"],
    "kiosk: display port out of range": ["kiosk", "--sim", "--display-port", "70000"],
    "kiosk: unknown option": ["kiosk", "--sim", "--turbo"],
    "report: records file missing": ["report", "/nonexistent/games.jsonl"],
    "unknown command": ["fly-away"],
}
for name, args in MISUSE.items():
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


# --- policies that carry a pickle: refused by eval and by the kiosk, and the code never runs ---------


class RunsCode:
    """Unpickling this runs a shell command that leaves a marker file behind."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def pickled_object_array(tmp: Path, marker: Path) -> Path:
    arrays = policy_arrays()
    arrays["q"] = np.array([RunsCode(marker)], dtype=object)
    path = tmp / "policy.npz"
    np.savez(path, **arrays)  # numpy pickles object arrays on save
    return path


def raw_pickle(tmp: Path, marker: Path) -> Path:
    path = tmp / "policy.npz"
    path.write_bytes(pickle.dumps(RunsCode(marker)))
    return path


def npy_pickle(tmp: Path, marker: Path) -> Path:
    path = tmp / "policy.npz"
    np.save(path.with_suffix(".npy"), np.array([RunsCode(marker)], dtype=object), allow_pickle=True)
    path.with_suffix(".npy").rename(path)
    return path


def wrong_shape(tmp: Path, marker: Path) -> Path:
    arrays = policy_arrays()
    arrays["q"] = arrays["q"][:100]
    path = tmp / "policy.npz"
    np.savez(path, **arrays)
    return path


def nan_values(tmp: Path, marker: Path) -> Path:
    arrays = policy_arrays()
    q = arrays["q"].copy()
    q[5, 3] = np.nan
    arrays["q"] = q
    path = tmp / "policy.npz"
    np.savez(path, **arrays)
    return path


def not_a_zip(tmp: Path, marker: Path) -> Path:
    path = tmp / "policy.npz"
    path.write_bytes(b"PK\x03\x04 this is not really a zip archive")
    return path


POLICIES: dict[str, Callable[[Path, Path], Path]] = {
    "policy: object array with a pickle payload": pickled_object_array,
    "policy: a raw pickle named .npz": raw_pickle,
    "policy: a pickled .npy named .npz": npy_pickle,
    "policy: q of the wrong shape": wrong_shape,
    "policy: NaN in q": nan_values,
    "policy: broken archive": not_a_zip,
}


@pytest.mark.parametrize("case", list(POLICIES))
def test_bad_policy_is_refused_without_running_code(tmp_path, capsys, case):
    marker = tmp_path / "code-ran"
    path = POLICIES[case](tmp_path, marker)
    for argv in (
        ["eval", str(path), "--json"],
        ["kiosk", "--sim", "--fast", "--max-games", "1", "--policy", str(path)],
    ):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and str(path) in err, err
    assert not marker.exists(), "unpickling ran foreign code"


def test_pickle_payload_refused_in_a_fresh_process(tmp_path):
    """The same, through the installed command in its own process (nothing imported beforehand)."""
    marker = tmp_path / "code-ran"
    path = pickled_object_array(tmp_path, marker)
    # The payload is live: unpickling it on purpose runs the command.
    with np.load(path, allow_pickle=True) as npz:
        npz["q"]
    assert marker.exists()
    marker.unlink()
    proc = subprocess.run(
        [sys.executable, "-m", "swarmplay_rt", "eval", str(path), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        cwd=tmp_path,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "pickle" in proc.stderr.lower()
    assert not marker.exists()


# --- calibration files with bad values: the loader names the file, before anything flies --------------


CALIB_EDITS: dict[str, tuple[str, str, str]] = {
    "arena: missing [separation] horizontal_m": ("arena.toml", "horizontal_m = 0.25\n", ""),
    "arena: board size of the wrong type": ("arena.toml", "size_m = [1.0, 1.2]", 'size_m = "big"'),
    "arena: speed limit out of range": (
        "arena.toml",
        "max_velocity_m_s = [1.0, 1.0, 1.0]",
        "max_velocity_m_s = [100.0, 1.0, 1.0]",
    ),
    "arena: geofence inverted": ("arena.toml", "max_m = [0.9, 1.3, 2.2]", "max_m = [-2.0, 1.3, 2.2]"),
    "arena: not TOML": ("arena.toml", "[board]", "[board"),
    "drones: missing rigid_body": ("drones.toml", 'rigid_body = "cf3"\n', ""),
    "drones: uri of the wrong type": ("drones.toml", 'uri = "radio://0/80/2M/E7E7E7E702"', "uri = 42"),
    "drones: radio channel out of range": (
        "drones.toml",
        'uri = "radio://0/80/2M/E7E7E7E701"',
        'uri = "radio://0/200/2M/E7E7E7E701"',
    ),
    "drones: two drones on one rigid body": ("drones.toml", 'rigid_body = "cf2"', 'rigid_body = "cf1"'),
    "drones: unknown format_version": ("drones.toml", "format_version = 1", "format_version = 99"),
    "camera: missing image size": ("camera.toml", "height = 480\n", ""),
    "camera: corners of the wrong type": (
        "camera.toml",
        "corners_px = [[147.2, 34.8], [492.8, 34.8], [492.8, 445.2], [147.2, 445.2]]",
        'corners_px = "top left"',
    ),
    "camera: corners outside the image": (
        "camera.toml",
        "[492.8, 445.2], [147.2, 445.2]]",
        "[4928.0, 4452.0], [147.2, 445.2]]",
    ),
}


def _broken_calib(tmp_path: Path, case: str) -> Path:
    name, old, new = CALIB_EDITS[case]
    folder = tmp_path / "calib"
    shutil.copytree(CALIB, folder)
    path = folder / name
    text = path.read_text()
    assert old in text, f"the calibration file changed: update the case {case!r}"
    path.write_text(text.replace(old, new, 1))
    return folder


@pytest.mark.parametrize("case", list(CALIB_EDITS))
def test_bad_calibration_exits_2_before_anything_flies(tmp_path, capsys, case):
    folder = _broken_calib(tmp_path, case)
    file_name = CALIB_EDITS[case][0]
    for argv in (
        ["check", "--sim", "--calib", str(folder)],
        [
            "kiosk",
            "--calib",
            str(folder),
            "--connect-timeout",
            "0.1",
        ],  # the real rig: refused before any device
    ):
        assert cli.main(argv) == 2, (argv, capsys.readouterr())
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and file_name in err, err


# --- motion capture at run time ------------------------------------------------------------------------


def test_a_drone_whose_body_is_never_seen_is_never_sent():
    """An unknown or missing rigid body at run time: that drone stays on its pad (a safe state)."""
    from swarmplay_rt.arena import load_arena
    from swarmplay_rt.flight import FlightStack
    from swarmplay_rt.ports import MocapFrame, SetpointBatch

    arena = load_arena()
    stack = FlightStack(arena, 3)
    out = SetpointBatch.zeros(3)
    pads = arena.pads_m[:3] + np.array([0.0, 0.0, arena.rest_offset_m])
    for k in range(1, 30):
        pos = pads.copy()
        pos[1] = np.nan  # drone 2's body is not in the stream
        seen = np.array([True, False, True])
        quat = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1))
        frame = MocapFrame(k * 10_000_000, k, pos, quat, seen)
        stack.step(k * 10_000_000, frame, None, out)
    assert stack.choose_drone_for_cell(1) in (0, 2)
    # Even the nearest cell to drone 2's pad gets another drone.
    cell_near_2 = int(np.argmin(np.hypot(*(arena.cells_m[:, :2] - arena.pads_m[1, :2]).T))) + 1
    assert stack.choose_drone_for_cell(cell_near_2) != 1
    assert stack.choose_drone_for_cell(cell_near_2, exclude=(0, 2)) is None
