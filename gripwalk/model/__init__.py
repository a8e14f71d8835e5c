"""The robot: its description and legs, kinematics, dynamics and stance.

- :mod:`~gripwalk.model.robot`: loading a URDF with its leg mapping (:class:`Robot`);
- :mod:`~gripwalk.model.legs`, :mod:`~gripwalk.model.leg_finder`: the leg mapping,
  written or found from the URDF alone;
- :mod:`~gripwalk.model.kinematics`, :mod:`~gripwalk.model.numeric_ik`,
  :mod:`~gripwalk.model.redundancy`, :mod:`~gripwalk.model.chain`: the legs' inverse
  kinematics (closed form, numeric for two to four joints, a four-joint leg's posture
  nearest its seed) and a chain's kinematics in numpy; :mod:`~gripwalk.model.frames`:
  a model's frames and joints;
- :mod:`~gripwalk.model.dynamics`: the free-floating dynamics on Pinocchio;
- :mod:`~gripwalk.model.sizing`: a robot's own stance and PD gains.

Nothing here knows the ground, the gait or the loop.
"""
