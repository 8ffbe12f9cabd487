"""Exceptions raised by the core on bad input.

Every error names what is wrong (the field, row or file) and what is allowed, so
that a command-line tool or a node can show it to a user as one line.
"""


class PendulumError(ValueError):
    """Base class of the core's input errors."""


class ParameterError(PendulumError):
    """A physical or controller parameter is missing, unknown or out of range."""


class TableError(PendulumError):
    """A protocol table is malformed: the message names the row and field."""


class StateError(PendulumError):
    """A state (angle, angular velocity) is not a finite number."""
