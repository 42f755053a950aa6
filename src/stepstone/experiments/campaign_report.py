"""A campaign's report, rebuilt from its trial files alone: tables, summary, plots.

:func:`write_report` reads ``DIR/trials/*.json`` (and, if present, ``DIR/config.json``
for the order of rows and the notes, ``DIR/runs.json`` for the summary's wall times) and
writes ``trials.jsonl`` (one record a line, cell by cell, seed by seed), ``table.md``
(Table I: successes / trials per cell with the 95 % Wilson interval; then per cell the
success over the courses the feasibility oracle calls crossable, the mean forward speed
of the successful trials, MPC fallbacks and the failures by kind and reason; notes with
McNemar's exact test of each pair of controllers over the same courses), ``table.csv``
(the per-cell figures), ``summary.json`` and ``plots.png``.  The same files give the
same report, byte for byte.
"""

from __future__ import annotations

import csv
import io
import json
import re
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from stepstone.errors import OutputError
from stepstone.experiments.campaign_stats import (
    PairedComparison,
    paired_comparison,
    wilson_interval,
)
from stepstone.sim.files import write_text_atomic

REPORT_FILES = ("trials.jsonl", "table.md", "table.csv", "summary.json", "plots.png")


def read_json(path: Path) -> Any:
    """A JSON file's content; an OutputError names an unreadable one."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise OutputError(f"{path} is unreadable ({exc}): delete it to recompute it") from exc


def load_records(out_dir: Path) -> list[dict[str, Any]]:
    """Every finished trial's record under ``out_dir/trials``; without that folder, the
    records of its ``trials.jsonl`` (a campaign's report passed on without its trial
    files can still be compared and re-reported)."""
    folder = Path(out_dir) / "trials"
    if folder.is_dir():
        return [read_json(p) for p in sorted(folder.glob("*.json")) if not p.name.startswith(".")]
    jsonl = Path(out_dir) / "trials.jsonl"
    if not jsonl.is_file():
        raise OutputError(f"{out_dir} holds no campaign (no trials/ folder, no trials.jsonl)")
    try:
        lines = jsonl.read_text().splitlines()
        records = [json.loads(line) for line in lines if line.strip()]
    except (OSError, ValueError) as exc:
        raise OutputError(f"{jsonl} is unreadable ({exc})") from exc
    for i, r in enumerate(records, start=1):
        if not isinstance(r, dict) or not {"terrain", "controller", "seed", "outcome"} <= set(r):
            raise OutputError(
                f"{jsonl} line {i} is not a trial record (terrain, controller, seed, outcome)"
            )
    return records


def _reason_pattern(reason: str) -> str:
    """A failure reason with its numbers elided, so like failures group together."""
    return re.sub(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", "#", reason)


@dataclass(frozen=True)
class CellStats:
    """The figures of one cell (terrain × controller); rates as fractions."""

    terrain: str
    controller: str
    trials: int
    successes: int
    wilson_low: float
    wilson_high: float
    crossable_trials: int
    crossable_successes: int
    crossable_wilson_low: float
    crossable_wilson_high: float
    mean_speed_success_mps: float | None
    mean_speed_all_mps: float | None
    mpc_fallbacks: int | None
    failures: dict[str, int]
    top_reasons: list[str]

    @property
    def rate(self) -> float:
        return self.successes / self.trials if self.trials else 0.0


def _mean(values: list[float]) -> float | None:
    return sum(values) / len(values) if values else None


def cell_stats(terrain: str, controller: str, records: list[dict[str, Any]]) -> CellStats:
    """The figures of the records of one cell."""
    ok = [r for r in records if r["outcome"] == "success"]
    cross = [r for r in records if r["crossable"]]
    cross_ok = sum(r["outcome"] == "success" for r in cross)
    fallbacks = [r["mpc_fallbacks"] for r in records if r.get("mpc_fallbacks") is not None]
    failed = [r for r in records if r["outcome"] != "success"]
    reasons = Counter(_reason_pattern(str(r["reason"])) for r in failed)
    return CellStats(
        terrain,
        controller,
        len(records),
        len(ok),
        *wilson_interval(len(ok), len(records)),
        len(cross),
        cross_ok,
        *wilson_interval(cross_ok, len(cross)),
        _mean([r["mean_speed_mps"] for r in ok]),
        _mean([r["mean_speed_mps"] for r in records]),
        sum(fallbacks) if fallbacks else None,
        dict(sorted(Counter(r["outcome"] for r in failed).items())),
        [f"{n}× {text}" for text, n in sorted(reasons.items(), key=lambda x: (-x[1], x[0]))[:3]],
    )


def _order(records: list[dict[str, Any]], config: dict[str, Any] | None) -> tuple[list[str], ...]:
    settings = (config or {}).get("settings", {})
    out = []
    for field, key in (("terrains", "terrain"), ("controllers", "controller")):
        first = list(settings.get(field, []))
        seen = sorted({r[key] for r in records} - set(first))
        out.append([n for n in first if any(r[key] == n for r in records)] + seen)
    return out[0], out[1]


@dataclass(frozen=True)
class CampaignReport:
    """The report's content (:func:`build_report`)."""

    terrains: list[str]
    controllers: list[str]
    records: list[dict[str, Any]]
    cells: list[CellStats]
    comparisons: list[PairedComparison]
    config: dict[str, Any] | None

    def cell(self, terrain: str, controller: str) -> CellStats | None:
        return next(
            (c for c in self.cells if c.terrain == terrain and c.controller == controller), None
        )


