"""System identification of the rig, worked end to end (docs/identification.md): an "unknown
rig" made by the independent reference model with end stops and sensor noise, a closed-loop
experiment logged on it, its parameters estimated, the LQG redesigned on the identified
model and the controllers compared on the rig; and the campaign of many such rigs."""
