"""The robot: its description and legs, kinematics, dynamics and stance.

- :mod:`~gripwalk.model.robot`: loading a URDF with its leg mapping (:class:`Robot`);
- :mod:`~gripwalk.model.legs`, :mod:`~gripwalk.model.leg_finder`: the leg mapping,
  written or found from the URDF alone;
- :mod:`~gripwalk.model.kinematics`: forward and inverse kinematics of the legs;
- :mod:`~gripwalk.model.dynamics`: the free-floating dynamics on Pinocchio;
- :mod:`~gripwalk.model.sizing`: a robot's own stance and PD gains.

Nothing here knows the ground, the gait or the loop.
"""
