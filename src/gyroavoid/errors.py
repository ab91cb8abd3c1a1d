"""Exceptions users see: one line, naming what is wrong and where.

:class:`ScenarioError` is raised by :mod:`gyroavoid.scenarios` for every problem in a
scenario (file, TOML syntax, field values). Its message starts with the field path, e.g.
``vehicles[1].params.mass: must be a finite number > 0, got -1.0``; the path and the
problem are also available separately (:attr:`ScenarioError.path`,
:attr:`ScenarioError.problem`), and :attr:`ScenarioError.source` names the file when the
scenario came from one.
"""
from __future__ import annotations

__all__ = ["ScenarioError"]


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


class ScenarioError(ValueError):
    """A scenario is invalid. ``str(err)`` is a single line: ``"<path>: <problem>"``.

    ``path`` is the dotted/indexed field path (``"vehicles[0].goal.position"``), or ``None``
    for problems that concern the whole file (not found, invalid TOML); ``source`` is the
    file the scenario was read from, if any.
    """

    def __init__(self, problem: str, path: str | None = None, source: str | None = None):
        self.problem = _one_line(problem)
        self.path = path or None
        self.source = source
        super().__init__(f"{self.path}: {self.problem}" if self.path else self.problem)

    def with_source(self, source: str | None) -> ScenarioError:
        """The same error, attributed to ``source`` (a file name)."""
        err = ScenarioError(self.problem, self.path, source)
        err.__cause__ = self.__cause__
        return err
