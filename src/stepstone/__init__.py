"""stepstone: vision-aided dynamic quadruped locomotion on discrete terrain.

A Unitree A1 in MuJoCo trots across stepping stones (Agrawal et al., ICRA 2022).
Subpackages: ``robot`` (A1 model), ``terrain`` (seeded courses), ``sim`` (world,
sensors, run loop), ``control`` (controllers), and the later stages of DESIGN.md.
"""

from stepstone._gl import select_default_backend

select_default_backend()  # must run before anything imports mujoco

from stepstone.errors import ConfigError, SensorError, SimulationError, StepstoneError  # noqa: E402

__version__ = "0.1.0"

__all__ = ["ConfigError", "SensorError", "SimulationError", "StepstoneError", "__version__"]
