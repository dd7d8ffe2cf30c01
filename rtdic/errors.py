"""Errors raised by rtdic: one base class, subclasses that carry the offending data."""

from __future__ import annotations

import reprlib
from collections.abc import Sequence

MAX_SHOWN = 80
"""Characters of a value that an error message shows (a 5 MB string is cut, not embedded)."""


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 3, 8, 8, 8
_REPR.maxstring = _REPR.maxother = _REPR.maxlong = MAX_SHOWN


def shown(value: object) -> str:
    """``repr(value)`` cut to :data:`MAX_SHOWN` characters, for error messages.

    The cost is bounded too: long strings and containers are abbreviated before they are
    formatted (:mod:`reprlib`), so a 5 MB value is never rendered whole.
    """
    text = _REPR.repr(value)
    return text if len(text) <= MAX_SHOWN else text[: MAX_SHOWN - 3] + "..."


MAX_MESSAGE = 2000
"""Characters of an error message at most (a safety net: values are cut by :func:`shown`)."""


class RtdicError(Exception):
    """Base class of every error rtdic raises on purpose.

    Its message is at most :data:`MAX_MESSAGE` characters, whatever it was built from.
    """

    def __str__(self) -> str:
        text = super().__str__()
        if len(text) <= MAX_MESSAGE:
            return text
        tail = f"... [{len(text)} characters, cut]"
        return text[:MAX_MESSAGE - len(tail)] + tail


class UrdfError(RtdicError, ValueError):
    """A URDF file is missing, malformed or physically invalid.

    Attributes:
        path: the file concerned.
        reason: what is wrong with it, in words a user can act on.
    """

    def __init__(self, path: str, reason: str):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


class FrameError(RtdicError, ValueError):
    """An end-effector frame that the model does not have.

    Attributes:
        frame: the name asked for (``""`` when none was given).
        available: the frame names the model has.
        reason: what is wrong, when it is not simply an unknown name.
    """

    def __init__(self, frame: str, available: Sequence[str], reason: str | None = None):
        self.frame = frame
        self.available = list(available)
        self.reason = reason or f"unknown end-effector frame {shown(frame)}"
        super().__init__(f"{self.reason}; the model has: {', '.join(self.available)}")


class TaskSpaceError(RtdicError, ValueError):
    """A task-space specification that rtdic cannot interpret."""


class DimensionError(RtdicError, ValueError):
    """An array with the wrong shape.

    Attributes:
        name: the argument concerned.
        expected: the expected shape.
        actual: the shape received.
    """

    def __init__(self, name: str, expected: tuple[int, ...], actual: tuple[int, ...]):
        self.name = name
        self.expected = tuple(expected)
        self.actual = tuple(actual)
        super().__init__(f"{name} must have shape {self.expected}, got {self.actual}")


class SingularityError(RtdicError, ArithmeticError):
    """The task Jacobian is (numerically) rank deficient at the requested state.

    Attributes:
        condition: condition number of ``J M⁻¹ Jᵀ`` at that state.
        limit: the largest condition number accepted.
    """

    def __init__(self, condition: float, limit: float):
        self.condition = float(condition)
        self.limit = float(limit)
        super().__init__(
            f"task Jacobian is singular: cond(J M^-1 J^T) = {self.condition:.3g} exceeds "
            f"{self.limit:.3g}; the Cartesian model is undefined here (move away from the "
            f"singular configuration or raise cond_limit)"
        )


class NumericalError(RtdicError, ArithmeticError):
    """A computation on finite inputs overflowed (the inputs are physically absurd)."""


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM in ``rtdic run``) stopped a run; what was computed comes with it.

    A :class:`KeyboardInterrupt`, so that code unaware of it stops as on any Ctrl-C.

    Attributes:
        partial: what had been computed: a :class:`~rtdic.sim.loop.RunLog` truncated at the
            last complete sample (from ``simulate``) or the
            :class:`~rtdic.experiments.output.results.Results` of the finished controllers and
            the interrupted one (from ``Experiment.run``).
    """

    def __init__(self, partial: object):
        super().__init__("interrupted")
        self.partial = partial


class StopRun(RtdicError):
    """A controller ended its run early on purpose; not a divergence.

    A completed safety stop, or a robot session that ended.

    Attributes:
        record: what the stop reports (for the summary), e.g. the safety layer's trip.
    """

    def __init__(self, message: str, record: object = None):
        super().__init__(message)
        self.record = record


class RobotIOError(RtdicError):
    """Talking to a robot failed: no answer to the handshake, a closed session, a bad address."""


class ParameterError(RtdicError, ValueError):
    """A controller, environment or simulation parameter outside its valid range."""


class ConfigError(RtdicError, ValueError):
    """An experiment file with a wrong key, type, shape or value.

    Attributes:
        key: dotted path of the offending key (``controllers[0].gamma1``).
        message: what is wrong.
    """

    def __init__(self, key: str, message: str):
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}" if key else message)


class BackendError(RtdicError, ValueError):
    """A backend that cannot run what was asked of it, with the reason.

    For example ``"compiled"`` for a joint type the compiled plant does not model.
    """
