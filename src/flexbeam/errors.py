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


class MissingExtra(OptionError):
    """An optional dependency (a pip extra) that the requested capability needs is not installed.

    ``module`` is the missing import name, ``extra`` the ``flexbeam[...]`` extra that brings it.
    """

    def __init__(self, message: str, *, module: str, extra: str):
        super().__init__(message)
        self.module = module
        self.extra = extra
