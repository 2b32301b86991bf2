# The model being fitted: Helicopter.fmu alone (printed reading, end stops off), for
# design.yaml. Its start values are the candidates' (each is run first).
description: Helicopter.fmu, the model being fitted
fmus:
  heli:
    path: ../../build/Helicopter.fmu
experiment: {start: 0.0, stop: 60.0, step: 0.01}
