"""The policy file (`policy.npz`, its format in docs/STRATEGY.md): load, validate, save, greedy tables.

Format: `q` float (19683, 9), row = board code, column j = value of the drones playing cell j + 1,
plus the scalar metadata arrays in `METADATA_FIELDS`. No object arrays: `np.load(path,
allow_pickle=False)` reads it. Greedy play is the legal cell with the largest value, ties to the
lowest cell number; illegal entries are ignored (they may hold anything finite).

The table is read from the point of view of the player to move seen as the drones. To play the human
side, a strategy looks up the board with the roles swapped (`board.SWAP_ROLES`), which is a board on
which the drones are to move with the same piece counts mirrored.
"""

from __future__ import annotations

import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from swarmplay_rt.errors import InputError
from swarmplay_rt.game import board as b

FORMAT_VERSION = 1
METADATA_FIELDS: tuple[str, ...] = (
    "format_version",
    "algorithm",
    "episodes",
    "alpha",
    "gamma",
    "epsilon",
    "reward_win",
    "reward_loss",
    "reward_draw_first",
    "reward_draw_second",
    "seed",
    "opponent",
)
# Optional beside the contract's fields (files written before it lack it): `recipe`, one text scalar
# holding a JSON object with every parameter of the training run, phase by phase (see
# `strategy.td.TrainResult.recipe`). The contract's `alpha`, `epsilon` and `opponent` are those of
# the run as a whole (the first phase's rates, the curriculum's text); `recipe` says what each phase
# really used.
OPTIONAL_FIELDS: tuple[str, ...] = ("recipe",)
_INT_FIELDS = ("format_version", "episodes", "seed")
_STR_FIELDS = ("algorithm", "opponent", "recipe")
_FLOAT_FIELDS = (
    "alpha",
    "gamma",
    "epsilon",
    "reward_win",
    "reward_loss",
    "reward_draw_first",
    "reward_draw_second",
)
ALGORITHMS = ("ql", "sarsa", "sv")
POLICY_FILENAME = "policy.npz"


def greedy_indices(q: np.ndarray) -> np.ndarray:
    """(19683,) int8: the greedy move index 0..8 on every code (largest value, ties lowest), -1 if over."""
    masked = np.where(b.LEGAL_MASK, q, -np.inf)
    choice = np.argmax(masked, axis=1).astype(np.int8)
    return np.where(b.TERMINAL, np.int8(-1), choice).astype(np.int8)


