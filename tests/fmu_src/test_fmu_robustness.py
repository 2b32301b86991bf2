"""Every FMU of the project answers misuse with a status and a log line, never a crash:
illegal call sequences, bad values, failing steps, random call sequences (hypothesis), and
the C under AddressSanitizer and UndefinedBehaviorSanitizer; for both interfaces."""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from fmpy import platform
from fmpy.fmi2 import fmi2Error, fmi2EventInfo, fmi2OK
from fmpy.fmi3 import FMU3Model, FMU3Slave
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support import Loaded3, LoadedFmu, assert_clean_under_sanitizers, load, load3

from helirig.fmubuild.pipeline import available_models

MODELS = available_models()
DISCARD = 2


@pytest.fixture(scope="module", params=MODELS)
def loaded(request: pytest.FixtureRequest, fmus: dict[str, Path]) -> Iterator[LoadedFmu]:
    fmu = load(fmus[request.param])
    yield fmu
    fmu.close()


class Raw:
    """The FMU's fmi2 functions called directly: statuses are returned, not raised."""

    def __init__(self, loaded: LoadedFmu, name: str = "raw", logging_on: bool = True,
                 model_exchange: bool = False) -> None:
        self.loaded = loaded
        self.slave = (loaded.model(name, logging_on=logging_on) if model_exchange
                      else loaded.slave(name, logging_on=logging_on))
        self.c = self.slave.component
        self.dll = self.slave.dll

    def __getattr__(self, name: str) -> object:
        return getattr(self.dll, name)

    def real_vrs(self, causality: str | None = None) -> list[int]:
        return [v.valueReference for v in self.loaded.md.modelVariables
                if v.type == "Real" and (causality is None or v.causality == causality)]

    def set_real(self, name: str, value: float) -> int:
        vr = (ctypes.c_uint * 1)(self.loaded.vr[name])
        return self.dll.fmi2SetReal(self.c, vr, 1, (ctypes.c_double * 1)(value))

    def get_real(self, names: list[str]) -> tuple[int, list[float]]:
        vr = (ctypes.c_uint * len(names))(*(self.loaded.vr[n] for n in names))
        buf = (ctypes.c_double * len(names))()
        status = self.dll.fmi2GetReal(self.c, vr, len(names), buf)
        return status, list(buf)

    def init(self) -> None:
        assert self.dll.fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0) == fmi2OK
        assert self.dll.fmi2EnterInitializationMode(self.c) == fmi2OK
        assert self.dll.fmi2ExitInitializationMode(self.c) == fmi2OK

    def free(self) -> None:
        self.slave.freeInstance()


@pytest.fixture
def raw(loaded: LoadedFmu) -> Iterator[Raw]:
    loaded.messages.clear()
    instance = Raw(loaded)
    yield instance
    instance.free()


def _last_error(loaded: LoadedFmu) -> str:
    errors = loaded.errors()
    assert errors, "an error status must come with a log line"
    return errors[-1]


def test_step_before_initialisation_is_an_error(raw: Raw) -> None:
    assert raw.fmi2DoStep(raw.c, 0.0, 0.1, 1) == fmi2Error
    assert "fmi2DoStep: illegal call in state 'instantiated'" in _last_error(raw.loaded)
    # the error state admits a reset, after which the instance works again
    assert raw.fmi2Reset(raw.c) == fmi2OK
    raw.init()
    assert raw.fmi2DoStep(raw.c, 0.0, 0.1, 1) == fmi2OK


def test_get_before_initialisation_and_set_of_fixed_parameter_in_step_mode(raw: Raw) -> None:
    real = raw.real_vrs()
    assert raw.get_real([next(v.name for v in raw.loaded.md.modelVariables
                              if v.valueReference == real[0])])[0] == fmi2Error
    raw.fmi2Reset(raw.c)
    raw.init()
    fixed = next((v.name for v in raw.loaded.md.modelVariables
                  if v.causality == "parameter" and v.variability == "fixed"
                  and v.type == "Real"), None)
    if fixed is None:
        pytest.skip("no fixed Real parameter")
    assert raw.set_real(fixed, 1.0) == fmi2Error
    assert f"fmi2SetReal: {fixed} cannot be set in state 'step mode'" in _last_error(raw.loaded)


def test_calculated_values_cannot_be_set(raw: Raw) -> None:
    calculated = [v.name for v in raw.loaded.md.modelVariables
                  if v.type == "Real" and (v.causality == "calculatedParameter"
                                           or v.initial == "calculated")]
    if not calculated:
        pytest.skip("no calculated Real variable")
    assert raw.set_real(calculated[0], 1.0) == fmi2Error
    assert "calculated by the FMU" in _last_error(raw.loaded)


def test_unknown_value_reference_and_wrong_type(raw: Raw) -> None:
    vr = (ctypes.c_uint * 1)(10_000)
    assert raw.fmi2SetReal(raw.c, vr, 1, (ctypes.c_double * 1)(0.0)) == fmi2Error
    assert "value reference 10000 is not a variable" in _last_error(raw.loaded)
    raw.fmi2Reset(raw.c)
    real_vr = (ctypes.c_uint * 1)(raw.real_vrs()[0])
    assert raw.fmi2SetInteger(raw.c, real_vr, 1, (ctypes.c_int * 1)(1)) == fmi2Error
    assert "a Real variable" in _last_error(raw.loaded)


