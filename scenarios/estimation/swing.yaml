# The worked example of docs/estimation.md: the rotor parameters of the helicopter fitted to
# two open-loop experiments (data made by scenarios/estimation/make_data.py with the
# reference model and sensor noise), a third experiment only predicted.
#   python orchestrate estimate scenarios/estimation/swing.yaml --out results/swing
description: fit the rotor parameters to two swing experiments
scenario: ../open_loop.yaml       # the system (FMUs, fixed parameters), relative to this file
instance: heli                    # the FMU whose parameters are estimated
parameters:                       # the free parameters; every other value stays the scenario's
  C1: {start: 2.5e-5, min: 1.0e-5, max: 5.0e-5}
  T1: {start: 1.1, min: 0.3, max: 3.0}
  C2: {start: 1.58e-6, min: 0.5e-6, max: 5.0e-6}
  T2: {start: 0.33, min: 0.1, max: 1.0}
experiments:
  - name: swing
    data: data/swing.csv          # a time column and one column per signal
    inputs: {heli.u1: u1, heli.u2: u2}            # data columns driving inputs, held
    outputs: {heli.theta: theta, heli.phi: phi}   # data columns to fit
    sigma: {heli.theta: 8.0e-4, heli.phi: 2.2e-3} # the measurement noise (standard deviation)
    start: {theta: -2.2293, omega1: 200.0, omega2: -205.3}   # known initial values
    free_start: [dtheta]          # initial values estimated per experiment
  - name: steps
    data: data/steps.csv
    inputs: {heli.u1: u1, heli.u2: u2}
    outputs: {heli.theta: theta, heli.phi: phi}
    sigma: {heli.theta: 8.0e-4, heli.phi: 2.2e-3}
    start: {theta: -2.2293, omega1: 200.0, omega2: -205.3}
    free_start: [dtheta]
  - name: check
    data: data/check.csv
    inputs: {heli.u1: u1, heli.u2: u2}
    outputs: {heli.theta: theta, heli.phi: phi}
    sigma: {heli.theta: 8.0e-4, heli.phi: 2.2e-3}
    start: {theta: -2.2293, dtheta: 0.0, omega1: 200.0, omega2: -205.3}
validation: [check]               # predicted with the fitted values, not fitted
