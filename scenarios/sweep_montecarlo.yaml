# Monte-Carlo robustness of the nominal closed loop (closed_loop.yaml): 200 random
# rigs and controllers, each with its own measurement noise.
#   python orchestrate sweep scenarios/sweep_montecarlo.yaml
# The counterweight position is uniform over the rig's range, the elevation gains spread
# by 7 % (normal), the motor time constant of rotor 1 by +-20 % (model error: the
# controller keeps its nominal T1), and every run draws its own noise seed.
# benchmarks/run.py times this sweep on one and on two workers. Format: docs/sweeps.md.
description: 200 random rigs, gains and noise seeds

base: closed_loop.yaml
stop: 20.0                       # the reference step at 15 s and 5 s of settling

samples:
  count: 200
  seed: 2024
  parameters:
    heli.l_w: {uniform: [0.0705, 0.119]}
    heli.T1: {uniform: [0.88, 1.32]}
    ctrl.Kp_theta: {normal: [13.28, 0.93]}
    ctrl.Kd_theta: {normal: [5.446, 0.38]}
    sensor.seed: {integers: [0, 1000000]}

metrics:
  - {name: theta_rms, kind: rms_error, signal: heli.theta, reference: ctrl.theta_ref,
     start: 17.5, end: 20.0}
  - {name: theta_overshoot, kind: overshoot, signal: heli.theta, time: 15.0, before: 0.0,
     after: -0.5}
  - {name: theta_settling, kind: settling_time, signal: heli.theta, time: 15.0, before: 0.0,
     after: -0.5}
  - {name: phi_overshoot, kind: overshoot, signal: heli.phi, time: 5.0, before: 0.0,
     after: 0.5, end: 15.0}
  - {name: u1_peak, kind: peak_abs, signal: ctrl.u1}
  - {name: u2_saturated, kind: saturation_time, signal: ctrl.u2, low: -10.0, high: 0.0}

trajectories: [heli.theta, heli.phi]

output:
  dir: ../results/sweep_montecarlo
