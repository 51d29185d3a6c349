"""Reading untrusted files with bounded work and memory, every failure an `InputError`.

An exhibition rig reads files that people edit, copy and sometimes break: a calibration file that
is a symlink to /dev/zero, a records file that is a FIFO, a policy file with a zip-bomb member.
Everything here checks before it reads: the file is a regular file, its size is below the limit,
and what is read is read with an upper bound even if the file grows meanwhile (opened with
O_NONBLOCK so that a FIFO swapped in after the check cannot hang the read).
"""

from __future__ import annotations

import json
import math
import os
import stat
import tomllib
from collections.abc import Iterator
from typing import Any

from swarmplay_rt.errors import InputError

KIB = 1024
MIB = 1024 * KIB

# Limits of JSON and TOML values (records, calibration): far above anything the product writes.
MAX_DEPTH = 32  # a record nests 3 levels deep
MAX_NUMBER_CHARS = 40  # a float of 17 significant digits with exponent, or a 64-bit integer


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device file"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _oserror(exc: OSError) -> str:
    return exc.strerror or str(exc)


def open_regular(path: str | os.PathLike[str], max_bytes: int, what: str) -> tuple[int, int]:
    """Open a regular file of at most `max_bytes` for reading; returns (fd, size). Refuses
    directories, FIFOs, devices and sockets (after following symlinks) by name."""
    source = os.fspath(path)
    try:
        info = os.stat(source)
    except OSError as exc:
        raise InputError(f"cannot read the {what}: {_oserror(exc)}", source=source) from exc
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"the {what} is {_kind(info.st_mode)}, not a file", source=source)
    if info.st_size > max_bytes:
        raise InputError(
            f"the {what} is {info.st_size} bytes, more than the {max_bytes} allowed", source=source
        )
    try:
        fd = os.open(source, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        raise InputError(f"cannot read the {what}: {_oserror(exc)}", source=source) from exc
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):  # swapped between the check and the open
        os.close(fd)
        raise InputError(f"the {what} is {_kind(info.st_mode)}, not a file", source=source)
    return fd, info.st_size