def build_report(records: list[dict[str, Any]], config: dict[str, Any] | None) -> CampaignReport:
    """Cells and paired comparisons of ``records`` (``config``: the campaign's
    ``config.json``, for the order of rows and columns)."""
    terrains, controllers = _order(records, config)
    key = {t: i for i, t in enumerate(terrains)}, {c: i for i, c in enumerate(controllers)}
    records = sorted(
        records, key=lambda r: (key[0][r["terrain"]], key[1][r["controller"]], r["seed"])
    )
    cells, comparisons = [], []
    for t in terrains:
        by_ctrl = {
            c: [r for r in records if r["terrain"] == t and r["controller"] == c]
            for c in controllers
        }
        cells += [cell_stats(t, c, rs) for c, rs in by_ctrl.items() if rs]
        won = {c: {r["seed"]: r["outcome"] == "success" for r in rs} for c, rs in by_ctrl.items()}
        for i, a in enumerate(controllers):
            for b in controllers[i + 1 :]:
                if won[a] and won[b]:
                    comparisons.append(paired_comparison(t, a, b, won[a], won[b]))
    return CampaignReport(terrains, controllers, records, cells, comparisons, config)


def _pct(low: float, high: float) -> str:
    return f"{100 * low:.0f}–{100 * high:.0f} %"


def _speed(v: float | None) -> str:
    return "–" if v is None else f"{v:.3f}"