def test_null_arrays_are_errors(raw: Raw) -> None:
    assert raw.fmi2SetReal(raw.c, None, 3, None) == fmi2Error
    assert "is NULL but nvr = 3" in _last_error(raw.loaded)


def test_non_finite_inputs_are_rejected(raw: Raw) -> None:
    inputs = [v.name for v in raw.loaded.md.modelVariables
              if v.causality == "input" and v.type == "Real"]
    raw.init()
    for value in (math.nan, math.inf, -math.inf):
        assert raw.set_real(inputs[0], value) == fmi2Error
        assert f"{inputs[0]} = " in _last_error(raw.loaded)
        assert "finite" in _last_error(raw.loaded)
        raw.fmi2Reset(raw.c)
        raw.init()


def test_positive_parameters_reject_zero_and_negative_values(raw: Raw) -> None:
    """Every parameter declared with min="0" refuses a negative value, naming it."""
    bounded = [v.name for v in raw.loaded.md.modelVariables
               if v.causality == "parameter" and v.type == "Real" and v.min is not None
               and float(v.min) == 0.0]
    if not bounded:
        pytest.skip("no parameter with a lower bound of 0")
    for name in bounded:
        assert raw.set_real(name, -1.0) == fmi2Error
        message = _last_error(raw.loaded)     # check="nonnegative", or a declared min/max
        assert (f"{name} = -1 is not allowed" in message
                or f"{name} = -1 is outside its range" in message), message
        raw.fmi2Reset(raw.c)


def test_log_messages_escape_format_characters(raw: Raw) -> None:
    """The logger gets a printf-style message: a '%' from user data must arrive escaped
    (fmpy's logger proxy formats it with vsnprintf), and '#' as FMI's '##' (a lone '#'
    would start a value-reference escape like #r1#)."""
    categories = (ctypes.c_char_p * 1)(b"%s%s%n#r1#")
    assert raw.fmi2SetDebugLogging(raw.c, 1, 1, categories) == fmi2Error
    assert 'unknown log category "%s%s%n##r1##"' in _last_error(raw.loaded)


def test_logging_honours_logging_on_and_categories(loaded: LoadedFmu) -> None:
    loaded.messages.clear()
    quiet = Raw(loaded, "quiet", logging_on=False)
    try:
        quiet.fmi2Reset(quiet.c)
        assert not loaded.messages                      # events are off
        assert quiet.fmi2DoStep(quiet.c, 0.0, 0.1, 1) == fmi2Error
        assert len(loaded.errors()) == 1                # errors are always reported
        quiet.fmi2Reset(quiet.c)
        events = (ctypes.c_char_p * 1)(b"logEvents")
        assert quiet.fmi2SetDebugLogging(quiet.c, 1, 1, events) == fmi2OK
        quiet.fmi2Reset(quiet.c)
        assert any("fmi2Reset" in m for _, _, m in loaded.messages)
        errors = (ctypes.c_char_p * 1)(b"logStatusError")
        assert quiet.fmi2SetDebugLogging(quiet.c, 0, 1, errors) == fmi2OK
        count = len(loaded.messages)
        assert quiet.fmi2DoStep(quiet.c, 0.0, 0.1, 1) == fmi2Error
        assert len(loaded.messages) == count            # error category switched off
    finally:
        quiet.free()


def test_communication_point_is_checked(raw: Raw) -> None:
    raw.init()
    assert raw.fmi2DoStep(raw.c, 0.0, 0.1, 1) == fmi2OK
    assert raw.fmi2DoStep(raw.c, 0.1 + 1e-12, 0.1, 1) == fmi2OK   # within tolerance
    assert raw.fmi2DoStep(raw.c, 0.3, 0.1, 1) == fmi2Error
    assert "does not match the FMU's time" in _last_error(raw.loaded)


def test_deserialising_garbage_is_an_error(raw: Raw) -> None:
    state = ctypes.c_void_p()
    raw.init()
    assert raw.fmi2GetFMUstate(raw.c, ctypes.byref(state)) == fmi2OK
    size = ctypes.c_size_t()
    assert raw.fmi2SerializedFMUstateSize(raw.c, state, ctypes.byref(size)) == fmi2OK
    buf = (ctypes.c_char * size.value)()
    assert raw.fmi2SerializeFMUstate(raw.c, state, buf, size) == fmi2OK
    other = ctypes.c_void_p()
    assert raw.fmi2DeSerializeFMUstate(raw.c, buf, size.value - 1, ctypes.byref(other)) \
        == fmi2Error
    raw.fmi2Reset(raw.c)
    garbage = (ctypes.c_char * size.value)(*([7] * size.value))
    assert raw.fmi2DeSerializeFMUstate(raw.c, garbage, size, ctypes.byref(other)) == fmi2Error
    assert "not a serialised state" in _last_error(raw.loaded)
    raw.fmi2Reset(raw.c)
    assert raw.fmi2FreeFMUstate(raw.c, ctypes.byref(state)) == fmi2OK


