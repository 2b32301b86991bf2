"""FMI 2.0 names the master works with: the status of a call, the state of a slave (an
instance, as the master tracks it), and the variable types.

``Status`` mirrors ``fmi2Status`` (fmi2FunctionTypes.h); a call failed when its status is
worse than Warning. ``SlaveState`` is the part of the FMI 2.0 co-simulation state machine
(FMI 2.0, 4.2.4) that decides which calls the master may still make on an instance.
"""

from __future__ import annotations

from enum import Enum, IntEnum

REAL, INTEGER, BOOLEAN, STRING = "Real", "Integer", "Boolean", "String"


class Status(IntEnum):
    """fmi2Status."""

    OK = 0
    WARNING = 1
    DISCARD = 2
    ERROR = 3
    FATAL = 4
    PENDING = 5

    @property
    def label(self) -> str:
        """The name the standard uses: OK, Warning, Discard, Error, Fatal, Pending."""
        return "OK" if self is Status.OK else self.name.capitalize()


FAILED_ABOVE = Status.WARNING
"""A call failed when its status is greater than this: Discard, Error, Fatal, and Pending
(the master never runs fmi2DoStep asynchronously, so Pending is no valid answer)."""


def failed(status: int) -> bool:
    return status > FAILED_ABOVE


def as_status(status: int) -> Status | int:
    """The Status of a code an FMU returned (the bare code when it is none of fmi2Status)."""
    try:
        return Status(status)
    except ValueError:
        return status


def status_name(status: int) -> str:
    """The standard's name of a status, or 'status N' for a value outside fmi2Status."""
    try:
        return Status(status).label
    except ValueError:
        return f"status {status}"


class SlaveState(Enum):
    """Where an instance is in its life cycle, as far as the master's calls go."""

    CREATED = "created"                  # FMU2Slave made, fmi2Instantiate not yet returned
    INSTANTIATED = "instantiated"        # after fmi2Instantiate or fmi2Reset
    INITIALIZATION = "initialization"    # fmi2EnterInitializationMode
    STEPPING = "stepping"                # fmi2ExitInitializationMode: slaveInitialized
    DISCARDED = "discarded"              # a call returned Discard: terminate still allowed
    ERROR = "error"                      # a call returned Error: reset or free only
    FATAL = "fatal"                      # a call returned Fatal: only the library is unloaded
    TERMINATED = "terminated"            # fmi2Terminate
    FREED = "freed"                      # fmi2FreeInstance (or the library unloaded)

    @classmethod
    def after(cls, status: int) -> SlaveState | None:
        """The state a failed call leaves the instance in (None: the call did not fail)."""
        if status >= Status.FATAL:
            return cls.FATAL
        if status == Status.ERROR:
            return cls.ERROR
        if status == Status.DISCARD:
            return cls.DISCARDED
        return None


PENDING = Status.PENDING


class FmuFailure(Exception):
    """An FMU returned Discard, Error, Fatal or Pending (or could not be instantiated).
    note: what the master made of it (e.g. why a discarded step was not retried)."""

    def __init__(self, instance: str, function: str, status: int, time: float,
                 log_line: str | None, note: str | None = None):
        self.instance = instance
        self.function = function
        self.status = status
        self.time = time
        self.log_line = log_line
        self.note = note
        super().__init__(str(self))

    def __str__(self) -> str:
        said = (f"; the FMU said: {self.log_line}" if self.log_line
                else "; the FMU logged no message")
        text = (f"{self.instance}: {self.function} at t = {self.time!r} returned "
                f"{status_name(self.status)}{said}")
        if self.status == PENDING:
            text += ("; asynchronous steps are not supported: orchestrate calls fmi2DoStep "
                     "synchronously (canRunAsynchronuously is not used) and does not wait "
                     "for a pending step")
        return text + (f"; {self.note}" if self.note else "")
