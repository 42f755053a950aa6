"""The gait library: load the built file, look gaits up, interpolate between them.

``GaitLibrary.load()`` reads the library shipped with the package (or a file given by
path; :mod:`stepstone.library.store` verifies it).  ``query(l0, l1)`` returns γ(l0, l1)
by multilinear interpolation over the 4-D grid L⁴ — in each of l0 and l1 the paper's
bilinear interpolation — of every stored quantity: the Bézier coefficients of the
reference (so by the convex-hull property the result stays inside the hull of its 16
corner gaits' control points), the phase durations, the footholds and the objective;
then, by default, the blend is corrected to keep the queried step lengths and their Δ
(:mod:`.step_correction`: Δ = min + max of the steps is not multilinear, and the plain
blend's is up to 3.6 cm off).  At a grid point it returns the stored gait exactly.  Step
lengths outside [min L, max L] are clamped to the grid, and the result says so
(``clamped``): the library never extrapolates.

Library gaits take their first step with FL + RR (FR + RL stand in DS0).  For a first
step with FR + RL ask for ``first_swing="FR+RL"``: the mirror image (:func:`mirror_gait`)
of the library gait with (left, right) swapped in l0 and l1 — the left–right symmetry
the library build relies on.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Iterator
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stepstone.errors import ConfigError, StepstoneError
from stepstone.library.gait import GaitParameters, mirror_gait
from stepstone.library.grid import Key, LibraryGrid
from stepstone.library.mirror import MIRROR_LEG, mirror_generalized, mirror_torques
from stepstone.library.phases import PHASES
from stepstone.library.step_correction import keep_step_lengths
from stepstone.library.step_lengths import as_step
from stepstone.library.store import read_library

FloatArray = NDArray[np.float64]
FIRST_SWING: tuple[str, ...] = ("FL+RR", "FR+RL")
DEFAULT_LIBRARY = "a1_trot_library.npz"


def default_library_path() -> Path:
    """The library file shipped inside the package."""
    return Path(str(resources.files("stepstone.library") / "data" / DEFAULT_LIBRARY))


class GaitQuery(NamedTuple):
    """A query's answer: the gait, whether the request was clamped to the grid, and the
    step lengths asked for and used (m)."""

    gait: GaitParameters
    clamped: bool
    l0_requested: FloatArray
    l1_requested: FloatArray
    l0_used: FloatArray
    l1_used: FloatArray


@dataclass(frozen=True)
class PhaseNodes:
    """One phase of a stored gait at its collocation nodes: times from the cycle start
    ``t_s`` (N,), ``q`` and ``dq`` (N, 18) (p_world, ZYX Euler, joints), joint torques
    ``tau`` (N, 12), the feet in contact ``contacts``."""

    name: str
    kind: str
    contacts: tuple[int, ...]
    t_s: FloatArray
    q: FloatArray
    dq: FloatArray
    tau: FloatArray


class GaitLibrary:
    """The gaits of a built library (module docstring)."""

    def __init__(self, arrays: dict[str, NDArray[Any]], path: Path | None = None) -> None:
        self.path = path
        self._a = arrays
        self.grid = LibraryGrid(tuple(float(v) for v in arrays["grid_m"]))
        self.nlp_config: dict[str, Any] = json.loads(str(arrays["nlp_config"]))
        self.build_info: dict[str, Any] = json.loads(str(arrays["build"]))
        self._keys = self.grid.keys()
        self._index = {k: i for i, k in enumerate(self._keys)}
        self._stance = tuple((int(a), int(b)) for a, b in arrays["ds_stance"])
        n = len(self._keys)
        if arrays["coeffs"].shape[0] != n or arrays["converged"].shape != (n,):
            raise StepstoneError(f"gait library {path}: arrays do not match its {n}-gait grid")

    @classmethod
    def load(cls, path: str | Path | None = None, check_model: bool = True) -> GaitLibrary:
        """Read a library file (default: the one shipped with stepstone)."""
        p = default_library_path() if path is None else Path(path)
        return cls(read_library(p, check_model=check_model), p)

    # ------------------------------------------------------------------ lookup
    def __len__(self) -> int:
        return len(self._keys)

    @property
    def keys(self) -> list[Key]:
        """Grid points, in file order."""
        return list(self._keys)

    def converged(self, key: Key) -> bool:
        """Whether the gait at a grid point converged."""
        return bool(self._a["converged"][self._index[key]])

    def status(self, key: Key) -> str:
        """IPOPT status of the gait at a grid point."""
        return str(self._a["status"][self._index[key]])

    @property
    def failures(self) -> list[tuple[str, str]]:
        """(gait name, IPOPT status) of every gait that did not converge."""
        return [(self.grid.name(k), self.status(k)) for k in self._keys if not self.converged(k)]

    def stat(self, name: str) -> FloatArray:
        """A per-gait solver figure over the grid (``iterations``, ``wall_time_s``,
        ``cpu_time_s``, ``objective``, ``max_violation``, ``starts``)."""
        if name not in (
            "iterations",
            "wall_time_s",
            "cpu_time_s",
            "objective",
            "max_violation",
            "starts",
        ):
            raise ConfigError(f"stat {name!r}: not a per-gait solver figure")
        return np.asarray(self._a[name], dtype=np.float64)

    def sources(self) -> list[str]:
        """ "solved" or "shifted" per gait, in key order."""
        return [str(s) for s in self._a["source"]]

    def _gait_at(self, i: int) -> GaitParameters:
        a = self._a
        return GaitParameters(
            steps=a["steps"][i].copy(),
            durations_s=a["durations_s"][i].copy(),
            coeffs=a["coeffs"][i].copy(),
            footholds_m=a["footholds_m"][i].copy(),
            ds_stance=self._stance,
            objective=float(a["objective"][i]),
        )

    def gait(self, key: Key) -> GaitParameters:
        """The stored gait at a grid point (StepstoneError if it failed to converge)."""
        if key not in self._index:
            raise ConfigError(f"{key!r} is not a grid point of this library")
        if not self.converged(key):
            raise StepstoneError(
                f"gait {self.grid.name(key)} did not converge ({self.status(key)})"
            )
        return self._gait_at(self._index[key])

    def nodes(self, key: Key) -> tuple[PhaseNodes, ...]:
        """The stored node trajectory of a grid point's gait, per phase."""
        i = self._index[key]
        ends = np.cumsum(self._a["nodes_per_phase"])
        out = []
        for ph, a, b in zip(PHASES, ends - self._a["nodes_per_phase"], ends, strict=True):
            out.append(
                PhaseNodes(
                    ph.name,
                    ph.kind,
                    ph.contacts,
                    self._a["node_t_s"][i, a:b].astype(np.float64),
                    self._a["node_q"][i, a:b].astype(np.float64),
                    self._a["node_dq"][i, a:b].astype(np.float64),
                    self._a["node_tau"][i, a:b].astype(np.float64),
                )
            )
        return tuple(out)

    def trajectories(self) -> Iterator[tuple[str, tuple[PhaseNodes, ...]]]:
        """(name, node trajectory) of every converged gait."""
        for key in self._keys:
            if self.converged(key):
                yield self.grid.name(key), self.nodes(key)

    # ------------------------------------------------------------------- query
    def query(
        self, l0: ArrayLike, l1: ArrayLike, first_swing: str = "FL+RR", keep_steps: bool = True
    ) -> GaitQuery:
        """γ(l0, l1) by multilinear interpolation (module docstring); l0, l1 are
        (left, right) step lengths in m (:mod:`stepstone.library.step_lengths`).

        ``keep_steps``: between grid points, correct the blend so that it keeps the step
        lengths used, its Δ and a base that travels Δ
        (:func:`~stepstone.library.step_correction.keep_step_lengths`); False gives the
        plain blend (up to 3.6 cm off in Δ)."""
        if first_swing not in FIRST_SWING:
            raise ConfigError(f"first_swing={first_swing!r}: choose one of {FIRST_SWING}")
        a0, a1 = as_step(l0, "l0"), as_step(l1, "l1")
        if first_swing == "FR+RL":
            q = self.query(a0[::-1], a1[::-1], keep_steps=keep_steps)
            return GaitQuery(
                mirror_gait(q.gait), q.clamped, a0, a1, q.l0_used[::-1], q.l1_used[::-1]
            )
        corners, used = self._corners(a0, a1)
        gait = self._blend(corners)
        if keep_steps and len(corners) > 1:
            gait = keep_step_lengths(gait, used[:2], used[2:])
        clamped = bool(np.any(used != np.concatenate([a0, a1])))
        return GaitQuery(gait, clamped, a0, a1, used[:2].copy(), used[2:].copy())

    def query_nodes(
        self, l0: ArrayLike, l1: ArrayLike, first_swing: str = "FL+RR"
    ) -> tuple[PhaseNodes, ...]:
        """The node trajectory of γ(l0, l1), per phase: the same multilinear blend of the
        16 corner gaits (same weights as :meth:`query`) applied to their stored node times,
        q, q̇ and torques — what :func:`stepstone.trajopt.replay.replay_gait` plays, so
        an interpolated gait can be replayed like a stored one. At a grid point: the
        stored nodes. ``first_swing="FR+RL"``: the mirror image of the swapped query
        (:mod:`stepstone.library.mirror`: legs swapped, y, roll, yaw and hip abductions
        negated), played on the real, not quite symmetric robot. The nodes are the plain
        blend: the step correction of :meth:`query` moves the base reference only, and
        has no joint trajectory to go with it."""
        if first_swing not in FIRST_SWING:
            raise ConfigError(f"first_swing={first_swing!r}: choose one of {FIRST_SWING}")
        a0, a1 = as_step(l0, "l0"), as_step(l1, "l1")
        if first_swing == "FR+RL":
            return tuple(_mirror_nodes(ph) for ph in self.query_nodes(a0[::-1], a1[::-1]))
        corners, _ = self._corners(a0, a1)
        idx = np.array([i for _, i in corners])
        w = np.array([c for c, _ in corners])
        w = w / w.sum()

        def mix(name: str, a: int, b: int) -> FloatArray:
            return np.tensordot(w, self._a[name][idx, a:b].astype(np.float64), axes=1)

        ends = np.cumsum(self._a["nodes_per_phase"])
        return tuple(
            PhaseNodes(
                ph.name,
                ph.kind,
                ph.contacts,
                mix("node_t_s", a, b),
                mix("node_q", a, b),
                mix("node_dq", a, b),
                mix("node_tau", a, b),
            )
            for ph, a, b in zip(PHASES, ends - self._a["nodes_per_phase"], ends, strict=True)
        )

    def _corners(
        self, a0: FloatArray, a1: FloatArray
    ) -> tuple[list[tuple[float, int]], FloatArray]:
        """The (weight, gait index) of every grid corner with a positive weight in the
        multilinear blend at (a0, a1), and the step lengths used (clamped to the grid)."""
        want = np.concatenate([a0, a1])
        v = self.grid.values
        used = np.clip(want, v[0], v[-1])
        lo = np.clip(np.searchsorted(v, used, side="right") - 1, 0, max(len(v) - 2, 0))
        hi = np.minimum(lo + 1, len(v) - 1)
        span = v[hi] - v[lo]
        w = np.where(span > 0.0, (used - v[lo]) / np.where(span > 0.0, span, 1.0), 0.0)
        corners: list[tuple[float, int]] = []
        for bits in itertools.product((0, 1), repeat=4):
            weight = float(np.prod([w[d] if b else 1.0 - w[d] for d, b in enumerate(bits)]))
            if weight <= 0.0:
                continue
            k = [int(hi[d] if b else lo[d]) for d, b in enumerate(bits)]
            key: Key = (k[0], k[1], k[2], k[3])
            if not self.converged(key):
                raise StepstoneError(
                    f"query l0={a0.tolist()}, l1={a1.tolist()} needs gait "
                    f"{self.grid.name(key)}, which did not converge ({self.status(key)})"
                )
            corners.append((weight, self._index[key]))
        return corners, used

    def _blend(self, corners: list[tuple[float, int]]) -> GaitParameters:
        if len(corners) == 1:
            return self._gait_at(corners[0][1])  # a grid point: the stored gait, exactly
        idx = np.array([i for _, i in corners])
        w = np.array([c for c, _ in corners])
        w = w / w.sum()
        mix = lambda name: np.tensordot(w, self._a[name][idx], axes=1)  # noqa: E731
        return GaitParameters(
            steps=mix("steps"),
            durations_s=mix("durations_s"),
            coeffs=mix("coeffs"),
            footholds_m=mix("footholds_m"),
            ds_stance=self._stance,
            objective=float(w @ self._a["objective"][idx]),
        )


def _mirror_nodes(ph: PhaseNodes) -> PhaseNodes:
    """The mirror image of one phase's nodes (:mod:`stepstone.library.mirror`)."""
    return PhaseNodes(
        ph.name,
        ph.kind,
        tuple(sorted(MIRROR_LEG[leg] for leg in ph.contacts)),
        ph.t_s.copy(),
        mirror_generalized(ph.q.T).T,
        mirror_generalized(ph.dq.T).T,
        mirror_torques(ph.tau.T).T,
    )