def test_unsupported_features_answer_with_an_error(raw: Raw) -> None:
    raw.init()
    vr = (ctypes.c_uint * 1)(raw.real_vrs()[0])
    order = (ctypes.c_int * 1)(1)
    value = (ctypes.c_double * 1)(0.0)
    assert raw.fmi2SetRealInputDerivatives(raw.c, vr, 1, order, value) == fmi2Error
    assert "not supported" in _last_error(raw.loaded)
    raw.fmi2Reset(raw.c)
    assert raw.fmi2CancelStep(raw.c) == fmi2Error


# ---- Model Exchange --------------------------------------------------------------------------

@pytest.fixture
def me(loaded: LoadedFmu) -> Iterator[Raw]:
    loaded.messages.clear()
    instance = Raw(loaded, "me", model_exchange=True)
    yield instance
    instance.free()


def _states(raw: Raw) -> int:
    return raw.loaded.md.numberOfContinuousStates


def _continuous_time_mode(raw: Raw) -> None:
    raw.init()
    info = fmi2EventInfo()
    assert raw.fmi2NewDiscreteStates(raw.c, ctypes.byref(info)) == fmi2OK
    assert raw.fmi2EnterContinuousTimeMode(raw.c) == fmi2OK


def test_each_interface_refuses_the_other_s_functions(raw: Raw, me: Raw) -> None:
    raw.init()
    # fmpy declares the argument types of the Model Exchange functions for FMU2Model only
    assert raw.fmi2SetTime(ctypes.c_void_p(raw.c), ctypes.c_double(0.1)) == fmi2Error
    assert "fmi2SetTime: illegal call in state 'step mode'" in _last_error(raw.loaded)
    me.init()
    assert me.fmi2DoStep(ctypes.c_void_p(me.c), ctypes.c_double(0.0), ctypes.c_double(0.1),
                         1) == fmi2Error
    assert "fmi2DoStep: illegal call in state 'event mode'" in _last_error(me.loaded)


def test_model_exchange_call_sequence_is_checked(me: Raw) -> None:
    info = fmi2EventInfo()
    assert me.fmi2EnterEventMode(me.c) == fmi2Error
    assert "illegal call in state 'instantiated'" in _last_error(me.loaded)
    me.fmi2Reset(me.c)
    me.init()
    x = (ctypes.c_double * 8)()
    assert me.fmi2SetContinuousStates(me.c, x, _states(me)) == fmi2Error   # event mode
    assert "fmi2SetContinuousStates: illegal call in state 'event mode'" in \
        _last_error(me.loaded)
    me.fmi2Reset(me.c)
    me.init()
    assert me.fmi2NewDiscreteStates(me.c, None) == fmi2Error
    assert "eventInfo is NULL" in _last_error(me.loaded)
    me.fmi2Reset(me.c)
    _continuous_time_mode(me)
    assert me.fmi2NewDiscreteStates(me.c, ctypes.byref(info)) == fmi2Error
    me.fmi2Reset(me.c)
    _continuous_time_mode(me)
    assert me.fmi2GetContinuousStates(me.c, x, _states(me) + 1) == fmi2Error
    assert f"has {_states(me) + 1} elements" in _last_error(me.loaded)
    nz = me.loaded.md.numberOfEventIndicators
    me.fmi2Reset(me.c)
    _continuous_time_mode(me)
    z = (ctypes.c_double * (nz + 2))()
    assert me.fmi2GetEventIndicators(me.c, z, nz) == fmi2OK
    assert me.fmi2GetEventIndicators(me.c, z, nz + 1) == fmi2Error
    assert f"eventIndicators[] has {nz + 1} elements" in _last_error(me.loaded)
    if nz:
        assert me.fmi2GetEventIndicators(me.c, None, nz) == fmi2Error
        assert "eventIndicators[] is NULL" in _last_error(me.loaded)
    me.fmi2Reset(me.c)
    _continuous_time_mode(me)
    assert me.fmi2SetTime(me.c, ctypes.c_double(math.nan)) == fmi2Error
    me.fmi2Reset(me.c)
    _continuous_time_mode(me)
    assert me.fmi2SetTime(me.c, ctypes.c_double(-1.0)) == fmi2Error
    assert "before the start time" in _last_error(me.loaded)
    me.fmi2Reset(me.c)
    _continuous_time_mode(me)
    flag = ctypes.c_int()
    assert me.fmi2CompletedIntegratorStep(me.c, 1, None, ctypes.byref(flag)) == fmi2Error
    if _states(me):
        me.fmi2Reset(me.c)
        _continuous_time_mode(me)
        bad = (ctypes.c_double * _states(me))(*([math.nan] * _states(me)))
        assert me.fmi2SetContinuousStates(me.c, bad, _states(me)) == fmi2Error
        assert "fmi2SetContinuousStates: " in _last_error(me.loaded)
        assert "finite" in _last_error(me.loaded)
    me.fmi2Reset(me.c)
    _continuous_time_mode(me)
    assert me.fmi2Terminate(me.c) == fmi2OK


