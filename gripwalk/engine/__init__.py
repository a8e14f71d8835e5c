"""The loop that runs a walk: from a scenario to a result.

- :mod:`~gripwalk.engine.simulation`: :func:`simulate` and :func:`simulate_many`;
- :mod:`~gripwalk.engine.assembly`, :mod:`~gripwalk.engine.assembly_checks`: a
  scenario's world (robot, terrain, parts, plan) and the checks before a run;
- :mod:`~gripwalk.engine.driver`, :mod:`~gripwalk.engine.steppers`: the Python
  loop, the reference the compiled one is held to (the run's state in
  :mod:`~gripwalk.engine.driver_state`, its bookkeeping in
  :mod:`~gripwalk.engine.driver_bookkeeping`);
- :mod:`~gripwalk.engine.native`: the compiled loop (C++ on Pinocchio);
- :mod:`~gripwalk.engine.control`: the PD controller;
- :mod:`~gripwalk.engine.compiled`, :mod:`~gripwalk.engine.own_parts`: parts of
  one's own inside the compiled loop.
"""