def read_bytes(path: str | os.PathLike[str], max_bytes: int, what: str) -> bytes:
    """The bytes of a regular file of at most `max_bytes` (checked before and while reading)."""
    fd, _ = open_regular(path, max_bytes, what)
    chunks: list[bytes] = []
    total = 0
    try:
        while True:
            chunk = os.read(fd, min(MIB, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:
                raise InputError(f"the {what} grew past {max_bytes} bytes while read", source=str(path))
    except OSError as exc:
        raise InputError(f"cannot read the {what}: {_oserror(exc)}", source=str(path)) from exc
    finally:
        os.close(fd)
    return b"".join(chunks)


def decode_text(data: bytes, what: str, source: str) -> str:
    """UTF-8 text, or an InputError naming the first bad byte."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(
            f"the {what} is not UTF-8 text (bad byte at offset {exc.start})", source=source
        ) from exc
    if "\x00" in text:
        raise InputError(f"the {what} holds a NUL byte (offset {text.index(chr(0))})", source=source)
    return text


def read_text(path: str | os.PathLike[str], max_bytes: int, what: str) -> str:
    return decode_text(read_bytes(path, max_bytes, what), what, os.fspath(path))


def iter_lines(
    path: str | os.PathLike[str], max_bytes: int, max_line_bytes: int, what: str
) -> Iterator[tuple[int, bytes]]:
    """(line number, bytes without the newline) of a regular file, each line at most
    `max_line_bytes` (a longer line is an InputError naming it); the last line may lack its newline."""
    fd, _ = open_regular(path, max_bytes, what)
    source = os.fspath(path)
    try:
        buffer = b""
        number = 0
        total = 0
        while True:
            try:
                chunk = os.read(fd, 256 * KIB)
            except OSError as exc:
                raise InputError(f"cannot read the {what}: {_oserror(exc)}", source=source) from exc
            total += len(chunk)
            if total > max_bytes:
                raise InputError(f"the {what} grew past {max_bytes} bytes while read", source=source)
            if not chunk:
                break
            buffer += chunk
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                number += 1
                if len(line) > max_line_bytes:
                    raise InputError(f"line {number} is longer than {max_line_bytes} bytes", source=source)
                yield number, line
            if len(buffer) > max_line_bytes:
                raise InputError(f"line {number + 1} is longer than {max_line_bytes} bytes", source=source)
        if buffer:
            yield number + 1, buffer
    finally:
        os.close(fd)


def _number_hook(kind: type) -> Any:
    def parse(text: str) -> Any:
        if len(text) > MAX_NUMBER_CHARS:
            raise ValueError(f"a number of {len(text)} characters (at most {MAX_NUMBER_CHARS})")
        value = kind(text)
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"a number out of range ({text[:20]})")
        return value

    return parse


def _refuse_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number JSON allows")


def depth_of(value: Any, limit: int = MAX_DEPTH) -> int:
    """Nesting depth of a parsed JSON / TOML value (1 for a scalar), counted up to `limit` + 1."""
    deepest = 1
    stack: list[tuple[Any, int]] = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        deepest = max(deepest, depth)
        if depth > limit:
            return depth
        if isinstance(item, dict):
            stack.extend((v, depth + 1) for v in item.values())
        elif isinstance(item, list):
            stack.extend((v, depth + 1) for v in item)
    return deepest


def parse_json(text: str | bytes) -> Any:
    """json.loads with bounded numbers: NaN, Infinity and numbers longer than MAX_NUMBER_CHARS raise
    ValueError; syntax errors raise json.JSONDecodeError (a ValueError) as usual."""
    return json.loads(
        text, parse_int=_number_hook(int), parse_float=_number_hook(float), parse_constant=_refuse_constant
    )


def loads_json(
    text: str | bytes, *, where: str, source: str | None = None, max_depth: int = MAX_DEPTH
) -> Any:
    """Parse JSON with bounded numbers (no NaN, no Infinity, no 5000-digit integers) and depth."""
    try:
        value = parse_json(text)
    except RecursionError as exc:
        raise InputError(f"{where} is nested too deeply", source=source) from exc
    except json.JSONDecodeError as exc:
        raise InputError(f"{where} is not JSON ({exc.msg} at column {exc.colno})", source=source) from exc
    except (ValueError, UnicodeDecodeError) as exc:
        raise InputError(f"{where} is not valid JSON: {exc}", source=source) from exc
    if depth_of(value, max_depth) > max_depth:
        raise InputError(f"{where} is nested more than {max_depth} deep", source=source)
    return value


def load_toml(path: str | os.PathLike[str], what: str, max_bytes: int = 256 * KIB) -> dict[str, Any]:
    """A TOML file of at most `max_bytes`, UTF-8, nested at most MAX_DEPTH deep, numbers finite."""
    source = os.fspath(path)
    text = read_text(path, max_bytes, what)
    try:
        data = tomllib.loads(text)
    except RecursionError as exc:
        raise InputError(f"the {what} is nested too deeply", source=source) from exc
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"the {what} is not valid TOML: {exc}", source=source) from exc
    if depth_of(data) > MAX_DEPTH:
        raise InputError(f"the {what} is nested more than {MAX_DEPTH} deep", source=source)
    bad = _first_bad_number(data)
    if bad is not None:
        raise InputError(f"{bad[0]} = {bad[1]} is not a finite 64-bit number", source=source)
    return data


def _first_bad_number(data: Any, prefix: str = "") -> tuple[str, str] | None:
    """The first integer outside TOML's 64-bit range or non-finite float, as (key path, text)."""
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for key, value in items:
        path = (
            f"{prefix}.{key}"
            if prefix and isinstance(key, str)
            else f"{prefix}[{key}]"
            if prefix
            else str(key)
        )
        if isinstance(value, bool):
            continue
        if isinstance(value, int) and not -(2**63) <= value < 2**63:
            return path, f"{str(value)[:12]}... ({len(str(value))} digits)"
        if isinstance(value, float) and not math.isfinite(value):
            return path, str(value)
        found = _first_bad_number(value, path) if isinstance(value, dict | list) else None
        if found is not None:
            return found
    return None


def load_npz(
    path: str | os.PathLike[str], *, max_bytes: int, max_member_bytes: int, what: str
) -> dict[str, Any]:
    """The arrays of an .npz archive, every member's declared size and array header checked before
    it is decompressed (a zip bomb, a header claiming 10^12 values, a corrupt member: InputError).
    Object arrays are refused (`allow_pickle=False`)."""
    import io
    import struct
    import zipfile
    import zlib

    import numpy as np

    source = os.fspath(path)
    data = read_bytes(path, max_bytes, what)
    arrays: dict[str, Any] = {}
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            infos = archive.infolist()
            if len(infos) > 64:
                raise InputError(f"the {what} has {len(infos)} members (at most 64)", source=source)
            for info in infos:
                name = info.filename
                if info.file_size > max_member_bytes:
                    raise InputError(
                        f"member {name} declares {info.file_size} bytes (at most {max_member_bytes})",
                        source=source,
                    )
                # ZipExtFile stops at the declared size and checks the CRC, so the declared size
                # bounds what decompression can produce.
                with archive.open(info) as member:
                    raw = member.read(max_member_bytes + 1)
                if len(raw) > max_member_bytes:
                    raise InputError(f"member {name} is larger than declared", source=source)
                arrays[name.removesuffix(".npy")] = _npy_array(raw, name, max_member_bytes, source, np)
    except InputError:
        raise
    except (
        zipfile.BadZipFile,
        zlib.error,
        EOFError,
        NotImplementedError,  # an unknown compression method
        RuntimeError,  # an encrypted member
        ValueError,  # zipfile's own "negative seek value" on a corrupt directory
        OSError,
        OverflowError,
        struct.error,
        KeyError,
        IndexError,
    ) as exc:
        raise InputError(f"the {what} is not a readable .npz archive ({exc})", source=source) from exc
    return arrays


def _npy_array(raw: bytes, name: str, max_bytes: int, source: str, np: Any) -> Any:
    import io

    stream = io.BytesIO(raw)
    try:
        version = np.lib.format.read_magic(stream)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(stream, max_header_size=4096)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(stream, max_header_size=4096)
        else:
            raise ValueError(f"npy format version {version}")
    except (ValueError, SyntaxError, TypeError) as exc:
        raise InputError(f"member {name} has a bad array header ({exc})", source=source) from exc
    if dtype.hasobject:
        raise InputError(
            f"member {name} holds Python objects (not allowed: the policy is read with allow_pickle=False)",
            source=source,
        )
    count = 1
    for extent in shape:
        count *= int(extent)
    declared = count * dtype.itemsize
    if declared > max_bytes or declared != len(raw) - stream.tell():
        raise InputError(
            f"member {name} claims {shape} values of {dtype} ({declared} bytes) but holds "
            f"{len(raw) - stream.tell()} bytes",
            source=source,
        )
    try:
        array = np.frombuffer(raw, dtype=dtype, count=count, offset=stream.tell())
    except ValueError as exc:
        raise InputError(f"member {name} cannot be read ({exc})", source=source) from exc
    array = array.reshape(shape[::-1]).T if fortran else array.reshape(shape)
    return array.copy()


# Images: the header is read before decoding, so a PNG claiming 60000 x 60000 pixels is refused
# before OpenCV allocates 10 GB for it.
MAX_IMAGE_BYTES = 64 * MIB
MAX_IMAGE_PIXELS = 40_000_000  # a 8K frame is 33 Mpx; the rig's camera gives 2 Mpx


def image_size(data: bytes) -> tuple[str, int, int] | None:
    """(format, width, height) from a PNG, JPEG or BMP header; None for any other data."""
    import struct

    if data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) >= 24 and data[12:16] == b"IHDR":
        width, height = struct.unpack(">II", data[16:24])
        return "PNG", width, height
    if data[:2] == b"BM" and len(data) >= 26:
        width, height = struct.unpack("<ii", data[18:26])
        return "BMP", abs(width), abs(height)
    if data[:2] == b"\xff\xd8":
        i = 2
        while i + 9 < len(data):
            if data[i] != 0xFF:
                return None
            marker = data[i + 1]
            if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:
                i += 2
                continue
            (length,) = struct.unpack(">H", data[i + 2 : i + 4])
            if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
                height, width = struct.unpack(">HH", data[i + 5 : i + 9])
                return "JPEG", width, height
            i += 2 + length
    return None


def read_image(path: str | os.PathLike[str], what: str = "image") -> Any:
    """A BGR uint8 image from a PNG, JPEG or BMP file, its size checked in the header first."""
    import cv2
    import numpy as np

    source = os.fspath(path)
    data = read_bytes(path, MAX_IMAGE_BYTES, what)
    size = image_size(data)
    if size is None:
        raise InputError(f"the {what} is not an image (PNG, JPEG or BMP)", source=source)
    kind, width, height = size
    if width < 1 or height < 1 or width * height > MAX_IMAGE_PIXELS:
        raise InputError(
            f"the {kind} header claims {width} x {height} pixels (at most {MAX_IMAGE_PIXELS})", source=source
        )
    try:
        image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    except cv2.error as exc:
        raise InputError(f"the {kind} image cannot be decoded ({exc.msg})", source=source) from exc
    if image is None:
        raise InputError(f"the {kind} image cannot be decoded", source=source)
    return image
