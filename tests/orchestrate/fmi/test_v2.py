"""orchestrate.fmi.v2 relies on two FMU2Slave attributes fmpy does not document (``dll`` and
``component``) and on fmpy's native logger proxy; these tests pin that behaviour to the
installed fmpy so that an upgrade that changes it fails here, not deep inside a run."""

from __future__ import annotations

import ctypes
import logging
from pathlib import Path

import fmpy
import pytest
from fmpy.fmi2 import FMU2Slave

from orchestrate.fmi.description import read_model
from orchestrate.fmi.fmu_io import extract, open_instance, remove_extracted
from orchestrate.fmi.names import REAL
from orchestrate.fmi.v2 import Slave
from tests.data.orchestrate import helpers


@pytest.fixture(scope="session")
def probe_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_probe(tmp_path_factory.mktemp("probe"))


def test_fmpy_version_this_was_pinned_with() -> None:
    major, minor, *_ = (int(x) for x in fmpy.__version__.split(".")[:3])
    assert (major, minor) == (0, 3), f"re-check orchestrate.fmi.v2 against fmpy {fmpy.__version__}"


def test_fmu2slave_exposes_its_library_and_component(probe_fmu: Path) -> None:
    model = read_model(probe_fmu)
    folder = extract(model)
    try:
        fmu = FMU2Slave(guid=model.guid, unzipDirectory=str(folder),
                        modelIdentifier=model.model_identifier, instanceName="p")
        fmu.instantiate()
        assert isinstance(fmu.dll, ctypes.CDLL)
        assert isinstance(fmu.component, int) and fmu.component != 0
        mine = fmu.dll["fmi2GetReal"]
        theirs = fmu.dll.fmi2GetReal
        assert mine is not theirs                 # a fresh function object per __getitem__
        mine.argtypes = None
        assert theirs.argtypes is not None        # fmpy's own stays as it was
        fmu.freeInstance()
    finally:
        remove_extracted(folder)


def test_raw_calls_and_log_forwarding(probe_fmu: Path, caplog: pytest.LogCaptureFixture
                                      ) -> None:
    model = read_model(probe_fmu)
    folder = extract(model)
    slave = open_instance(model, "p1", folder)
    assert isinstance(slave, Slave)
    try:
        slave.setup(None, 0.0, 1.0)
        slave.set_values([(model.variables["label"], "50% #1"),
                          (model.variables["gain"], 2.0)], 0.0)
        slave.enter_initialization(0.0)
        with caplog.at_level(logging.INFO, logger="orchestrate.fmu"):
            slave.exit_initialization(0.0)
        # the proxy formatted the printf-style message; the instance name is attached
        assert "[p1] logEvents: label = 50% #1" in caplog.text
        vr = (ctypes.c_uint * 2)(1, 2)
        values = (ctypes.c_double * 2)(0.5, 0.0)
        n = ctypes.c_size_t(1)
        assert slave.raw.set[REAL].function(slave.component, vr, n, values) == 0
        assert slave.raw.get[REAL].function(slave.component, vr, ctypes.c_size_t(2), values) == 0
        assert list(values) == [0.5, 1.0]
        assert (slave.raw.set[REAL].name, slave.raw.do_step.name) == ("fmi2SetReal",
                                                                      "fmi2DoStep")
        status = slave.raw.do_step.function(slave.component, ctypes.c_double(0.0),
                                            ctypes.c_double(0.1), ctypes.c_int(1))
        assert status == 0
        status = slave.raw.do_step.function(slave.component, ctypes.c_double(0.5),
                                            ctypes.c_double(0.1), ctypes.c_int(1))
        assert status == 3 and "bad communication point" in (slave.log.last_problem or "")
    finally:
        slave.free()
        remove_extracted(folder)