def table_markdown(report: CampaignReport) -> str:
    """``table.md`` (module docstring)."""
    lines = ["# Campaign results", "", "Successes / trials (95 % Wilson interval):", ""]
    if not report.records:
        return "\n".join([*lines, "No finished trials yet.", ""])
    lines += ["| controller | " + " | ".join(report.terrains) + " |"]
    lines += ["|---|" + "---|" * len(report.terrains)]
    for c in report.controllers:
        row = []
        for t in report.terrains:
            s = report.cell(t, c)
            row.append(
                "–"
                if s is None
                else f"{s.successes}/{s.trials} ({_pct(s.wilson_low, s.wilson_high)})"
            )
        lines.append(f"| {c} | " + " | ".join(row) + " |")
    lines += ["", "Per cell:", ""]
    lines += [
        "| terrain | controller | success | 95 % CI | crossable: success | 95 % CI "
        "| mean speed, m/s | MPC fallbacks | failures |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for s in report.cells:
        fails = ", ".join(f"{k} {n}" for k, n in s.failures.items()) or "none"
        reasons = "; ".join(s.top_reasons)
        lines.append(
            f"| {s.terrain} | {s.controller} | {s.successes}/{s.trials} "
            f"| {_pct(s.wilson_low, s.wilson_high)} | {s.crossable_successes}/{s.crossable_trials} "
            f"| {_pct(s.crossable_wilson_low, s.crossable_wilson_high)} "
            f"| {_speed(s.mean_speed_success_mps)} "
            f"| {'–' if s.mpc_fallbacks is None else s.mpc_fallbacks} "
            f"| {fails}{': ' + reasons if reasons else ''} |"
        )
    lines += ["", "Notes:", ""]
    lines += [f"- {line}" for line in _notes(report)]
    return "\n".join(lines) + "\n"


def _notes(report: CampaignReport) -> list[str]:
    notes = []
    settings = (report.config or {}).get("settings")
    if settings:
        planned = settings["trials"] * len(settings["terrains"]) * len(settings["controllers"])
        done = len(report.records)
        notes.append(
            f"{done} of {planned} trials done"
            + ("" if done >= planned else " (incomplete: run the same command again to resume)")
            + f"; course seeds {settings['seed']}–{settings['seed'] + settings['trials'] - 1}, "
            f"the same for every controller; oracle {settings['oracle']}; gaps "
            f"{settings['gap_min_m']}–{settings['gap_max_m']} m; {settings['n_stones']} stones; "
            f"time limit {settings['duration_s']} s"
        )
    notes.append(
        "crossable: the course-feasibility oracle finds footholds (with the controller's "
        "edge margin) no farther apart than its largest swing; mean speed: forward distance "
        "/ time of the successful trials"
    )
    notes += [f"paired: {c.sentence()}" for c in report.comparisons]
    walls = [r["wall_s"] for r in report.records]
    notes.append(
        f"wall time per trial: mean {sum(walls) / len(walls):.1f} s, max {max(walls):.1f} s "
        f"(total {sum(walls) / 3600:.2f} h of worker time)"
    )
    return notes


CSV_FIELDS = [
    "terrain", "controller", "trials", "successes", "success_rate", "wilson_low",
    "wilson_high", "crossable_trials", "crossable_successes", "crossable_wilson_low",
    "crossable_wilson_high", "mean_speed_success_mps", "mean_speed_all_mps", "mpc_fallbacks",
    "failures", "top_reasons",
]  # fmt: skip


def table_csv(report: CampaignReport) -> str:
    """``table.csv``: one row per cell (rates as fractions)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, CSV_FIELDS, lineterminator="\n")
    w.writeheader()
    for s in report.cells:
        row = asdict(s)
        row["success_rate"] = f"{s.rate:.6g}"
        row["failures"] = "; ".join(f"{k}: {n}" for k, n in s.failures.items())
        row["top_reasons"] = " | ".join(s.top_reasons)
        for k in ("wilson_low", "wilson_high", "crossable_wilson_low", "crossable_wilson_high"):
            row[k] = f"{row[k]:.6g}"
        w.writerow({k: "" if row[k] is None else row[k] for k in CSV_FIELDS})
    return buf.getvalue()


def write_report(out_dir: str | Path) -> list[Path]:
    """Rebuild the report of the campaign in ``out_dir`` from its files; the paths written."""
    from stepstone.experiments.campaign_plots import plot_campaign

    out = Path(out_dir)
    records = load_records(out)
    config_path = out / "config.json"
    config = read_json(config_path) if config_path.exists() else None
    report = build_report(records, config)
    runs = read_json(out / "runs.json") if (out / "runs.json").exists() else []
    lines = "".join(json.dumps(r, sort_keys=True) + "\n" for r in report.records)
    summary = {
        "trials_done": len(records),
        "cells": [{**asdict(c), "success_rate": c.rate} for c in report.cells],
        "comparisons": [asdict(c) for c in report.comparisons],
        "trial_wall_s_total": sum(r["wall_s"] for r in records),
        "settings": (config or {}).get("settings"),
        "runs": runs,
        "campaign_wall_s": sum(r.get("wall_time_s", 0.0) for r in runs),
    }
    files = [
        write_text_atomic(out / "trials.jsonl", lines),
        write_text_atomic(out / "table.md", table_markdown(report)),
        write_text_atomic(out / "table.csv", table_csv(report)),
        write_text_atomic(out / "summary.json", json.dumps(summary, indent=1, sort_keys=True)),
    ]
    if records:
        files.append(plot_campaign(out / "plots.png", report))
    return files
