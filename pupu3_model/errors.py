"""Exceptions of pupu3.

Every error a user can cause subclasses both :class:`Pupu3Error` (catch everything of ours) and
the built-in it refines (:class:`ValueError`), so code that already catches ``ValueError`` keeps
working.
"""

from __future__ import annotations


class Pupu3Error(Exception):
    """Base class of every error pupu3 raises for a user's input."""


class ParameterError(Pupu3Error, ValueError):
    """A robot, motor or screw parameter set is invalid.

    ``problems`` lists every violated condition, one string each, so that a user fixes a
    parameter file in one pass instead of one error at a time.
    """

    def __init__(self, problems: list[str] | str, source: str | None = None):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(where + "; ".join(self.problems))


class TrajectoryError(Pupu3Error, ValueError):
    """A trajectory is malformed (file, columns, time grid, non-finite values)."""


class WorkspaceError(Pupu3Error, ValueError):
    """A platform pose that a leg cannot reach (eq. 1 / inverse geometry has no real root)."""

    def __init__(self, message: str, leg: str | None = None, time: float | None = None):
        self.leg = leg
        self.time = time
        super().__init__(message)


class SingularityError(Pupu3Error, ValueError):
    """A pose where a connectivity matrix Q_i (eq. 6) or the robot Jacobian is near-singular."""

    def __init__(self, message: str, leg: str | None = None, time: float | None = None,
                 condition_number: float | None = None):
        self.leg = leg
        self.time = time
        self.condition_number = condition_number
        super().__init__(message)


class DriveError(Pupu3Error, ValueError):
    """A drive input or step the drive model cannot take (out of range, or a state that would
    not be finite); the drive's state is left as it was before the step."""
