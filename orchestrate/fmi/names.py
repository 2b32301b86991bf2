"""The version-free names the master works with: the status of a call, the state of an
instance (as the master tracks it), the variable types, and the failure of a call.

``Status`` has the values of the FMI status codes (the same in FMI 2.0 and 3.0: OK, Warning,
Discard, Error, Fatal; Pending only in 2.0); a call failed when its status is worse than
Warning. ``SlaveState`` is the part of the co-simulation state machine that decides which
calls the master may still make on an instance. The C names of the calls (``FmuFailure.
function``) come from the version module that made them (orchestrate.fmi.v2).
"""

from __future__ import annotations

from enum import Enum, IntEnum

REAL, INTEGER, BOOLEAN, STRING = "Real", "Integer", "Boolean", "String"
ENUMERATION = "Enumeration"
WIDE = ("UInt32", "Int64", "UInt64")
"""The FMI 3.0 integer types wider than the Integer bus (int32): they keep their names as
variable types and travel on a bus of their own (int64, a UInt64 as its 64 bits)."""


class Status(IntEnum):
    """The status code of an FMI call."""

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
(the master never steps asynchronously, so Pending is no valid answer)."""


def failed(status: int) -> bool:
    return status > FAILED_ABOVE


def as_status(status: int) -> Status | int:
    """The Status of a code an FMU returned (the bare code when it is no status)."""
    try:
        return Status(status)
    except ValueError:
        return status


def status_name(status: int) -> str:
    """The standard's name of a status, or 'status N' for a value that is none."""
    try:
        return Status(status).label
    except ValueError:
        return f"status {status}"


class SlaveState(Enum):
    """Where an instance is in its life cycle, as far as the master's calls go."""

    CREATED = "created"                  # library loaded, Instantiate not yet returned
    INSTANTIATED = "instantiated"        # after Instantiate or Reset
    INITIALIZATION = "initialization"    # EnterInitializationMode
    STEPPING = "stepping"                # ExitInitializationMode: initialised, stepping
    DISCARDED = "discarded"              # a call returned Discard: terminate still allowed
    ERROR = "error"                      # a call returned Error: reset or free only
    FATAL = "fatal"                      # a call returned Fatal: only the library is unloaded
    TERMINATED = "terminated"            # Terminate
    FREED = "freed"                      # FreeInstance (or the library unloaded)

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
            text += (f"; asynchronous steps are not supported: orchestrate calls {self.function} "
                     "synchronously (canRunAsynchronuously is not used) and does not wait "
                     "for a pending step")
        return text + (f"; {self.note}" if self.note else "")
