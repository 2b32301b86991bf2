"""Control design on an FMU of a scenario: operating points, linear models and their modes.

* :mod:`orchestrate.control.evaluator`: one FMU instance held at operating points (state
  derivatives and outputs at (x, u), their Jacobians from the FMU's directional derivatives or
  central differences), through Model Exchange or Co-Simulation.
* :mod:`orchestrate.scenario.point`: operating points, their JSON files, and the point a
  scenario starts from.
* :mod:`orchestrate.control.trim`: Newton iteration for an equilibrium (``orchestrate trim``).
* :mod:`orchestrate.control.linearize`: A, B, C, D, the zero-order-hold discretisation, JSON
  and .npz files, a ``control.StateSpace`` (``orchestrate linearize``).
* :mod:`orchestrate.control.modes`: eigenvalues, natural frequency, damping, dominant state.

docs/control_design.md shows the whole path from trim to a controller.
"""
