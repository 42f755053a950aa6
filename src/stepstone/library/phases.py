"""The two-step-periodic trot's phase table: QS0 DS0 QS1 DS1 QS2 DS2 QS3 DS3.

DS0 and DS2 have FR + RL in stance (FL + RR swing) — the controller's ``DS_a`` of
:mod:`stepstone.planning.gait_schedule`; DS1 and DS3 have FL + RR in stance.  QS phases
have all four feet down.  Legs are indexed FR, FL, RR, RL = 0..3.  The hybrid model built
on this table (dynamics, impacts) is offline: :mod:`stepstone.trajopt.hybrid`.
"""

from __future__ import annotations

from dataclasses import dataclass

ALL_LEGS: tuple[int, ...] = (0, 1, 2, 3)
PAIR_A: tuple[int, int] = (0, 3)  # FR + RL
PAIR_B: tuple[int, int] = (1, 2)  # FL + RR


@dataclass(frozen=True)
class Phase:
    """One domain of the hybrid model: name, ``kind`` "QS"/"DS", contact and swing legs."""

    name: str
    kind: str
    contacts: tuple[int, ...]
    swing: tuple[int, ...]


def _make_phases() -> tuple[Phase, ...]:
    out = []
    for step in range(4):
        stance = PAIR_A if step % 2 == 0 else PAIR_B
        swing = PAIR_B if step % 2 == 0 else PAIR_A
        out.append(Phase(f"QS{step}", "QS", ALL_LEGS, ()))
        out.append(Phase(f"DS{step}", "DS", stance, swing))
    return tuple(out)


PHASES: tuple[Phase, ...] = _make_phases()
