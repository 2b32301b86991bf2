# Candidate experiment (design.yaml): the PID take-off as takeoff_square.yaml, with a phi
# square wave 0 / 0.5 rad (10 s half-period, from 5 s) instead of the phi step.
description: PID take-off, theta square wave, phi square wave

fmus:
  heli:
    path: ../../build/Helicopter.fmu
    parameters: {end_stops: true}
    start: {phi: 0.0, dphi: 0.0, theta: -0.98, dtheta: 0.0, omega1: 0.0, omega2: 0.0}
  sensor:
    path: ../../build/SensorNoise.fmu
    parameters: {sigma_phi: 0.0022, sigma_theta: 0.0008, Ts: 0.01, seed: 7}
  ctrl:
    path: ../../build/Controller.fmu
    parameters: {Ts: 0.01, rotors_at_rest: true}

connections:
  - heli.phi -> sensor.phi
  - heli.theta -> sensor.theta
  - sensor.phi_meas -> ctrl.phi_meas
  - sensor.theta_meas -> ctrl.theta_meas
  - ctrl.u1 -> heli.u1
  - ctrl.u2 -> heli.u2

stimuli:
  ctrl.theta_ref: {type: square, period: 30.0, first: 0.0, second: -0.5, time: 0.0}
  ctrl.phi_ref: {type: square, period: 20.0, first: 0.0, second: 0.5, time: 5.0}

experiment: {start: 0.0, stop: 60.0, step: 0.01, tolerance: 1.0e-8}
output: {interval: 0.01}
