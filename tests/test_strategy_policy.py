"""The shipped policy.npz: format, loading checks, and its guarantees (checked exactly, no sampling)."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import pytest

from swarmplay_rt.cli import main
from swarmplay_rt.errors import InputError
from swarmplay_rt.game import board as b
from swarmplay_rt.strategy import default_policy_path, load_policy, make_strategy
from swarmplay_rt.strategy.evaluate import exhaustive_adversary, outcome_probabilities, uniform_random
from swarmplay_rt.strategy.policy import METADATA_FIELDS, npz_bytes, policy_arrays, save_policy

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "policy.npz"


@pytest.fixture(scope="module")
def shipped():
    return load_policy(SHIPPED)


def test_shipped_file_follows_the_contract() -> None:
    with np.load(SHIPPED, allow_pickle=False) as data:
        assert data["q"].shape == (19683, 9)
        assert np.issubdtype(data["q"].dtype, np.floating)
        for name in METADATA_FIELDS:
            assert name in data.files
            assert data[name].dtype != object
        assert str(data["algorithm"]) == "ql"
    assert SHIPPED.stat().st_size < 200_000
    assert default_policy_path() == SHIPPED


@pytest.mark.parametrize("first_mover", ["drones", "human"])
def test_shipped_policy_never_loses(shipped, first_mover: str) -> None:
    rl = make_strategy("rl", seed=0, policy=shipped)
    result = exhaustive_adversary(rl.choose, first_mover)  # type: ignore[arg-type]
    assert not result.human_can_force_win
    assert result.losing_lines == 0
    assert result.total_lines > 50


def test_shipped_policy_against_a_random_human(shipped) -> None:
    rl = make_strategy("rl", seed=0, policy=shipped)
    first = outcome_probabilities(rl.distribution, uniform_random, "drones")  # type: ignore[attr-defined]
    second = outcome_probabilities(rl.distribution, uniform_random, "human")  # type: ignore[attr-defined]
    assert first.human == 0.0 and second.human == 0.0
    assert first.drones >= 0.99
    assert second.drones >= 0.90


def test_greedy_is_largest_legal_value_ties_to_lowest_cell(shipped) -> None:
    rl = make_strategy("rl", seed=0, policy=shipped)
    for code in range(0, b.N_CODES, 13):
        legal = b.legal_cells(code)
        if not legal:
            continue
        values = [shipped.q[code, c - 1] for c in legal]
        best = max(values)
        assert rl.choose(code, 1) == legal[values.index(best)]
        assert rl.choose(code, 1) in legal
        assert rl.choose(code, -1) in legal


def _write(path: Path, arrays: dict) -> Path:
    path.write_bytes(npz_bytes(arrays))
    return path


def _good_arrays(shipped) -> dict:
    return policy_arrays(shipped.q, shipped.metadata)


def test_saving_is_byte_identical_and_round_trips(tmp_path: Path, shipped) -> None:
    a = save_policy(tmp_path / "a.npz", shipped.q, shipped.metadata)
    c = save_policy(tmp_path / "c.npz", shipped.q, shipped.metadata)
    assert a.read_bytes() == c.read_bytes()
    again = load_policy(a)
    assert np.array_equal(again.greedy, shipped.greedy)
    assert dict(again.metadata) == dict(shipped.metadata)


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        (lambda d: d.pop("q"), "no 'q'"),
        (lambda d: d.update(q=np.zeros((100, 9))), "shape"),
        (lambda d: d.update(q=np.zeros((19683, 9), dtype=np.int64)), "float"),
        (lambda d: d.update(q=np.full((19683, 9), np.nan)), "non-finite"),
        (lambda d: d.pop("gamma"), "missing metadata"),
        (lambda d: d.update(format_version=np.array(7)), "format_version"),
        (lambda d: d.update(algorithm=np.array("dqn")), "algorithm"),
        (lambda d: d.update(alpha=np.array("fast")), "alpha"),
        (lambda d: d.update(seed=np.array([1, 2])), "scalar"),
    ],
)
def test_bad_policy_files_are_refused_with_a_reason(tmp_path: Path, shipped, change, reason: str) -> None:
    arrays = _good_arrays(shipped)
    change(arrays)
    path = _write(tmp_path / "bad.npz", arrays)
    with pytest.raises(InputError, match=reason):
        load_policy(path)


def test_pickled_and_garbage_files_are_refused(tmp_path: Path, shipped, capsys) -> None:
    arrays = _good_arrays(shipped)
    buffer = io.BytesIO()
    np.save(buffer, np.array([{"evil": 1}], dtype=object), allow_pickle=True)
    raw = io.BytesIO()
    with zipfile.ZipFile(raw, "w") as archive:
        for name, array in arrays.items():
            if name == "opponent":
                continue
            member = io.BytesIO()
            np.save(member, array)
            archive.writestr(f"{name}.npy", member.getvalue())
        archive.writestr("opponent.npy", buffer.getvalue())
    pickled = tmp_path / "pickled.npz"
    pickled.write_bytes(raw.getvalue())
    with pytest.raises(InputError, match="allow_pickle"):
        load_policy(pickled)
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file at all")
    with pytest.raises(InputError, match="readable"):
        load_policy(garbage)
    with pytest.raises(InputError, match="not found"):
        load_policy(tmp_path / "missing.npz")
    assert main(["eval", str(garbage)]) == 2
    err = capsys.readouterr().err
    assert "garbage.npz" in err and len(err.strip().splitlines()) == 1


def test_eval_command_reports_the_guarantees(capsys) -> None:
    import json

    assert main(["eval", str(SHIPPED), "--json"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["never_loses"] is True
    for fm in ("drones", "human"):
        assert report["adversary"][fm]["human_can_force_win"] is False
        assert report["vs_random"][fm]["human"] == 0.0
        assert report["vs_ib"][fm]["human"] == 0.0
    assert report["vs_random"]["drones"]["drones"] >= 0.99
    assert report["vs_random"]["human"]["drones"] >= 0.90


@pytest.mark.slow
def test_the_recipe_regenerates_the_shipped_file_bit_for_bit(tmp_path: Path) -> None:
    from swarmplay_rt.strategy import curriculum
    from swarmplay_rt.strategy.recipe import SHIPPED_ALGORITHM, SHIPPED_CURRICULUM, SHIPPED_SEED

    out = tmp_path / "policy.npz"
    args = ["train", "--algo", SHIPPED_ALGORITHM, "--curriculum", SHIPPED_CURRICULUM]
    code = main([*args, "--seed", str(SHIPPED_SEED), "--out", str(out), "--json"])
    assert code == 0
    assert out.read_bytes() == SHIPPED.read_bytes()
    assert curriculum.parse_curriculum(SHIPPED_CURRICULUM)[0].episodes == 100_000
