"""stepstone.library: the runtime gait library (numpy only; no optimiser is imported).

:class:`GaitLibrary` (``load()``, ``query(l0, l1)``) reads the versioned, checksummed file
(:func:`read_library`) and interpolates the gait parameters γ(l0, l1) the MPC tracks
(:class:`GaitParameters`) over a :class:`LibraryGrid`; the trot's phase table
(:data:`PHASES`), step lengths (:mod:`.step_lengths`) and the left–right mirror
(:func:`mirror_gait`, :mod:`.mirror`) live here too.

The offline side — the symbolic full-order dynamics, the hybrid trot NLP, the library
build, its cache, the file writer and the MuJoCo replay — is :mod:`stepstone.trajopt`.
"""

from stepstone.library.gait import GaitParameters, GaitReference, mirror_gait
from stepstone.library.gait_library import (
    GaitLibrary,
    GaitQuery,
    PhaseNodes,
    default_library_path,
)
from stepstone.library.grid import LibraryGrid
from stepstone.library.phases import PHASES, Phase
from stepstone.library.step_lengths import (
    complete_steps,
    cycle_displacement,
    mirror_step_lengths,
)
from stepstone.library.store import LibraryFileError, read_library

__all__ = [
    "PHASES",
    "GaitLibrary",
    "GaitParameters",
    "GaitQuery",
    "GaitReference",
    "LibraryFileError",
    "LibraryGrid",
    "Phase",
    "PhaseNodes",
    "complete_steps",
    "cycle_displacement",
    "default_library_path",
    "mirror_gait",
    "mirror_step_lengths",
    "read_library",
]
