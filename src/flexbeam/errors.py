"""Exception hierarchy of flexbeam.

Every error raised on purpose by the toolkit derives from :class:`FlexbeamError`, so callers can
catch the whole family at once; each also derives from the matching built-in exception
(``ValueError`` / ``RuntimeError``) so generic handlers keep working.
"""


class FlexbeamError(Exception):
    """Base class of all errors raised deliberately by flexbeam."""


class ParameterError(FlexbeamError, ValueError):
    """A physical parameter (beam property, load, point position, ...) is not physical."""


class SceneError(FlexbeamError, ValueError):
    """A scene definition is unknown, incomplete or inconsistent."""


class OptionError(FlexbeamError, ValueError):
    """A numerical or modelling option (mode count, model name, tolerance, ...) is invalid."""


class SolverError(FlexbeamError, RuntimeError):
    """The time integration or another numerical procedure failed."""
