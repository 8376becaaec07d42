"""The exception hierarchy shared by every remp-app layer.

Each error carries enough context to print one line that names the file, the
object and the field. The CLI maps the classes to exit codes (see ``app.cli``).
"""
from __future__ import annotations


class RempError(Exception):
    """Base class of every error remp-app raises on purpose."""


class LocatedError(RempError):
    """An error that says where: the file (or argument, or frame), the object, the field.

    Attributes:
        source: the file (or argument) at fault, e.g. ``cases/c1.yaml``.
        obj: the object named in the file, when the fault is inside one.
        field: the field at fault, e.g. ``polygon`` or ``start``.
        reason: what is wrong, in a few words.
    """

    def __init__(self, reason: str, source: str | None = None, obj: str | None = None,
                 field: str | None = None):
        self.reason = reason
        self.source = source
        self.obj = obj
        self.field = field
        super().__init__(self.one_line())

    def one_line(self) -> str:
        where = []
        if self.source:
            where.append(str(self.source))
        if self.obj:
            where.append(f"object '{self.obj}'")
        if self.field:
            where.append(f"field '{self.field}'")
        return (": ".join([", ".join(where), self.reason]) if where else self.reason)


class BadInputError(LocatedError):
    """A file or argument the user gave is malformed or inconsistent (exit code 2)."""


class CaseFormatError(BadInputError):
    """A case file breaks a rule of ``remp-case/1``."""


class PlanFormatError(BadInputError):
    """A plan file is not a readable ``remp-plan/1`` document."""


class InfeasibleRequestError(RempError):
    """A requested motion or action cannot be carried out (no path, pose in collision)."""


class SettingError(ValueError):
    """A configuration value that contradicts another or its range, raised by a settings
    dataclass's own check: ``field`` names the field, ``reason`` says what is wrong (the
    configuration loader reports both, naming the file and the section)."""

    def __init__(self, field: str, reason: str):
        self.field, self.reason = field, reason
        super().__init__(f"{field}: {reason}")
