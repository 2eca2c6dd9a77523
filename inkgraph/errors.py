"""One exception hierarchy for every user-facing failure.

Every message names *where* (node id, port, parameter, file) and *what* (the bad
value, with ``{value!r}``).  The CLI prints each problem as one ``error:`` line and
exits with status 2; any other exception is a bug (status 1).
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "InkgraphError",
    "GraphError",
    "ParamError",
    "DataError",
    "ShaderError",
    "GPUError",
    "Problem",
    "InkgraphWarning",
    "DataWarning",
]


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a graph, attached to the place it was found.

    Parameters
    ----------
    where : str
        ``"node 'hatch'"``, ``"link 'iso.mesh' -> 'gb.mesh'"``, ``"view"``, a file path...
    message : str
        What is wrong, naming the bad value.
    """

    where: str
    message: str

    def __str__(self) -> str:
        return f"{self.where}: {self.message}" if self.where else self.message


class InkgraphError(Exception):
    """Root of every error inkgraph raises for a user mistake."""

    def lines(self) -> list[str]:
        """The error as the one-line-per-problem list the CLI prints."""
        return [str(self)]


class GraphError(InkgraphError):
    """A graph that cannot run: carries every problem found in one pass."""

    def __init__(self, problems: list[Problem] | Problem | str):
        if isinstance(problems, (Problem, str)):
            problems = [problems]
        self.problems = [p if isinstance(p, Problem) else Problem("", p) for p in problems]
        super().__init__("; ".join(str(p) for p in self.problems))

    def lines(self) -> list[str]:
        return [str(p) for p in self.problems]


class ParamError(InkgraphError):
    """A parameter, option or size that is out of range or of the wrong type."""


class DataError(InkgraphError):
    """A data file that is missing, unreadable or unusable; the message names the file."""


class ShaderError(InkgraphError):
    """A GLSL program that does not compile or link; names the shader file and line."""


class GPUError(InkgraphError):
    """No OpenGL context, an exhausted GPU, or a GL error left behind."""


class InkgraphWarning(UserWarning):
    """Root of inkgraph's warnings."""


class DataWarning(InkgraphWarning):
    """Data that is usable but unusual (an empty surface, NaN voxels...)."""
