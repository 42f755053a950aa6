"""Shared, lazily solved gaits for the trajectory-optimisation tests (one coarse NLP per run).

The coarse discretisation (3 nodes per QS, 5 per DS phase) keeps every IPOPT solve to a
few seconds; each gait is solved at most once per test session.
"""

from __future__ import annotations

import pytest

from stepstone.trajopt import GaitSolution, TrotNlp, TrotNlpConfig

COARSE = TrotNlpConfig(n_nodes_qs=3, n_nodes_ds=5)
GAITS: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "in_place": ((0.0, 0.0), (0.0, 0.0)),
    "stepping": ((0.1, 0.1), (0.1, 0.1)),
    "neighbour": ((0.1, 0.0), (0.1, 0.1)),
}


class SolvedGaits:
    """Cold solves of :data:`GAITS` on one coarse NLP, each computed on first request."""

    def __init__(self) -> None:
        self.nlp = TrotNlp(COARSE)
        self._cache: dict[str, GaitSolution] = {}

    def __getitem__(self, name: str) -> GaitSolution:
        if name not in self._cache:
            self._cache[name] = self.nlp.solve(*GAITS[name])
        return self._cache[name]


@pytest.fixture(scope="session")
def solved() -> SolvedGaits:
    return SolvedGaits()
