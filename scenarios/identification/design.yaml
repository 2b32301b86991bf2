# The rig's candidate experiments, ranked before any is run:
#   python orchestrate estimate scenarios/identification/design.yaml --design
# Each candidate is run once (closed loops: the PID's voltages at the start values), then the
# sensitivities of theta and phi to the free parameters give the Fisher information
# (docs/estimation.md, Experiment design; docs/identification.md quotes the ranking).
description: the rig's experiments for l_w, C1, C2, T1, T2
scenario: plant.yaml
instance: heli
parameters:                        # the campaign's ranges widened by half; starts: Table 1
  l_w: {start: 0.09, min: 0.05, max: 0.14}
  C1: {start: 2.5e-5, min: 1.5e-5, max: 3.5e-5}
  C2: {start: 1.58e-6, min: 0.9e-6, max: 2.3e-6}
  T1: {start: 1.1, min: 0.6, max: 1.6}
  T2: {start: 0.33, min: 0.18, max: 0.5}
limits:                            # the rig: voltages, elevation range (its stops)
  heli.u1: [0.0, 10.0]
  heli.u2: [-10.0, 0.0]
  heli.theta: [-0.98, 0.9]
candidates:
  - name: takeoff_square           # the recommended one: docs/identification.md logs it
    scenario: takeoff_square.yaml
    outputs: [heli.theta, heli.phi]
    sigma: {heli.theta: 8.0e-4, heli.phi: 2.2e-3}
    free_start: [phi, dphi, theta, dtheta, omega1, omega2]
    window: [3.0, 60.0]            # after the take-off (the fitted model has no stops)
    segment: 2.5
  - name: takeoff_squares
    scenario: takeoff_squares.yaml
    outputs: [heli.theta, heli.phi]
    sigma: {heli.theta: 8.0e-4, heli.phi: 2.2e-3}
    free_start: [phi, dphi, theta, dtheta, omega1, omega2]
    window: [3.0, 60.0]
    segment: 2.5
  - name: takeoff_small
    scenario: takeoff_small.yaml
    outputs: [heli.theta, heli.phi]
    sigma: {heli.theta: 8.0e-4, heli.phi: 2.2e-3}
    free_start: [phi, dphi, theta, dtheta, omega1, omega2]
    window: [3.0, 60.0]
    segment: 2.5
  - name: takeoff_chirp
    scenario: takeoff_chirp.yaml
    outputs: [heli.theta, heli.phi]
    sigma: {heli.theta: 8.0e-4, heli.phi: 2.2e-3}
    free_start: [phi, dphi, theta, dtheta, omega1, omega2]
    window: [3.0, 60.0]
    segment: 2.5
  - name: open_loop_hanging
    scenario: open_loop_hanging.yaml
    outputs: [heli.theta, heli.phi]
    sigma: {heli.theta: 8.0e-4, heli.phi: 2.2e-3}
    free_start: [dtheta]