def test_continuous_time_mode_takes_continuous_inputs_only(me: Raw) -> None:
    _continuous_time_mode(me)
    tunable = next((v.name for v in me.loaded.md.modelVariables
                    if v.causality == "parameter" and v.variability == "tunable"
                    and v.type == "Real"), None)
    inputs = [v.name for v in me.loaded.md.modelVariables if v.causality == "input"]
    assert me.set_real(inputs[0], 0.5) == fmi2OK
    if tunable is None:
        pytest.skip("no tunable Real parameter")
    assert me.set_real(tunable, 0.5) == fmi2Error
    assert "continuous-time mode takes continuous inputs only" in _last_error(me.loaded)
    me.fmi2Reset(me.c)
    me.init()                                               # event mode: tunable is fine
    assert me.set_real(tunable, 0.5) == fmi2OK


def test_a_state_of_the_other_interface_is_refused(raw: Raw, me: Raw) -> None:
    state = ctypes.c_void_p()
    me.init()
    assert me.fmi2GetFMUstate(me.c, ctypes.byref(state)) == fmi2OK
    assert raw.fmi2SetFMUstate(raw.c, state) == fmi2Error
    assert "a state of the other interface" in _last_error(raw.loaded)
    assert me.fmi2FreeFMUstate(me.c, ctypes.byref(state)) == fmi2OK


def test_directional_derivative_references_are_checked(me: Raw) -> None:
    md = me.loaded.md
    unknown = (ctypes.c_uint * 1)(next(v.valueReference for v in md.modelVariables
                                       if v.causality == "output"))
    known = (ctypes.c_uint * 1)(next(v.valueReference for v in md.modelVariables
                                     if v.causality == "input"))
    seed, out = (ctypes.c_double * 1)(1.0), (ctypes.c_double * 1)()
    me.init()
    status = me.fmi2GetDirectionalDerivative(me.c, unknown, 1, known, 1, seed, out)
    if not md.modelExchange.providesDirectionalDerivative:
        assert status == fmi2Error and "not supported" in _last_error(me.loaded)
        return
    assert status == fmi2OK
    parameter = (ctypes.c_uint * 1)(me.loaded.vr["l1"])
    assert me.fmi2GetDirectionalDerivative(me.c, unknown, 1, parameter, 1, seed, out) \
        == fmi2Error
    assert "l1 (value reference" in _last_error(me.loaded) and "cannot be a known" in \
        _last_error(me.loaded)
    me.fmi2Reset(me.c)
    me.init()
    assert me.fmi2GetDirectionalDerivative(me.c, known, 1, known, 1, seed, out) == fmi2Error
    assert "cannot be an unknown" in _last_error(me.loaded)
    me.fmi2Reset(me.c)
    me.init()
    seed[0] = math.inf
    assert me.fmi2GetDirectionalDerivative(me.c, unknown, 1, known, 1, seed, out) == fmi2Error
    me.fmi2Reset(me.c)
    me.init()
    assert me.fmi2GetDirectionalDerivative(me.c, None, 1, known, 1, seed, out) == fmi2Error


# ---- Helicopter-specific failures ------------------------------------------------------------

@pytest.fixture
def heli_raw(fmus: dict[str, Path]) -> Iterator[Raw]:
    loaded = load(fmus["Helicopter"])
    instance = Raw(loaded, "heli")
    yield instance
    instance.free()
    loaded.close()


@pytest.mark.parametrize(("name", "value"), [("T1", 0.0), ("k2", -0.01), ("m_l", -0.2),
                                             ("l1", 0.0), ("g", math.nan)])
def test_non_physical_helicopter_parameters(heli_raw: Raw, name: str, value: float) -> None:
    assert heli_raw.set_real(name, value) == fmi2Error
    assert f"fmi2SetReal: {name} = " in _last_error(heli_raw.loaded)


def test_vanishing_azimuth_inertia_is_rejected_at_initialisation(heli_raw: Raw) -> None:
    assert heli_raw.set_real("h", 0.0) == fmi2OK       # with J_A = 0, D11 = 0 at theta = ±pi/2
    assert heli_raw.fmi2EnterInitializationMode(heli_raw.c) == fmi2OK
    assert heli_raw.fmi2ExitInitializationMode(heli_raw.c) == fmi2Error
    assert "D11(theta)" in _last_error(heli_raw.loaded)
    heli_raw.fmi2Reset(heli_raw.c)
    assert heli_raw.set_real("h", 0.0) == fmi2OK
    assert heli_raw.set_real("J_A", 1e-4) == fmi2OK
    heli_raw.init()


def test_a_step_that_would_become_non_finite_is_discarded(heli_raw: Raw) -> None:
    heli_raw.init()
    assert heli_raw.fmi2DoStep(heli_raw.c, 0.0, 0.1, 1) == fmi2OK
    before = heli_raw.get_real(list(("phi", "theta", "omega1")))[1]
    assert heli_raw.set_real("u1", 1e306) == fmi2OK     # finite, but the rotor speed overflows
    assert heli_raw.fmi2DoStep(heli_raw.c, 0.1, 0.1, 1) == DISCARD
    assert "failed" in heli_raw.loaded.messages[-1][2]
    status, after = heli_raw.get_real(["phi", "theta", "omega1"])
    assert status == fmi2OK and after == before         # the last good state stays
    last = ctypes.c_double()
    assert heli_raw.fmi2GetRealStatus(heli_raw.c, 2, ctypes.byref(last)) == fmi2OK
    assert last.value == pytest.approx(0.1)
    assert heli_raw.fmi2DoStep(heli_raw.c, 0.1, 0.1, 1) == fmi2Error   # step failed state