@dataclass(frozen=True)
class Policy:
    """A validated Q table with its metadata and precomputed greedy moves."""

    q: np.ndarray
    metadata: Mapping[str, object]
    source: str = "<memory>"
    greedy: np.ndarray = field(init=False, repr=False)
    greedy_cell_list: list[int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        q = np.array(self.q, dtype=np.float64, copy=True)
        q.setflags(write=False)
        object.__setattr__(self, "q", q)
        greedy = greedy_indices(q)
        greedy.setflags(write=False)
        object.__setattr__(self, "greedy", greedy)
        object.__setattr__(self, "greedy_cell_list", (greedy.astype(np.int64) + 1).tolist())

    def greedy_cell(self, code: int, player: int = b.DRONE) -> int:
        """The greedy cell 1..9 for `player` on `code` (the human side looks up the swapped board)."""
        key = code if player == b.DRONE else int(b.SWAP_ROLES[code])
        return self.greedy_cell_list[key]


def _scalar(data: Mapping[str, np.ndarray], name: str, source: str) -> object:
    array = data[name]
    if array.dtype == object:
        raise InputError(f"metadata '{name}' is an object array; expected a plain scalar", source=source)
    if array.shape not in ((), (1,)):
        raise InputError(f"metadata '{name}' has shape {array.shape}; expected a scalar", source=source)
    value = array.reshape(()).item()
    if name in _STR_FIELDS:
        if not isinstance(value, str):
            raise InputError(f"metadata '{name}' must be text, got {array.dtype}", source=source)
        return value
    if name in _INT_FIELDS:
        if not np.issubdtype(array.dtype, np.integer):
            raise InputError(f"metadata '{name}' must be an integer, got {array.dtype}", source=source)
        return int(value)
    if not np.issubdtype(array.dtype, np.number) or np.issubdtype(array.dtype, np.complexfloating):
        raise InputError(f"metadata '{name}' must be a number, got {array.dtype}", source=source)
    value = float(value)
    if not np.isfinite(value):
        raise InputError(f"metadata '{name}' is not finite ({value})", source=source)
    return value


def validate_arrays(data: Mapping[str, np.ndarray], source: str = "<memory>") -> Policy:
    """Check a mapping of arrays against the policy format; return the Policy or raise InputError."""
    if "q" not in data:
        raise InputError("no 'q' array (the Q table) in the policy file", source=source)
    q = data["q"]
    if q.dtype == object or not np.issubdtype(q.dtype, np.floating):
        raise InputError(f"'q' must be a float array, got dtype {q.dtype}", source=source)
    if q.shape != (b.N_CODES, b.N_CELLS):
        raise InputError(f"'q' has shape {q.shape}; expected ({b.N_CODES}, {b.N_CELLS})", source=source)
    bad = ~np.isfinite(q) & b.LEGAL_MASK
    if bad.any():
        code, col = (int(x) for x in np.argwhere(bad)[0])
        raise InputError(
            f"'q' holds {int(bad.sum())} non-finite value(s) on legal moves, first at board code {code} "
            f"cell {col + 1}",
            source=source,
        )
    missing = [name for name in METADATA_FIELDS if name not in data]
    if missing:
        raise InputError(f"missing metadata array(s): {', '.join(missing)}", source=source)
    metadata = {name: _scalar(data, name, source) for name in METADATA_FIELDS}
    for name in OPTIONAL_FIELDS:
        if name in data:
            metadata[name] = _scalar(data, name, source)
    if "recipe" in metadata:
        _check_recipe(str(metadata["recipe"]), source)
    if metadata["format_version"] != FORMAT_VERSION:
        raise InputError(
            f"format_version {metadata['format_version']} is not supported (expected {FORMAT_VERSION})",
            source=source,
        )
    if metadata["algorithm"] not in ALGORITHMS:
        raise InputError(
            f"algorithm '{metadata['algorithm']}' is not one of {', '.join(ALGORITHMS)}", source=source
        )
    if int(metadata["episodes"]) < 0:  # type: ignore[call-overload]
        raise InputError(f"episodes is negative ({metadata['episodes']})", source=source)
    return Policy(q=q, metadata=metadata, source=source)


def _check_recipe(text: str, source: str) -> None:
    import json

    try:
        recipe = json.loads(text)
    except ValueError as exc:
        raise InputError(f"metadata 'recipe' is not JSON ({exc})", source=source) from exc
    if not isinstance(recipe, dict) or not isinstance(recipe.get("phases"), list):
        raise InputError("metadata 'recipe' is not an object with a list of phases", source=source)


def recipe_of(policy: Policy) -> dict[str, object] | None:
    """The training recipe recorded in a policy file (None for files that do not record one)."""
    import json

    text = policy.metadata.get("recipe")
    return None if text is None else json.loads(str(text))


def load_policy(path: str | Path | None = None) -> Policy:
    """Read and validate a policy file (`allow_pickle=False`); None means the shipped `policy.npz`."""
    resolved = default_policy_path() if path is None else Path(path)
    source = str(resolved)
    if not resolved.is_file():
        raise InputError("policy file not found", source=source)
    from swarmplay_rt import bounded

    # Every member's declared size and array header are checked before it is decompressed: a
    # zip bomb or a header claiming 10^12 values is refused, not allocated (bounded.py).
    data = bounded.load_npz(
        resolved, max_bytes=MAX_POLICY_BYTES, max_member_bytes=MAX_POLICY_BYTES, what="policy file"
    )
    return validate_arrays(data, source=source)


# A policy table is 19683 x 9 values: 1.4 MB as float64; the archive and each member at most 8 MiB.
MAX_POLICY_BYTES = 8 * 1024 * 1024


def policy_arrays(
    q: np.ndarray, metadata: Mapping[str, object], *, dtype: type = np.float32
) -> dict[str, np.ndarray]:
    """The arrays of a policy file: `q` in `dtype` and one scalar array per metadata field."""
    arrays: dict[str, np.ndarray] = {"q": np.asarray(q, dtype=dtype)}
    for name in METADATA_FIELDS + tuple(n for n in OPTIONAL_FIELDS if n in metadata):
        value = metadata[name]
        if name in _STR_FIELDS:
            arrays[name] = np.array(str(value))
        elif name in _INT_FIELDS:
            arrays[name] = np.array(int(value), dtype=np.int64)  # type: ignore[call-overload]
        else:
            arrays[name] = np.array(float(value), dtype=np.float64)  # type: ignore[arg-type]
    return arrays


def save_policy(
    path: str | Path, q: np.ndarray, metadata: Mapping[str, object], *, dtype: type = np.float32
) -> Path:
    """Write a compressed policy file; the result is validated by reading it back."""
    arrays = policy_arrays(q, metadata, dtype=dtype)
    validate_arrays(arrays, source=str(path))
    target = Path(path)
    target.write_bytes(npz_bytes(arrays))
    return target


def npz_bytes(arrays: Mapping[str, np.ndarray]) -> bytes:
    """A compressed .npz archive (what `np.savez_compressed` writes) with fixed member timestamps,
    so the same arrays always give the same bytes."""
    import io

    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, array in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asanyarray(array), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            archive.writestr(info, member.getvalue(), compresslevel=9)
    return buffer.getvalue()


def default_policy_path() -> Path:
    """The shipped `policy.npz`: `$SWARMPLAY_POLICY` if set, else the repository root of the package.

    The package lives at `<repo>/swarmplay_rt/`, so an editable install finds `<repo>/policy.npz`;
    a copy inside the package directory (for a wheel) is used when present.
    """
    import os

    override = os.environ.get("SWARMPLAY_POLICY")
    if override:
        return Path(override)
    package_dir = Path(__file__).resolve().parent.parent
    for candidate in (package_dir.parent / POLICY_FILENAME, package_dir / POLICY_FILENAME):
        if candidate.is_file():
            return candidate
    return package_dir.parent / POLICY_FILENAME
