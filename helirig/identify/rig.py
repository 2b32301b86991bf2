"""The "unknown rigs": the independent reference model (helirig/reference/model.py) with its
end stops (stops.py) and the angle sensors' noise (SensorNoise.fmu's, its own seed), with
parameters the controllers do not know. The worked example's rig, and the campaign's draws
(the same draws as the robustness campaign's sweep files: numpy streams seeded with
(seed, CRC-32 of the name), orchestrate.sweep.spec.parameter_stream)."""

from __future__ import annotations

from dataclasses import dataclass, field

from helirig.reference import model as rm
from helirig.reference.stops import Stops
from orchestrate.sweep.spec import Integers, Uniform, draw, parameter_stream

NOMINAL = rm.Params()


@dataclass(frozen=True)
class Rig:
    """An unknown rig: the plant, its stops, the seed of its sensor noise."""

    name: str
    plant: rm.Params
    seed: int = 1
    stops: Stops = field(default_factory=Stops)

    def truth(self) -> dict[str, float]:
        """The values of the parameters that differ between rigs."""
        return {n: float(getattr(self.plant, n)) for n in UNCERTAIN}


UNCERTAIN = ("l_w", "C1", "C2", "T1", "T2")

#: The worked example (docs/identification.md): the corrected reading, l_w = 0.105 m,
#: C1 -12 %, C2 +15 %, T1 +10 %, T2 -8 %, end stops on.
WORKED = Rig("worked", NOMINAL.replace(corrected=True, l_w=0.105, C1=NOMINAL.C1 * 0.88,
                                       C2=NOMINAL.C2 * 1.15, T1=NOMINAL.T1 * 1.10,
                                       T2=NOMINAL.T2 * 0.92), seed=7)

#: The campaign's distributions, as scenarios/sweep_campaign_pid.yaml writes them.
CAMPAIGN_SEED = 12
DRAWS = {"heli.l_w": Uniform(uniform=[0.0705, 0.119]),
         "heli.C1": Uniform(uniform=[2.0e-5, 3.0e-5]),
         "heli.C2": Uniform(uniform=[1.264e-6, 1.896e-6]),
         "heli.T1": Uniform(uniform=[0.88, 1.32]),
         "heli.T2": Uniform(uniform=[0.264, 0.396])}
SEED_DRAW = ("sensor.seed", Integers(integers=[0, 1000000]))


def campaign_rigs(count: int = 100, seed: int = CAMPAIGN_SEED) -> list[Rig]:
    """count rigs per reading, printed first then corrected (run = count * corrected + i),
    the same draws for both readings, as the robustness campaign."""
    columns = {name: draw(dist, parameter_stream(seed, name), count)
               for name, dist in DRAWS.items()}
    seeds = draw(SEED_DRAW[1], parameter_stream(seed, SEED_DRAW[0]), count)
    rigs = []
    for corrected in (False, True):
        for i in range(count):
            values = {name.split(".", 1)[1]: float(col[i])  # type: ignore[arg-type]
                      for name, col in columns.items()}
            rigs.append(Rig(f"{'corrected' if corrected else 'printed'}-{i}",
                            NOMINAL.replace(corrected=corrected, **values),
                            seed=int(seeds[i])))  # type: ignore[arg-type]
    return rigs
