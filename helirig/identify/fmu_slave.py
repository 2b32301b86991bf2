"""A Co-Simulation FMU driven call by call through fmpy (Controller.fmu, SensorNoise.fmu in
the loop around the reference model): parameters by name and type, inputs, a step, outputs."""

from __future__ import annotations

import shutil
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


class Slave:
    """One instance of a Co-Simulation FMU, initialised at ``start`` with ``parameters``."""

    def __init__(self, path: Path, name: str, parameters: Mapping[str, float | int | bool],
                 start: float = 0.0, tolerance: float | None = None) -> None:
        md = read_model_description(str(path))
        self.vars = {v.name: v for v in md.modelVariables}
        self._folder = extract(str(path))
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self._folder,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=start, tolerance=tolerance)
        for key, value in parameters.items():
            self.set(key, value)
        self.fmu.enterInitializationMode()

    def ready(self) -> None:
        """End initialisation (inputs set before it are the start's)."""
        self.fmu.exitInitializationMode()

    def set(self, name: str, value: float | int | bool) -> None:
        if name not in self.vars:
            raise KeyError(f"{name} is not a variable of the FMU")
        var = self.vars[name]
        vr = [var.valueReference]
        if var.type == "Real":
            self.fmu.setReal(vr, [float(value)])
        elif var.type == "Boolean":
            self.fmu.setBoolean(vr, [bool(value)])
        else:
            self.fmu.setInteger(vr, [int(value)])

    def real(self, *names: str) -> list[float]:
        return list(self.fmu.getReal([self.vars[n].valueReference for n in names]))

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self) -> None:
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
            shutil.rmtree(self._folder, ignore_errors=True)

    def __enter__(self) -> Slave:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
