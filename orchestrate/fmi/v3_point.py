"""FMI 3.0 on fmpy at operating points (trim, linearize): ``Point``, the PointInstance of
orchestrate.fmi.instance for FMI 3.0, as orchestrate.fmi.v2.Point is for FMI 2.0 — Model
Exchange (FMU3Model), or Co-Simulation with directional derivatives (FMU3Slave). The library
and the names of the calls are those of orchestrate.fmi.v3."""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from pathlib import Path

from fmpy.fmi3 import FMU3Model, fmi3IntermediateUpdateCallback

from orchestrate.fmi.description import FmuModel, Variable
from orchestrate.fmi.instance import PointInstance, PointLog
from orchestrate.fmi.names import INTEGER, REAL
from orchestrate.fmi.v3 import _load, call_name, log_callback

_SETTERS = {REAL: "Float64", INTEGER: "Int32", "Enumeration": "Int64"}   # else the type's name


class Point(PointInstance):
    """An FMI 3.0 instance at operating points, as orchestrate.fmi.v2.Point: FMU3Model
    (Model Exchange: after fmi3ExitInitializationMode in Event Mode, the discrete states
    updated, then Continuous-Time Mode) or FMU3Slave (Co-Simulation without event mode,
    re-initialised at every point; used with providesDirectionalDerivatives)."""

    def __init__(self, model: FmuModel, unzip_dir: Path, name: str, model_exchange: bool,
                 log: PointLog):
        self.model_exchange = model_exchange
        self.log = log
        self.model = model

        self._logger = log_callback(log.message)
        self._intermediate = fmi3IntermediateUpdateCallback()
        self.fmu = _load(model, unzip_dir, name, model_exchange)
        resources = (str(unzip_dir / "resources") + "/").encode("utf-8")
        token = model.guid.encode("utf-8")
        if isinstance(self.fmu, FMU3Model):
            component = self.fmu.fmi3InstantiateModelExchange(
                name.encode("utf-8"), token, resources, False, True, None, self._logger)
        else:
            component = self.fmu.fmi3InstantiateCoSimulation(
                name.encode("utf-8"), token, resources, False, True, False, False,
                (ctypes.c_uint * 0)(), 0, None, self._logger, self._intermediate)
        if not component:
            self.fmu.freeLibrary()
            raise RuntimeError("the instantiation returned NULL")
        self.fmu.component = component
        self._start = 0.0

    def call_name(self, function: str) -> str:
        return call_name(function)

    def reset(self) -> None:
        self.fmu.reset()

    def setup(self, start: float) -> None:
        """FMI 3.0 takes the start time (no tolerance, no stop time, as v2.Point's
        fmi2SetupExperiment) at fmi3EnterInitializationMode."""
        self._start = start

    def set_value(self, var: Variable, value: object) -> None:
        kind = var.fmi_type or var.type
        setter = getattr(self.fmu, "set" + _SETTERS.get(kind, kind))
        if kind == "Binary":
            value = value.encode("utf-8") if isinstance(value, str) else bytes(value)  # type: ignore[call-overload]
        if var.array is None:
            setter([var.vr], [value])
            return
        n = len(self.model.arrays[var.array])   # an element: the array set as a whole
        values = getattr(self.fmu, "get" + _SETTERS.get(kind, kind))([var.vr], n)
        values[var.element] = value
        setter([var.vr], values)

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        self.fmu.setFloat64(list(vrs), list(values))

    def get_real(self, vrs: Sequence[int]) -> list[float]:
        return list(self.fmu.getFloat64(list(vrs)))

    def enter_initialization(self) -> None:
        self.fmu.enterInitializationMode(tolerance=None, startTime=self._start)

    def exit_initialization(self) -> None:
        self.fmu.exitInitializationMode()

    def new_discrete_states(self) -> bool:
        """fmi3UpdateDiscreteStates (in Event Mode): is another update needed?"""
        needed, *_rest = self.fmu.updateDiscreteStates()
        return bool(needed)

    def enter_continuous_time_mode(self) -> None:
        assert isinstance(self.fmu, FMU3Model)
        self.fmu.enterContinuousTimeMode()

    def set_time(self, time: float) -> None:
        assert isinstance(self.fmu, FMU3Model)
        self.fmu.setTime(time)

    def set_states(self, x: Sequence[float]) -> None:
        assert isinstance(self.fmu, FMU3Model)
        states = (ctypes.c_double * len(x))(*[float(v) for v in x])
        self.fmu.setContinuousStates(states, len(x))

    def derivatives(self, n: int) -> list[float]:
        assert isinstance(self.fmu, FMU3Model)
        buffer = (ctypes.c_double * n)()
        self.fmu.getContinuousStateDerivatives(buffer, n)
        return list(buffer[:])

    def directional_derivative(self, unknowns: Sequence[int], known: int) -> list[float]:
        """fmi3GetDirectionalDerivative(unknowns, knowns = [known], seed = [1]) into
        nSensitivity = len(unknowns) values."""
        return list(self.fmu.getDirectionalDerivative(list(unknowns), [known], [1.0]))

    def free(self) -> None:
        try:
            self.fmu.freeInstance()   # also unloads the library
        except Exception:  # pragma: no cover - freeing never reports to the caller
            self.fmu.freeLibrary()
