"""The campaign records shipped in ``results/`` agree with the tables made from them.

The README quotes ``results/*/table.md``; each is rebuilt here from its folder's trial
records and settings, so a table edited by hand, or records lost or added after it was
written, fail the suite."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from stepstone.experiments.campaign_report import build_report, load_records, table_markdown

RESULTS = Path(__file__).resolve().parents[2] / "results"


def _campaign_folders() -> list[Path]:
    return sorted(p.parent for p in RESULTS.rglob("table.md") if (p.parent / "trials").is_dir())


def test_every_listed_folder_is_shipped_and_every_shipped_folder_listed() -> None:
    listed = set(re.findall(r"^\| `([\w./-]+)` \|", (RESULTS / "README.md").read_text(), re.M))
    shipped = {p.relative_to(RESULTS).parts[0] for p in _campaign_folders()}
    assert listed, "results/README.md lists no folder"
    assert listed == shipped


@pytest.mark.parametrize("folder", _campaign_folders(), ids=lambda p: str(p.relative_to(RESULTS)))
def test_a_shipped_table_is_the_one_its_records_make(folder: Path) -> None:
    config = json.loads((folder / "config.json").read_text())
    records = load_records(folder)
    assert records, folder
    assert table_markdown(build_report(records, config)) == (folder / "table.md").read_text()
