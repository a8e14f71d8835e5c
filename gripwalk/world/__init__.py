"""The ground and what holds on to it: terrain, grippers, bodies, graspability.

- :mod:`~gripwalk.world.terrain`, :mod:`~gripwalk.world.terrain_files`,
  :mod:`~gripwalk.world.pcd`: fractal and real terrain (height maps, meshes, point
  clouds);
- :mod:`~gripwalk.world.contact`, :mod:`~gripwalk.world.gripper_presets`: the
  spring-damper grippers and their holding envelopes;
- :mod:`~gripwalk.world.bodies`: the robot's bodies touching the rock;
- :mod:`~gripwalk.world.graspability`: where on the rock a gripper can hold.

(Until gripwalk 0.2, ``gripwalk.world`` was the module that builds a run's world;
it is :mod:`gripwalk.engine.assembly` now, and its names read here warn.)
"""

from typing import Any

from gripwalk.moved import folder_attribute


def __getattr__(name: str) -> Any:
    return folder_attribute(__name__, name)
