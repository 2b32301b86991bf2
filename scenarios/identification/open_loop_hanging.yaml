# Candidate experiment (design.yaml): open loop near the hanging equilibrium, the arm below
# the axle (theta = -2.2293 rad, the report's model without end stops), u1 a sine about 2 V
# and a u2 step. On the rig the arm cannot hang there: the lower stop at -0.98 rad holds it
# (the design flags it as outside the rig's limits).
description: open loop, hanging, u1 sine, u2 step

fmus:
  heli:
    path: ../../build/Helicopter.fmu
    start: {phi: 0.0, dphi: 0.0, theta: -2.2293, dtheta: 0.0, omega1: 200.0, omega2: -205.3}

stimuli:
  heli.u1: {type: sine, amplitude: 0.5, frequency: 0.3, offset: 2.0}
  heli.u2: {type: step, time: 10.0, before: -2.854, after: -3.2}

experiment: {start: 0.0, stop: 30.0, step: 0.01}
output: {interval: 0.01}
