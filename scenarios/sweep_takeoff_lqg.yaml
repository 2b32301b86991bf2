# The printed-model LQG on the identification campaign's rigs (docs/identification.md):
# the robustness campaign's draws (sweep_campaign_lqg.yaml: l_w, C1, C2, T1, T2, the noise
# seed, both readings; run = 100 * corrected + sample), but every run a take-off: at rest
# on the lower end stop with the rotors still and the end stops on (start_from: rest), the
# controller told so (rotors_at_rest) and restarting its prefilter within 0.05 rad of the
# arm (ereset_theta; the default 0.2 rad flips some take-offs over the top).
#   python orchestrate sweep scenarios/sweep_takeoff_lqg.yaml
# python -m helirig.identify campaign compares it with the LQG redesigned per rig.
description: printed-model LQG, take-off from rest, over l_w, C1, C2, T1, T2 and the reading (200 runs)

base: closed_loop_lqg.yaml

grid:
  heli.corrected: [false, true]
  ctrl.rotors_at_rest: [true]
  ctrl.ereset_theta: [0.05]

start_from: rest
rest: {instance: heli}

samples:
  count: 100
  seed: 12
  parameters:
    heli.l_w: {uniform: [0.0705, 0.119]}
    heli.C1: {uniform: [2.0e-5, 3.0e-5]}        # 2.50e-5 +- 20 %
    heli.C2: {uniform: [1.264e-6, 1.896e-6]}    # 1.58e-6 +- 20 %
    heli.T1: {uniform: [0.88, 1.32]}            # 1.1 s +- 20 %
    heli.T2: {uniform: [0.264, 0.396]}          # 0.33 s +- 20 %
    sensor.seed: {integers: [0, 1000000]}

metrics:
  - {name: theta_rise_15, kind: rise_time, signal: heli.theta, time: 15.0, before: 0.0,
     after: -0.5, end: 30.0}
  - {name: theta_overshoot_15, kind: overshoot, signal: heli.theta, time: 15.0, before: 0.0,
     after: -0.5, end: 30.0}
  - {name: theta_settling_15, kind: settling_time, signal: heli.theta, time: 15.0,
     before: 0.0, after: -0.5, end: 30.0}
  - {name: theta_rise_30, kind: rise_time, signal: heli.theta, time: 30.0, before: -0.5,
     after: 0.0, end: 45.0}
  - {name: theta_overshoot_30, kind: overshoot, signal: heli.theta, time: 30.0, before: -0.5,
     after: 0.0, end: 45.0}
  - {name: theta_settling_30, kind: settling_time, signal: heli.theta, time: 30.0,
     before: -0.5, after: 0.0, end: 45.0}
  - {name: theta_rise_45, kind: rise_time, signal: heli.theta, time: 45.0, before: 0.0,
     after: -0.5, end: 60.0}
  - {name: theta_overshoot_45, kind: overshoot, signal: heli.theta, time: 45.0, before: 0.0,
     after: -0.5, end: 60.0}
  - {name: theta_settling_45, kind: settling_time, signal: heli.theta, time: 45.0,
     before: 0.0, after: -0.5, end: 60.0}
  - {name: theta_rms_15, kind: rms_error, signal: heli.theta, reference: -0.5, start: 25.0,
     end: 30.0}
  - {name: theta_rms_30, kind: rms_error, signal: heli.theta, reference: 0.0, start: 40.0,
     end: 45.0}
  - {name: theta_rms_45, kind: rms_error, signal: heli.theta, reference: -0.5, start: 55.0,
     end: 60.0}
  - {name: phi_rise, kind: rise_time, signal: heli.phi, time: 5.0, before: 0.0, after: 0.5,
     end: 15.0}
  - {name: phi_overshoot, kind: overshoot, signal: heli.phi, time: 5.0, before: 0.0,
     after: 0.5, end: 15.0}
  - {name: phi_settling, kind: settling_time, signal: heli.phi, time: 5.0, before: 0.0,
     after: 0.5, end: 15.0}
  - {name: phi_disturbance, kind: peak_deviation, signal: heli.phi, around: 0.5, start: 15.0,
     end: 60.0}
  - {name: theta_min, kind: min, signal: heli.theta}
  - {name: theta_max, kind: max, signal: heli.theta}
  - {name: u1_noise_0, kind: std, signal: ctrl.u1, start: 10.0, end: 14.99}
  - {name: u1_noise_15, kind: std, signal: ctrl.u1, start: 25.0, end: 29.99}
  - {name: u1_noise_30, kind: std, signal: ctrl.u1, start: 40.0, end: 44.99}
  - {name: u1_noise_45, kind: std, signal: ctrl.u1, start: 55.0, end: 59.99}
  - {name: u2_noise_0, kind: std, signal: ctrl.u2, start: 10.0, end: 14.99}
  - {name: u2_noise_15, kind: std, signal: ctrl.u2, start: 25.0, end: 29.99}
  - {name: u2_noise_30, kind: std, signal: ctrl.u2, start: 40.0, end: 44.99}
  - {name: u2_noise_45, kind: std, signal: ctrl.u2, start: 55.0, end: 59.99}

output:
  dir: ../results/sweep_takeoff_lqg
