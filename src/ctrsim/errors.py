"""The one exception tree of ctrsim."""

from __future__ import annotations


class CtrsimError(Exception):
    """Base class of every error ctrsim raises on purpose."""


class ScenarioError(CtrsimError, ValueError):
    """An invalid scenario: carries every problem found, each naming key, value and bound.

    A :class:`ValueError`, so ``except ValueError`` catches it too.

    Parameters
    ----------
    problems : list of str
        Every problem found, one line each.
    source : str, optional
        The file or scenario the problems are in.

    Attributes
    ----------
    problems : list of str
    source : str or None

    Examples
    --------
    >>> import ctrsim
    >>> from ctrsim.scenario import with_overrides
    >>> try:
    ...     with_overrides(ctrsim.load_scenario("paper-fig1"), {"agents.eps_w": 0.05})
    ... except ctrsim.ScenarioError as exc:
    ...     print(exc.problems[0])
    agents.eps_w = 0.05 must exceed agents.speed * sim.dt = 0.1 (SPEC section 6)
    """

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
