"""The one error type users see: a single line naming the file, the element and the problem.

The CLI prints ``str(error)`` on stderr and exits with status 2; nothing else reaches the user.
"""
from __future__ import annotations


class WbcgenError(Exception):
    """Bad input: ``<file>: <element>: <problem>`` on one line."""

    def __init__(self, file: str, element: str, problem: str):
        self.file, self.element, self.problem = str(file), str(element), str(problem)
        super().__init__(f"{self.file}: {self.element}: {self.problem}")

    def __str__(self) -> str:  # never more than one line, whatever the input carried
        return " ".join(f"{self.file}: {self.element}: {self.problem}".split())
