# The helicopter alone, open loop, under voltage stimuli (docs/scenario.md).
#   python orchestrate run scenarios/open_loop.yaml
# The arm starts at rest, hanging at its stable equilibrium (tan(theta0) = l_c/h: theta0 =
# -2.2293 rad as printed), with the rotors already at the speeds of the voltages applied:
# u1 = 2 V (omega1 = 200 rad/s) and u2 = -2.854 V (omega2 = -205.3 rad/s), for which R2's
# push cancels R1's reaction torque on the axle (omega2 = -omega1 sqrt(D1/(l2 C2))).
# R1's thrust swings the arm up towards the equilibrium of that thrust (about -1.80 rad);
# the model has no friction, so it keeps swinging between -2.23 and -1.36 rad. At t = 10 s
# u2 steps to -3.2 V: R2 pushes harder and the axle starts to turn.
description: Helicopter open loop, arm swinging under constant thrust, then a u2 step

fmus:
  heli:
    path: ../build/Helicopter.fmu
    start:              # the initial state
      phi: 0.0
      dphi: 0.0
      theta: -2.2293
      dtheta: 0.0
      omega1: 200.0
      omega2: -205.3

experiment:
  start: 0.0
  stop: 20.0
  step: 0.01

stimuli:
  heli.u1: {type: constant, value: 2.0}
  heli.u2: {type: step, time: 10.0, before: -2.854, after: -3.2}

output:
  interval: 0.01