# ---- random call sequences -----------------------------------------------------------------

_CALLS = st.sampled_from(["setup", "enter", "exit", "step", "step_bad", "set", "get",
                          "get_state", "set_state", "terminate", "reset", "logging"])
_VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.floats(-20, 20), st.just(0.0))


@pytest.mark.parametrize("model", MODELS)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(calls=st.lists(st.tuples(_CALLS, st.integers(0, 60), _VALUES), max_size=40))
def test_random_call_sequences_never_crash(fmus: dict[str, Path], model: str,
                                           calls: list[tuple[str, int, float]]) -> None:
    """Any sequence of calls returns a valid status; after fmi2Reset the instance simulates
    exactly like a fresh one."""
    loaded = _cached(fmus, model)
    inst = Raw(loaded, "random", logging_on=False)
    state = ctypes.c_void_p()
    t = 0.0
    try:
        for call, vr, value in calls:
            status = _do(inst, call, vr, value, t, state)
            assert status in (0, 1, 2, 3)
            if call == "step" and status == fmi2OK:
                t += 0.05
            if call in ("reset", "setup"):
                t = 0.0
        assert inst.fmi2FreeFMUstate(inst.c, ctypes.byref(state)) in (fmi2OK, fmi2Error)
        inst.fmi2Reset(inst.c)
        assert _trajectory(inst) == _trajectory_of_fresh(loaded)
    finally:
        inst.free()


_LOADED: dict[str, LoadedFmu] = {}


def _cached(fmus: dict[str, Path], model: str) -> LoadedFmu:
    if model not in _LOADED:
        _LOADED[model] = load(fmus[model])
    return _LOADED[model]


def _do(inst: Raw, call: str, vr: int, value: float, t: float, state: ctypes.c_void_p) -> int:
    c = inst.c
    vrs = (ctypes.c_uint * 1)(vr)
    if call == "setup":
        return inst.fmi2SetupExperiment(c, 1, 1e-8, 0.0, 0, 0.0)
    if call == "enter":
        return inst.fmi2EnterInitializationMode(c)
    if call == "exit":
        return inst.fmi2ExitInitializationMode(c)
    if call == "step":
        return inst.fmi2DoStep(c, t, 0.05, 1)
    if call == "step_bad":
        return inst.fmi2DoStep(c, value, value, 1)
    if call == "set":
        return inst.fmi2SetReal(c, vrs, 1, (ctypes.c_double * 1)(value))
    if call == "get":
        return inst.fmi2GetReal(c, vrs, 1, (ctypes.c_double * 1)())
    if call == "get_state":
        return inst.fmi2GetFMUstate(c, ctypes.byref(state))
    if call == "set_state":
        return inst.fmi2SetFMUstate(c, state) if state.value else fmi2OK
    if call == "terminate":
        return inst.fmi2Terminate(c)
    if call == "reset":
        return inst.fmi2Reset(c)
    return inst.fmi2SetDebugLogging(c, 1, 0, None)


def _trajectory(inst: Raw) -> list[float]:
    inst.init()
    outputs = [v.name for v in inst.loaded.md.modelVariables
               if v.causality == "output" and v.type == "Real"]
    for name in (v.name for v in inst.loaded.md.modelVariables if v.causality == "input"):
        assert inst.set_real(name, 0.3) == fmi2OK
    values: list[float] = []
    for k in range(10):
        assert inst.fmi2DoStep(inst.c, k * 0.05, 0.05, 1) == fmi2OK
        values += inst.get_real(outputs)[1]
    return values


_FRESH: dict[str, list[float]] = {}


def _trajectory_of_fresh(loaded: LoadedFmu) -> list[float]:
    key = str(loaded.path)
    if key not in _FRESH:
        fresh = Raw(loaded, "fresh", logging_on=False)
        try:
            _FRESH[key] = _trajectory(fresh)
        finally:
            fresh.free()
    return _FRESH[key]


_ME_CALLS = st.sampled_from(["setup", "enter", "exit", "event_mode", "new_states",
                             "continuous", "time", "states", "derivatives", "indicators",
                             "completed", "set", "get", "directional", "get_state",
                             "set_state", "terminate", "reset"])


