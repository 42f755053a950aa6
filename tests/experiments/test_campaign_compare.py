"""``stepstone eval --compare A B``: two campaigns' common cells, paired by course seed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from stepstone.cli import app
from stepstone.errors import OutputError
from stepstone.experiments.campaign_compare import compare_campaigns


def _campaign(folder: Path, crossed: dict[tuple[str, str], list[bool]], **settings: object) -> Path:
    """A campaign folder with one trial file per (cell, seed 100 + i) and its settings."""
    (folder / "trials").mkdir(parents=True)
    for (terrain, controller), outcomes in crossed.items():
        for i, ok in enumerate(outcomes):
            record = {
                "terrain": terrain,
                "controller": controller,
                "seed": 100 + i,
                "outcome": "success" if ok else "fall",
            }
            path = folder / "trials" / f"{terrain}_{controller}_{100 + i}.json"
            path.write_text(json.dumps(record))
    (folder / "config.json").write_text(json.dumps({"settings": {"trials": 5, **settings}}))
    return folder


def test_compare_pairs_by_seed_and_names_the_differing_settings(tmp_path: Path) -> None:
    cell = ("random", "gvmpc")
    a = _campaign(tmp_path / "a", {cell: [True, True, True, True, False]}, overrides=[])
    b = _campaign(
        tmp_path / "b",
        {cell: [True, False, False, False, True], ("aligned", "gvmpc"): [True]},
        overrides=["keep_step_lengths=true"],
    )
    lines = compare_campaigns(a, b)
    assert lines[1] == "  setting overrides: A [], B ['keep_step_lengths=true']"
    (row,) = [line for line in lines if line.startswith("random × gvmpc")]
    # seeds 101-103 crossed by A only, 104 by B only: McNemar exact p = 2 * 4/16 = 0.625
    assert "A 4/5" in row and "B 2/5" in row
    assert "3 crossed by A only, 1 by B only (McNemar exact p = 0.625)" in row
    assert not any(line.startswith("aligned") for line in lines)  # only A's cells count


def test_compare_refuses_campaigns_without_a_common_cell(tmp_path: Path) -> None:
    a = _campaign(tmp_path / "a", {("random", "gvmpc"): [True]})
    b = _campaign(tmp_path / "b", {("aligned", "gvmpc"): [True]})
    with pytest.raises(OutputError, match="share no"):
        compare_campaigns(a, b)
    result = CliRunner().invoke(app, ["eval", "--compare", str(a), str(b)])
    assert result.exit_code == 2
    assert "share no" in result.output
    missing = CliRunner().invoke(app, ["eval", "--compare", str(a), str(tmp_path / "none")])
    assert missing.exit_code == 2 and "holds no campaign" in missing.output


def test_compare_from_the_command_line(tmp_path: Path) -> None:
    a = _campaign(tmp_path / "a", {("staggered", "gvmpc"): [True, False]})
    b = _campaign(tmp_path / "b", {("staggered", "gvmpc"): [True, True]})
    result = CliRunner().invoke(app, ["eval", "--compare", str(a), str(b)])
    assert result.exit_code == 0, result.output
    assert "0 crossed by A only, 1 by B only (McNemar exact p = 1)" in result.output


def test_a_report_kept_without_its_trial_files_still_compares(tmp_path: Path) -> None:
    """A campaign passed on as its report (trials.jsonl, no trials/ folder) pairs with
    another exactly as the full folder did, and a bad line is named."""
    cell = ("random", "gvmpc")
    full = _campaign(tmp_path / "full", {cell: [True, True, False, True]})
    b = _campaign(tmp_path / "b", {cell: [False, True, True, True]})
    kept = tmp_path / "kept"
    kept.mkdir()
    records = [json.loads(p.read_text()) for p in sorted((full / "trials").glob("*.json"))]
    (kept / "trials.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    (kept / "config.json").write_text((full / "config.json").read_text())
    assert compare_campaigns(kept, b)[1:] == compare_campaigns(full, b)[1:]
    (kept / "trials.jsonl").write_text('{"terrain": "random"}\n')
    with pytest.raises(OutputError, match="line 1 is not a trial record"):
        compare_campaigns(kept, b)
    (kept / "trials.jsonl").write_text("{not json\n")
    with pytest.raises(OutputError, match="unreadable"):
        compare_campaigns(kept, b)
