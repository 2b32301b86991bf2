"""The thin dispatch between an FMU file and its version module: extraction (``extract``,
the one place an FMU is unpacked: checked by fmi/archive.py, its library by fmi/binary.py
against what the version module needs), and the instances of a model, made by the module of
its FMI version (``open_instance``, ``open_point``; orchestrate.fmi.v2 for FMI 2.0, v3 for
3.0).
"""

from __future__ import annotations

import importlib
import shutil
import tempfile
from pathlib import Path
from types import ModuleType

from orchestrate.fmi import archive, binary
from orchestrate.fmi.description import FmuModel
from orchestrate.fmi.instance import Instance, PointInstance, PointLog

_MODULES = {"2.0": "orchestrate.fmi.v2", "3.0": "orchestrate.fmi.v3"}
_POINTS = {"2.0": "orchestrate.fmi.v2", "3.0": "orchestrate.fmi.v3_point"}


def version_module(model: FmuModel) -> ModuleType:
    """The module that runs the model's FMI version (imported when first needed)."""
    return importlib.import_module(_MODULES[model.fmi_version])


def call_name(model: FmuModel, function: str) -> str:
    """The C name of a call of the model's FMI version ("DoStep" -> "fmi2DoStep")."""
    name: str = version_module(model).call_name(function)
    return name


def extract(model: FmuModel) -> Path:
    """Unpack what a run needs of the FMU (model description, the binary for this platform,
    resources) into a new temporary folder, checked (fmi/archive.py), and check its library
    before it is loaded (fmi/binary.py): a UserError naming the FMU otherwise."""
    module = version_module(model)
    platform_folder: str = module.PLATFORM_FOLDER
    folder = Path(tempfile.mkdtemp(prefix="orchestrate-fmu-"))
    needed = ("modelDescription.xml", f"binaries/{platform_folder}/", "resources/")
    try:
        archive.extract(model.path, folder, "FMU", lambda name: name.startswith(needed))
        cosimulation = model.co_simulation is not None
        binary.check_library(model.path, folder, model.model_identifier, platform_folder,
                             module.required_functions(cosimulation), module.API,
                             cosimulation)
    except BaseException:
        remove_extracted(folder)
        raise
    return folder


def remove_extracted(folder: Path) -> None:
    shutil.rmtree(folder, ignore_errors=True)


def open_instance(model: FmuModel, name: str, unzip_dir: Path) -> Instance:
    """A co-simulation instance of the model (instantiated, logging on); FmuFailure when the
    FMU does not instantiate."""
    instance: Instance = version_module(model).Slave(model, name, unzip_dir)
    return instance


def points_module(model: FmuModel) -> ModuleType:
    """The module that makes the model's instances at operating points (imported when first
    needed): orchestrate.fmi.v2 for FMI 2.0, orchestrate.fmi.v3_point for FMI 3.0."""
    return importlib.import_module(_POINTS[model.fmi_version])


def has_points(model: FmuModel) -> bool:
    """Does the model's version make instances at operating points (trim, linearize)?"""
    return hasattr(points_module(model), "Point")


def has_native_points(model: FmuModel) -> bool:
    """Do the model's instances at points offer compiled access (``PointInstance.native``,
    which orchestrate.estimate's sensitivities need)?"""
    point = getattr(points_module(model), "Point", None)
    return point is not None and point.native is not PointInstance.native


def open_point(model: FmuModel, unzip_dir: Path, name: str, model_exchange: bool,
               log: PointLog) -> PointInstance:
    """An instance for evaluations at points (Model Exchange or Co-Simulation); raises
    when the FMU does not instantiate (log.last_problem says why)."""
    point: PointInstance = points_module(model).Point(model, unzip_dir, name,
                                                      model_exchange, log)
    return point
