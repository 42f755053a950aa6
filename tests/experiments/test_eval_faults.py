"""``stepstone eval --fault`` and ``--fault-matrix`` (issue 14): faults reach every trial's
world, seeded by the course; bad faults are refused before anything runs; the fault table
is rebuilt from the cases' trial files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from stepstone.cli import app
from stepstone.errors import ConfigError
from stepstone.experiments.campaign_spec import CampaignSettings
from stepstone.experiments.fault_table import (
    NOMINAL,
    case_folder,
    matrix_cases,
    write_fault_table,
)
from stepstone.sim.faults import FAULT_MATRIX, matrix_case

runner = CliRunner()
TINY = ["-t", "aligned", "-c", "jacobian-library", "--trials", "1", "--seed", "3",
        "--duration", "0.6", "--stones", "2", "--workers", "1"]  # fmt: skip


def eval_cli(*args: str) -> tuple[int, str]:
    result = runner.invoke(app, ["eval", *args])
    return result.exit_code, result.output


def test_settings_check_their_faults() -> None:
    with pytest.raises(ConfigError, match="imu_noise"):  # the message lists valid names
        CampaignSettings(faults=("no_such_fault=1",))
    with pytest.raises(ConfigError):
        CampaignSettings(faults=("friction=7",))  # out of range
    s = CampaignSettings(faults=("push=5", "mass=0.1"))
    a, b = s.fault_config(10), s.fault_config(11)
    assert a is not None and b is not None
    assert a.seed == 10 and b.seed == 11 and a.trunk_mass_error == pytest.approx(0.1)
    assert CampaignSettings().fault_config(0) is None


def test_a_depth_fault_without_a_camera_is_refused_before_anything_runs(tmp_path: Path) -> None:
    out = tmp_path / "c"
    code, text = eval_cli(*TINY, "--oracle", "map", "--fault", "depth_dropout=0.2",
                          "--out", str(out))  # fmt: skip
    assert code == 2, text
    assert "camera" in text and not out.exists()


def test_a_fault_reaches_the_trials_world(tmp_path: Path) -> None:
    nominal, heavy = tmp_path / "nominal", tmp_path / "heavy"
    code, text = eval_cli(*TINY, "--out", str(nominal))
    assert code == 0, text
    code, text = eval_cli(*TINY, "--fault", "mass=0.2", "--out", str(heavy))
    assert code == 0, text
    config = json.loads((heavy / "config.json").read_text())
    assert config["settings"]["faults"] == ["mass=0.2"]
    key = "aligned.jacobian-library.3.json"
    a = json.loads((nominal / "trials" / key).read_text())
    b = json.loads((heavy / "trials" / key).read_text())
    assert a["largest_gap_m"] == b["largest_gap_m"]  # the same course
    assert a["distance_m"] != b["distance_m"]  # a 20 % heavier trunk moves differently
    # The same command again resumes (nothing to run); other faults are refused.
    code, text = eval_cli(*TINY, "--fault", "mass=0.2", "--out", str(heavy))
    assert code == 0 and "0 trials run, 1 resumed" in text, text
    code, text = eval_cli(*TINY, "--fault", "mass=0.1", "--out", str(heavy))
    assert code == 2, text


def test_a_campaign_trial_is_the_run_of_the_same_course(tmp_path: Path) -> None:
    """The course seeds the robot's sensor noise and camera in both: an eval trial and
    `stepstone run` of its course give the same trial, and another course other noise."""
    out = tmp_path / "camp"
    i = TINY.index("--stones")
    code, text = eval_cli(*TINY[:i], *TINY[i + 2 :], "--out", str(out))  # 8 stones, as run
    assert code == 0, text
    record = json.loads((out / "trials" / "aligned.jacobian-library.3.json").read_text())
    args = ["run", "--controller", "jacobian-library", "--terrain", "aligned", "--seed", "3",
            "--duration", "0.6", "--no-video", "--out", str(tmp_path / "r")]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["outcome"]["distance_m"] == record["distance_m"]
    assert summary["outcome"]["n_footsteps"] == record["footsteps"]


def test_a_campaign_can_be_extended_with_more_trials(tmp_path: Path) -> None:
    """Trial i is course S + i whatever the count: --trials 2 over a 1-trial campaign runs
    only the new trial, and config.json (what --resume reads) then says 2."""
    out = tmp_path / "grow"
    code, text = eval_cli(*TINY, "--out", str(out))
    assert code == 0 and "1 trials run, 0 resumed" in text, text
    two = [*TINY[: TINY.index("--trials") + 1], "2", *TINY[TINY.index("--trials") + 2 :]]
    code, text = eval_cli(*two, "--out", str(out))
    assert code == 0 and "1 trials run, 1 resumed" in text, text
    assert json.loads((out / "config.json").read_text())["settings"]["trials"] == 2
    assert len(list((out / "trials").glob("*.json"))) == 2


def _fake_trial(folder: Path, seed: int, outcome: str, reason: str) -> None:
    (folder / "trials").mkdir(parents=True, exist_ok=True)
    record = {
        "terrain": "random", "controller": "gvmpc", "seed": seed, "index": seed,
        "outcome": outcome, "reason": reason, "duration_s": 5.0, "distance_m": 1.0,
        "mean_speed_mps": 0.2, "stones_stepped": 4, "footsteps": 12, "crossable": True,
        "required_swing_m": 0.2, "margin_m": 0.05, "max_swing_m": 0.2, "largest_gap_m": 0.1,
        "mpc_fallbacks": 0, "wall_s": 1.0,
    }  # fmt: skip
    (folder / "trials" / f"random.gvmpc.{seed}.json").write_text(json.dumps(record))


def test_the_fault_table_counts_each_case(tmp_path: Path) -> None:
    cases = matrix_cases("moderate")
    assert cases[0] == NOMINAL and all(c.severity == "moderate" for c in cases[1:])
    assert len(matrix_cases("all")) == len(FAULT_MATRIX) + 1
    with pytest.raises(ConfigError):
        matrix_cases("mild")
    push = matrix_case("push=5")
    for seed in range(4):
        _fake_trial(case_folder(tmp_path, NOMINAL), seed, "success", "reached the goal")
        failed = seed < 3
        _fake_trial(
            case_folder(tmp_path, push),
            seed,
            "fall" if failed else "success",
            f"trunk tilt {0.5 + seed:.1f} rad" if failed else "reached the goal",
        )
    assert case_folder(tmp_path, push).name == "push_5"
    files = write_fault_table(tmp_path, cases)
    table = files[0].read_text()
    assert "| nominal | none | random | gvmpc | 4/4 |" in table
    assert "| `push=5` | moderate | random | gvmpc | 1/4 |" in table
    assert "3× trunk tilt # rad" in table  # like reasons grouped, numbers elided
    # Paired with nominal course by course: seeds 0-2 lost; exact McNemar 2 * (1/2)^3.
    assert "| 3 lost, 0 gained of 4 (p = 0.25) |" in table
    csv_lines = files[1].read_text().splitlines()
    assert len(csv_lines) == 3  # header, nominal, push (the other cases have no trials)
    assert csv_lines[2].split(",")[9:12] == ["3", "0", "0.25"]
    # A course the nominal campaign did not run is not paired.
    _fake_trial(case_folder(tmp_path, push), 9, "success", "reached the goal")
    assert (
        "| 3 lost, 0 gained of 4 (p = 0.25) |" in write_fault_table(tmp_path, cases)[0].read_text()
    )
    with pytest.raises(ConfigError):
        write_fault_table(tmp_path / "empty", cases)
    # `--report` on the matrix's folder rebuilds the table from the case folders alone
    # (a matrix stopped part-way, or one run case by case).
    (tmp_path / "fault_table.md").unlink()
    code, out = eval_cli("--report", str(tmp_path))
    assert code == 0, out
    assert "| `push=5` | moderate | random | gvmpc | 2/5 |" in out
    assert (tmp_path / "fault_table.md").exists()


def test_the_fault_matrix_dry_run_lists_every_case(tmp_path: Path) -> None:
    code, text = eval_cli("--fault-matrix", "--severity", "moderate", "--trials", "2",
                          "--dry-run", "--out", str(tmp_path / "m"))  # fmt: skip
    assert code == 0, text
    n = len(matrix_cases("moderate"))
    assert f"fault matrix: {n} campaigns" in text
    assert "nominal:" in text and "push=5:" in text
    assert not (tmp_path / "m").exists()
