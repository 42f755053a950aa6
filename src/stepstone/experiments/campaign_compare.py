"""Two campaigns side by side: the same cells on the same course seeds, another setting.

``stepstone eval --compare A B`` answers "did this change help?" the way a campaign's own
notes compare controllers: for every (terrain, controller) cell that both campaign
folders ran, each side's successes with their 95 % Wilson interval, and the exact McNemar
test over the course seeds both ran (a course crossed by one side only is the evidence;
courses both crossed or both failed say nothing about the difference). Read from the
trial files alone, so it works on a campaign still running (over the trials done so far).
The settings that differ between the two ``config.json`` files are listed first.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from stepstone.errors import OutputError
from stepstone.experiments.campaign_report import load_records, read_json
from stepstone.experiments.campaign_stats import paired_comparison, wilson_interval


def _settings(folder: Path) -> dict[str, Any]:
    path = folder / "config.json"
    if not path.is_file():
        return {}
    config = read_json(path)
    return dict(config.get("settings", {})) if isinstance(config, dict) else {}


def crossed_by_cell(records: list[dict[str, Any]]) -> dict[tuple[str, str], dict[int, bool]]:
    """(terrain, controller) -> course seed -> crossed, from trial records."""
    cells: dict[tuple[str, str], dict[int, bool]] = {}
    for r in records:
        cells.setdefault((r["terrain"], r["controller"]), {})[int(r["seed"])] = (
            r["outcome"] == "success"
        )
    return cells


def _side(name: str, crossed: dict[int, bool]) -> str:
    n, k = len(crossed), sum(crossed.values())
    lo, hi = wilson_interval(k, n)
    return f"{name} {k}/{n} ({100 * lo:.0f}–{100 * hi:.0f} %)"


def compare_campaigns(dir_a: str | Path, dir_b: str | Path) -> list[str]:
    """The comparison's lines (module docstring); an OutputError if a folder holds no
    campaign or the two share no cell."""
    a, b = Path(dir_a), Path(dir_b)
    cells_a, cells_b = crossed_by_cell(load_records(a)), crossed_by_cell(load_records(b))
    common = [cell for cell in cells_a if cell in cells_b]
    if not common:
        raise OutputError(
            f"{a} and {b} share no (terrain, controller) cell: nothing to compare "
            f"({sorted(cells_a)} against {sorted(cells_b)})"
        )
    sa, sb = _settings(a), _settings(b)
    differ = sorted(k for k in set(sa) | set(sb) if sa.get(k) != sb.get(k))
    lines = [f"A = {a}, B = {b}"]
    for key in differ:
        lines.append(f"  setting {key}: A {sa.get(key)!r}, B {sb.get(key)!r}")
    for terrain, controller in common:
        ca, cb = cells_a[(terrain, controller)], cells_b[(terrain, controller)]
        pair = paired_comparison(terrain, "A", "B", ca, cb)
        lines.append(
            f"{terrain} × {controller}: {_side('A', ca)}, {_side('B', cb)}; over "
            f"{pair.pairs} common courses {pair.a_only} crossed by A only, {pair.b_only} by "
            f"B only (McNemar exact p = {pair.p_value:.3g})"
        )
    return lines
