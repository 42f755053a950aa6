"""The fault matrix of ``stepstone eval --fault-matrix``: one campaign per fault, one table.

The matrix (:data:`stepstone.sim.faults.FAULT_MATRIX`: each fault alone at a moderate and
a severe level) runs as one ordinary campaign per fault case, in ``DIR/<case>/`` (each
resumable and reportable on its own, ``stepstone eval --report DIR/<case>``), beside a
``DIR/nominal/`` campaign without faults on the same courses.  :func:`write_fault_table`
reads them back and writes ``DIR/fault_table.md`` and ``DIR/fault_table.csv``: per fault
case, terrain and controller the successes with their 95 % Wilson interval, the most
common failure reasons, and the comparison with the nominal campaign course by course.
Trial i of every case runs course seed S + i, and the faults are seeded by the course
seed, so the cases are paired with the nominal campaign: "lost" counts the courses
crossed without the fault and not with it, "gained" the reverse, and the exact McNemar
p-value says whether the difference is more than chance.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from stepstone.errors import ConfigError
from stepstone.experiments.campaign_compare import crossed_by_cell
from stepstone.experiments.campaign_report import CellStats, cell_stats, load_records
from stepstone.experiments.campaign_stats import PairedComparison, paired_comparison
from stepstone.sim.faults import FAULT_MATRIX, FaultCase
from stepstone.sim.files import write_text_atomic

SEVERITIES = ("moderate", "severe", "all")
NOMINAL = FaultCase("", "none", "no fault: the package's own sensor model only")


def matrix_cases(severity: str = "all") -> tuple[FaultCase, ...]:
    """The nominal case, then the matrix's cases of ``severity`` (or all of them)."""
    if severity not in SEVERITIES:
        raise ConfigError(f"--severity {severity!r}: choose one of {', '.join(SEVERITIES)}")
    cases = [c for c in FAULT_MATRIX if severity in ("all", c.severity)]
    return (NOMINAL, *cases)


def case_folder(out: str | Path, case: FaultCase) -> Path:
    """``DIR/nominal`` or ``DIR/<name>_<value>`` (``push=5`` → ``push_5``)."""
    return Path(out) / ("nominal" if not case.spec else case.spec.replace("=", "_"))


@dataclass(frozen=True)
class FaultRow:
    """One row of the fault table: a case's cell (terrain × controller), and that cell
    against the nominal campaign's over their common courses (None for the nominal row
    or without nominal trials)."""

    case: FaultCase
    cell: CellStats
    vs_nominal: PairedComparison | None = None


def fault_rows(out: str | Path, cases: tuple[FaultCase, ...]) -> list[FaultRow]:
    """The rows of every case with finished trials, case by case, cell by cell."""
    nominal_folder = case_folder(out, NOMINAL)
    has_nominal = (nominal_folder / "trials").is_dir()
    nominal = crossed_by_cell(load_records(nominal_folder)) if has_nominal else {}
    rows = []
    for case in cases:
        folder = case_folder(out, case)
        if not (folder / "trials").is_dir():
            continue
        records = load_records(folder)
        crossed = crossed_by_cell(records)
        for terrain, controller in sorted(crossed):
            mine = [r for r in records if (r["terrain"], r["controller"]) == (terrain, controller)]
            base = nominal.get((terrain, controller))
            paired = (
                paired_comparison(terrain, "nominal", case.spec, base, crossed[terrain, controller])
                if case.spec and base
                else None
            )
            rows.append(FaultRow(case, cell_stats(terrain, controller, mine), paired))
    return rows


def _against_nominal(row: FaultRow) -> str:
    c = row.vs_nominal
    if c is None:
        return "—"
    return f"{c.a_only} lost, {c.b_only} gained of {c.pairs} (p = {c.p_value:.2g})"


def _label(case: FaultCase) -> str:
    return "nominal" if not case.spec else f"`{case.spec}`"


def table_markdown(rows: list[FaultRow]) -> str:
    """The fault table as Markdown (rows: case × terrain × controller)."""
    lines = [
        "| fault | severity | terrain | controller | success | 95 % interval | "
        "against nominal (same courses) | failures (most common reasons) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        c = row.cell
        reasons = "; ".join(c.top_reasons) or "—"
        lines.append(
            f"| {_label(row.case)} | {row.case.severity} | {c.terrain} | {c.controller} | "
            f"{c.successes}/{c.trials} | {100 * c.wilson_low:.0f}–{100 * c.wilson_high:.0f} % "
            f"| {_against_nominal(row)} | {reasons} |"
        )
    descriptions = [f"- {_label(case)}: {case.description}" for case in {r.case: 0 for r in rows}]
    notes = [
        "",
        "Against nominal: courses crossed without the fault but not with it (lost) and the "
        "reverse (gained), over the courses both ran; p: exact McNemar.",
    ]
    return "\n".join([*lines, "", "Faults:", *descriptions, *notes]) + "\n"


def table_csv(rows: list[FaultRow]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["fault", "severity", "terrain", "controller", "trials", "successes",
                "wilson_low", "wilson_high", "mpc_fallbacks", "lost_vs_nominal",
                "gained_vs_nominal", "mcnemar_p", "top_reasons"])  # fmt: skip
    for row in rows:
        c, v = row.cell, row.vs_nominal
        w.writerow([row.case.spec or "nominal", row.case.severity, c.terrain, c.controller,
                    c.trials, c.successes, f"{c.wilson_low:.4f}", f"{c.wilson_high:.4f}",
                    "" if c.mpc_fallbacks is None else c.mpc_fallbacks,
                    "" if v is None else v.a_only, "" if v is None else v.b_only,
                    "" if v is None else f"{v.p_value:.4g}",
                    " | ".join(c.top_reasons)])  # fmt: skip
    return buf.getvalue()


def is_fault_matrix(out: str | Path) -> bool:
    """Whether ``out`` is a fault matrix's folder (case folders with trials, and no
    campaign of its own): ``stepstone eval --report`` then rebuilds its fault table."""
    out = Path(out)
    if (out / "config.json").exists():
        return False
    return any((case_folder(out, c) / "trials").is_dir() for c in matrix_cases("all"))


def write_fault_table(out: str | Path, cases: tuple[FaultCase, ...]) -> list[Path]:
    """``DIR/fault_table.md`` and ``DIR/fault_table.csv`` from the cases' trial files."""
    rows = fault_rows(out, cases)
    if not rows:
        raise ConfigError(f"{out} holds no finished fault-matrix trial")
    out = Path(out)
    return [
        write_text_atomic(out / "fault_table.md", table_markdown(rows)),
        write_text_atomic(out / "fault_table.csv", table_csv(rows)),
    ]
