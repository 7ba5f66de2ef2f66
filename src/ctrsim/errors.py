"""The one exception tree of ctrsim."""

from __future__ import annotations


class CtrsimError(Exception):
    """Base class of every error ctrsim raises on purpose."""


class ScenarioError(CtrsimError, ValueError):
    """An invalid scenario: carries every problem found, each naming key, value and bound."""

    def __init__(self, problems: list[str], source: str | None = None) -> None:
        self.problems = list(problems)
        self.source = source
        where = f" in {source}" if source else ""
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(f"{len(self.problems)} problem(s){where}:\n{lines}")


class ScenarioWarning(UserWarning):
    """A valid scenario that breaks an assumption of the paper (e.g. SPEC R14)."""


class RunFolderError(CtrsimError, ValueError):
    """A run folder that is not what Result.save writes: names the file and what is wrong."""


class RunMemoryError(CtrsimError, MemoryError):
    """A run whose arrays this machine could not allocate: names what it needs."""
