"""Plants other than the toolkit's own simulator that a plan controller can run on.

- ``mujoco``: MuJoCo compiling a run's own ``robot.urdf`` (``mujoco_plant``, ``run_mujoco``);
  the optional ``[mujoco]`` extra.

The toolkit's own RK4 plant is ``control.closed_loop``.
"""

from .mujoco import INTEGRATORS, MujocoPlant, mujoco_plant, require_mujoco, run_mujoco

__all__ = ["INTEGRATORS", "MujocoPlant", "mujoco_plant", "require_mujoco", "run_mujoco"]