@pytest.mark.parametrize("model", MODELS)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(calls=st.lists(st.tuples(_ME_CALLS, st.integers(0, 60), _VALUES), max_size=40))
def test_random_model_exchange_call_sequences_never_crash(
        fmus: dict[str, Path], model: str, calls: list[tuple[str, int, float]]) -> None:
    """The same for a Model Exchange instance and its functions; after fmi2Reset it runs
    exactly like a fresh one."""
    loaded = _cached(fmus, model)
    inst = Raw(loaded, "random-me", logging_on=False, model_exchange=True)
    state = ctypes.c_void_p()
    try:
        for call, vr, value in calls:
            assert _do_me(inst, call, vr, value, state) in (0, 1, 2, 3)
        assert inst.fmi2FreeFMUstate(inst.c, ctypes.byref(state)) in (fmi2OK, fmi2Error)
        inst.fmi2Reset(inst.c)
        assert _me_trajectory(inst) == _me_trajectory_of_fresh(loaded)
    finally:
        inst.free()


def _do_me(inst: Raw, call: str, vr: int, value: float, state: ctypes.c_void_p) -> int:
    c = inst.c
    n = inst.loaded.md.numberOfContinuousStates
    if call == "event_mode":
        return inst.fmi2EnterEventMode(c)
    if call == "new_states":
        info = fmi2EventInfo()
        return inst.fmi2NewDiscreteStates(c, ctypes.byref(info) if vr % 5 else None)
    if call == "continuous":
        return inst.fmi2EnterContinuousTimeMode(c)
    if call == "time":
        return inst.fmi2SetTime(c, ctypes.c_double(value))
    if call == "states":
        x = (ctypes.c_double * (n + 2))(*([value] * (n + 2)))
        return inst.fmi2SetContinuousStates(c, x, n if vr % 4 else vr % 3)
    if call == "derivatives":
        dx = (ctypes.c_double * (n + 2))()
        return inst.fmi2GetDerivatives(c, dx, n if vr % 4 else vr % 3)
    if call == "indicators":
        nz = inst.loaded.md.numberOfEventIndicators
        z = (ctypes.c_double * (nz + 2))()
        return inst.fmi2GetEventIndicators(c, z if vr % 5 else None, nz if vr % 4 else vr % 3)
    if call == "completed":
        enter, stop = ctypes.c_int(), ctypes.c_int()
        return inst.fmi2CompletedIntegratorStep(c, 1, ctypes.byref(enter), ctypes.byref(stop))
    if call == "directional":
        vrs = (ctypes.c_uint * 2)(vr, vr // 2)
        seed, out = (ctypes.c_double * 2)(value, 1.0), (ctypes.c_double * 2)()
        return inst.fmi2GetDirectionalDerivative(c, vrs, 1 + vr % 2, vrs, 2, seed, out)
    return _do(inst, call, vr, value, 0.0, state)


def _me_trajectory(inst: Raw) -> list[float]:
    """Initialise, 10 explicit Euler steps of 0.05 s with the time events the FMU asks for;
    the outputs after each step."""
    n = inst.loaded.md.numberOfContinuousStates
    info = fmi2EventInfo()
    inst.init()
    outputs = [v.name for v in inst.loaded.md.modelVariables
               if v.causality == "output" and v.type == "Real"]
    for name in (v.name for v in inst.loaded.md.modelVariables if v.causality == "input"):
        assert inst.set_real(name, 0.3) == fmi2OK
    assert inst.fmi2NewDiscreteStates(inst.c, ctypes.byref(info)) == fmi2OK
    assert inst.fmi2EnterContinuousTimeMode(inst.c) == fmi2OK
    x, dx = (ctypes.c_double * (n + 1))(), (ctypes.c_double * (n + 1))()
    values: list[float] = []
    t = 0.0
    for _ in range(10):
        h = 0.05
        if info.nextEventTimeDefined and info.nextEventTime < t + h:
            h = info.nextEventTime - t
        assert inst.fmi2GetContinuousStates(inst.c, x, n) == fmi2OK
        assert inst.fmi2GetDerivatives(inst.c, dx, n) == fmi2OK
        t += h
        assert inst.fmi2SetTime(inst.c, ctypes.c_double(t)) == fmi2OK
        for i in range(n):
            x[i] += h * dx[i]
        assert inst.fmi2SetContinuousStates(inst.c, x, n) == fmi2OK
        if info.nextEventTimeDefined and t >= info.nextEventTime:
            assert inst.fmi2EnterEventMode(inst.c) == fmi2OK
            assert inst.fmi2NewDiscreteStates(inst.c, ctypes.byref(info)) == fmi2OK
            assert inst.fmi2EnterContinuousTimeMode(inst.c) == fmi2OK
        values += inst.get_real(outputs)[1]
    return values


_FRESH_ME: dict[str, list[float]] = {}


def _me_trajectory_of_fresh(loaded: LoadedFmu) -> list[float]:
    key = str(loaded.path)
    if key not in _FRESH_ME:
        fresh = Raw(loaded, "fresh-me", logging_on=False, model_exchange=True)
        try:
            _FRESH_ME[key] = _me_trajectory(fresh)
        finally:
            fresh.free()
    return _FRESH_ME[key]


# ---- random call sequences on the FMI 3.0 layer ------------------------------------------------

_CALLS3 = st.sampled_from([
    "enter", "exit", "step", "step_bad", "set", "get", "set_int", "set_enum", "get_state",
    "set_state", "serialize", "terminate", "reset", "logging", "event_mode", "update",
    "step_mode", "continuous", "time", "states", "derivatives", "directional", "adjoint",
    "unsupported"])
_LOADED3: dict[str, Loaded3] = {}
_FRESH3: dict[tuple[str, str], list[float]] = {}


def _cached3(fmus3: dict[str, Path], model: str) -> Loaded3:
    if model not in _LOADED3:
        _LOADED3[model] = load3(fmus3[model])
    return _LOADED3[model]


def _instance3(loaded3: Loaded3, interface: str) -> FMU3Slave | FMU3Model:
    if interface == "me":
        return loaded3.model("random-me", logging_on=False)
    return loaded3.slave("random-cs", event_mode=interface == "cs-events",
                         early_return=interface == "cs-events", logging_on=False)


def _do3(fmu: FMU3Slave | FMU3Model, loaded3: Loaded3, call: str, vr: int, value: float,
         state: ctypes.c_void_p) -> int:
    dll, c = fmu.dll, fmu.component
    n = loaded3.md.numberOfContinuousStates
    vrs = (ctypes.c_uint32 * 2)(vr, vr // 2)
    flags = [ctypes.c_bool() for _ in range(5)]
    real = ctypes.c_double()
    if call == "enter":
        return dll.fmi3EnterInitializationMode(c, vr % 2 == 0, 1e-8, 0.0, vr % 3 == 0, 1.0)
    if call == "exit":
        return dll.fmi3ExitInitializationMode(c)
    if call in ("step", "step_bad"):
        t, h = (real.value, 0.05) if call == "step" else (value, value)
        if call == "step":
            dll.fmi3GetFloat64(c, (ctypes.c_uint32 * 1)(0), 1, ctypes.byref(real), 1)
            t = real.value
        return dll.fmi3DoStep(c, t, h, True, *map(ctypes.byref, flags[:3]), ctypes.byref(real))
    if call == "set":
        return dll.fmi3SetFloat64(c, vrs, 1, (ctypes.c_double * 1)(value), 1 + vr % 5 // 4)
    if call == "get":
        return dll.fmi3GetFloat64(c, vrs, 1 + vr % 2, (ctypes.c_double * 2)(), 1 + vr % 2)
    if call == "set_int":
        return dll.fmi3SetInt32(c, vrs, 1, (ctypes.c_int32 * 1)(vr - 30), 1)
    if call == "set_enum":
        return dll.fmi3SetInt64(c, vrs, 1, (ctypes.c_int64 * 1)(vr % 3), 1)
    if call == "get_state":
        return dll.fmi3GetFMUState(c, ctypes.byref(state))
    if call == "set_state":
        return dll.fmi3SetFMUState(c, state) if state.value else 0
    if call == "serialize":
        size = ctypes.c_size_t()
        if not state.value or dll.fmi3SerializedFMUStateSize(c, state, ctypes.byref(size)):
            return 0
        buf = (ctypes.c_uint8 * size.value)()
        status = dll.fmi3SerializeFMUState(c, state, buf, size.value)
        other = ctypes.c_void_p()
        if status == 0 and dll.fmi3DeserializeFMUState(c, buf, size.value - vr % 2,
                                                       ctypes.byref(other)) == 0:
            dll.fmi3FreeFMUState(c, ctypes.byref(other))
        return status
    if call == "terminate":
        return dll.fmi3Terminate(c)
    if call == "reset":
        return dll.fmi3Reset(c)
    if call == "logging":
        return dll.fmi3SetDebugLogging(c, vr % 2 == 0, 0, None)
    if call == "event_mode":
        return dll.fmi3EnterEventMode(c)
    if call == "update":
        return dll.fmi3UpdateDiscreteStates(c, *map(ctypes.byref, flags),
                                            ctypes.byref(real) if vr % 5 else None)
    if call == "step_mode":
        return dll.fmi3EnterStepMode(c)
    if call == "continuous":
        return dll.fmi3EnterContinuousTimeMode(c)
    if call == "time":
        return dll.fmi3SetTime(c, value)
    if call == "states":
        x = (ctypes.c_double * (n + 2))(*([value] * (n + 2)))
        return dll.fmi3SetContinuousStates(c, x, n if vr % 4 else vr % 3)
    if call == "derivatives":
        dx = (ctypes.c_double * (n + 2))()
        return dll.fmi3GetContinuousStateDerivatives(c, dx, n if vr % 4 else vr % 3)
    if call in ("directional", "adjoint"):
        seed, out = (ctypes.c_double * 2)(value, 1.0), (ctypes.c_double * 2)()
        nu = 1 + vr % 2
        function = dll.fmi3GetDirectionalDerivative if call == "directional" \
            else dll.fmi3GetAdjointDerivative
        return function(c, vrs, nu, vrs, 2, seed, 2 if call == "directional" else nu, out,
                        nu if call == "directional" else 2)
    return dll.fmi3EnterConfigurationMode(c)


def _trajectory3(fmu: FMU3Slave | FMU3Model, loaded3: Loaded3, interface: str) -> list[float]:
    """Initialise, set the inputs to 0.3, ten steps of 0.05 s (Co-Simulation; with event
    mode the events it asks for; Model Exchange: explicit Euler with the time events); the
    Float64 outputs after each step."""
    outputs = [v.valueReference for v in loaded3.md.modelVariables
               if v.causality == "output" and v.type == "Float64"]
    inputs = [v.name for v in loaded3.md.modelVariables if v.causality == "input"]
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    for name in inputs:
        loaded3.put(fmu, name, 0.3)
    values: list[float] = []
    next_event = math.inf
    if interface != "cs":
        *_, defined, next_time = fmu.updateDiscreteStates()
        next_event = next_time if defined else math.inf
        if interface == "me":
            fmu.enterContinuousTimeMode()
        else:
            fmu.enterStepMode()
    n = loaded3.md.numberOfContinuousStates
    x, dx = (ctypes.c_double * (n + 1))(), (ctypes.c_double * (n + 1))()
    t = 0.0
    for k in range(10):
        target = (k + 1) * 0.05
        while t < target - 1e-12:
            if interface == "me":
                h = min(target, next_event) - t
                fmu.getContinuousStates(x, n)
                fmu.getContinuousStateDerivatives(dx, n)
                for i in range(n):
                    x[i] += h * dx[i]
                t += h
                fmu.setTime(t)
                fmu.setContinuousStates(x, n)
                event = t >= next_event - 1e-12
            else:
                event, _, _, t = fmu.doStep(currentCommunicationPoint=t,
                                            communicationStepSize=target - t)
            if event:
                fmu.enterEventMode()
                *_, defined, next_time = fmu.updateDiscreteStates()
                next_event = next_time if defined else math.inf
                if interface == "me":
                    fmu.enterContinuousTimeMode()
                else:
                    fmu.enterStepMode()
        values += fmu.getFloat64(outputs)
    return values


@pytest.mark.parametrize("interface", ["cs", "cs-events", "me"])
@pytest.mark.parametrize("model", MODELS)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(calls=st.lists(st.tuples(_CALLS3, st.integers(0, 60), _VALUES), max_size=40))
def test_random_fmi3_call_sequences_never_crash(fmus3: dict[str, Path], model: str,
                                                interface: str,
                                                calls: list[tuple[str, int, float]]) -> None:
    """Any sequence of FMI 3.0 calls (either interface's, event and step mode, FMU states,
    derivatives, unsupported ones) returns a valid status; after fmi3Reset the instance
    simulates exactly like a fresh one."""
    loaded3 = _cached3(fmus3, model)
    if interface == "cs-events" and not loaded3.md.coSimulation.hasEventMode:
        pytest.skip(f"{model} has no event mode (it refuses eventModeUsed)")
    fmu = _instance3(loaded3, interface)
    state = ctypes.c_void_p()
    try:
        for call, vr, value in calls:
            assert _do3(fmu, loaded3, call, vr, value, state) in (0, 1, 2, 3)
        assert fmu.dll.fmi3FreeFMUState(fmu.component, ctypes.byref(state)) in (0, 3)
        assert fmu.dll.fmi3Reset(fmu.component) == 0
        key = (model, interface)
        if key not in _FRESH3:
            fresh = _instance3(loaded3, interface)
            try:
                _FRESH3[key] = _trajectory3(fresh, loaded3, interface)
            finally:
                fresh.freeInstance()
        assert _trajectory3(fmu, loaded3, interface) == _FRESH3[key]
    finally:
        fmu.freeInstance()


# ---- sanitizers ----------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.skipif(platform != "linux64" or shutil.which("cc") is None,
                    reason="needs a Linux C compiler with the sanitizer runtimes")
@pytest.mark.parametrize("model", MODELS)
def test_c_is_clean_under_address_and_undefined_behaviour_sanitizers(
        fmus: dict[str, Path], model: str, tmp_path: Path) -> None:
    """The FMU's own sources plus tests/c/fmu_driver.c (a normal run of each interface,
    misuse, corrupt serialised states, 200000 random calls on a co-simulation and a
    model-exchange instance) under ASan + UBSan."""
    subprocess.run(["unzip", "-q", str(fmus[model]), "sources/*", "-d", str(tmp_path)],
                   check=True)
    sources = tmp_path / "sources"
    assert_clean_under_sanitizers(sources, tmp_path, ("1", "2"))


@pytest.mark.slow
@pytest.mark.skipif(platform != "linux64" or shutil.which("cc") is None,
                    reason="needs a Linux C compiler with the sanitizer runtimes")
@pytest.mark.parametrize("model", MODELS)
def test_fmi3_layer_is_clean_under_address_and_undefined_behaviour_sanitizers(
        fmus3: dict[str, Path], model: str, tmp_path: Path) -> None:
    """The FMI 3.0 FMU's own sources plus tests/c/fmu3_driver.c (normal runs of
    Co-Simulation without and with event mode and of Model Exchange, misuse, corrupt
    serialised states, 200000 random calls over three instances) under ASan + UBSan."""
    subprocess.run(["unzip", "-q", str(fmus3[model]), "sources/*", "-d", str(tmp_path)],
                   check=True)
    assert_clean_under_sanitizers(tmp_path / "sources", tmp_path, ("1", "2"), "fmu3_driver.c")
