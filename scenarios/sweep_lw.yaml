# Robustness of the nominal closed loop (closed_loop.yaml) against the counterweight
# position, the elevation gain and the measurement noise:
#   python orchestrate sweep scenarios/sweep_lw.yaml              # local cluster, 1 worker/core
#   python orchestrate sweep scenarios/sweep_lw.yaml --workers 0  # in this process
# 3 counterweight positions (the rig's range and the nominal one) x 40 random samples of
# the elevation gain and the noise seed = 120 runs. docs/sweeps.md describes the format.
description: Counterweight position x elevation gain x noise seed

base: closed_loop.yaml
stop: 30.0                       # the first two reference steps are enough here

grid:
  heli.l_w: [0.0705, 0.09, 0.119]

samples:
  count: 40
  seed: 1
  parameters:
    ctrl.Kp_theta: {normal: [13.28, 1.0]}
    sensor.seed: {integers: [0, 1000000]}

metrics:
  - {name: theta_rms, kind: rms_error, signal: heli.theta, reference: ctrl.theta_ref,
     start: 25.0, end: 29.9}
  - {name: theta_overshoot, kind: overshoot, signal: heli.theta, time: 15.0, before: 0.0,
     after: -0.5, end: 30.0}
  - {name: theta_rise, kind: rise_time, signal: heli.theta, time: 15.0, before: 0.0,
     after: -0.5, end: 30.0}
  - {name: theta_settling, kind: settling_time, signal: heli.theta, time: 15.0, before: 0.0,
     after: -0.5, end: 30.0}
  - {name: phi_settling, kind: settling_time, signal: heli.phi, time: 5.0, before: 0.0,
     after: 0.5, end: 15.0}
  - {name: u1_peak, kind: peak_abs, signal: ctrl.u1}
  - {name: u1_saturated, kind: saturation_time, signal: ctrl.u1, low: 0.0, high: 10.0}

trajectories: [heli.theta, heli.phi, ctrl.u1]

output:
  dir: ../results/sweep_lw
