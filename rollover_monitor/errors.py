"""Error types shared across the package. Each carries the thing it concerns."""


class RolloverMonitorError(Exception):
    """Base of every error this package raises on purpose."""


class TractorFileError(RolloverMonitorError):
    """A tractor description is missing, unreadable or has an invalid field."""

    def __init__(self, path, field, problem):
        self.path = str(path)
        self.field = field
        self.problem = problem
        super().__init__(f'{self.path}: field "{field}": {problem}')


class ModelError(RolloverMonitorError):
    """A physics model was asked something it cannot answer (bad slope, bad coefficient)."""
