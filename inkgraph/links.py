"""Links between node ports and the ``"NODE.PORT"`` names that spell them.

The smallest piece of the graph model, kept apart so that the planner, the
executor and the file formats can use it without importing the graph (which
imports them for ``Graph.render`` and ``Graph.to_dict``).
"""
from __future__ import annotations

from dataclasses import dataclass

from .errors import GraphError

__all__ = ["Link", "parse_endpoint", "ID_PATTERN"]

ID_PATTERN = r"^[A-Za-z_][A-Za-z0-9_\-]*$"


def parse_endpoint(text: str) -> tuple[str, str]:
    """Split ``"NODE.PORT"``.

    Raises
    ------
    GraphError
        When ``text`` is not of that form.
    """
    if not isinstance(text, str) or text.count(".") != 1:
        raise GraphError(f"{text!r} is not of the form 'NODE.PORT'")
    node, port = text.split(".")
    if not node or not port:
        raise GraphError(f"{text!r} is not of the form 'NODE.PORT'")
    return node, port


@dataclass(frozen=True)
class Link:
    """A link from an output port to an input port."""

    src: str
    src_port: str
    dst: str
    dst_port: str

    @classmethod
    def parse(cls, src: str, dst: str) -> "Link":
        a, ap = parse_endpoint(src)
        b, bp = parse_endpoint(dst)
        return cls(a, ap, b, bp)

    @property
    def from_str(self) -> str:
        return f"{self.src}.{self.src_port}"

    @property
    def to_str(self) -> str:
        return f"{self.dst}.{self.dst_port}"

    def __str__(self) -> str:
        return f"link {self.from_str!r} -> {self.to_str!r}"
