"""GLSL loading: one file per program, ``#if defined VERTEX_SHADER`` sections,
``#include "lib/x.glsl"`` resolved against the shader roots, and compile errors
mapped back to the file and line they come from.

Strict about names: a define the source never mentions, or a uniform it never
declares, is a :class:`ShaderError` naming the file, the name and the program,
never a silent fallback to an ``#ifndef`` default or a skipped uniform.  A uniform
that is declared but compiled out of a variant (GLSL drops unused uniforms) is
allowed: setting it does nothing.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ShaderError

__all__ = ["ShaderSource", "STAGES", "GLSL_VERSION", "program_label"]

GLSL_VERSION = "#version 430 core"
STAGES = ("VERTEX_SHADER", "GEOMETRY_SHADER", "FRAGMENT_SHADER", "COMPUTE_SHADER")
_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
# Mesa: "0:12(5): error: ...", NVIDIA: "0(12) : error ..."
_ERR = re.compile(r"(?P<src>\d+):(?P<line>\d+)\(\d+\)|(?P<src2>\d+)\((?P<line2>\d+)\)")
_COMMENTS = re.compile(r"//[^\n]*|/\*.*?\*/", re.S)
_WORD = re.compile(r"\b[A-Za-z_]\w*\b")
_DIRECTIVE = re.compile(r"^\s*#\s*(?:if|ifdef|ifndef|elif)\b(.*)$", re.M)
# "uniform [layout(...)] [precision] TYPE NAME[N] [, NAME2...];" (blocks: "uniform NAME { ... }")
_UNIFORM = re.compile(r"\buniform\s+(?:layout\s*\([^)]*\)\s*)?(?:(?:lowp|mediump|highp)\s+)?\w+\s+([^;{]+);")


def program_label(name: str, defines: dict | None) -> str:
    """``hatch(LAYERS=2, WOBBLE=1)``: how errors name a program variant."""
    parts = ", ".join(f"{k}={_glsl_value(v)}" for k, v in sorted((defines or {}).items()))
    return f"{name}({parts})"


@dataclass
class ShaderSource:
    """A shader file with its includes expanded, and the table of files it drew on."""

    name: str
    text: str
    files: list[str] = field(default_factory=list)

    @classmethod
    def load(cls, name: str, roots: list[Path]) -> "ShaderSource":
        """Read ``name`` (``"hatch"`` or ``"hatch.glsl"``) from the first root holding it."""
        fname = name if name.endswith(".glsl") else name + ".glsl"
        src = cls(name=fname, text="")
        path = _find(fname, roots)
        if path is None:
            raise ShaderError(f"shader {fname!r} not found in {', '.join(str(r) for r in roots)}")
        src.text = src._expand(path, fname, roots, set(), 0)
        return src

    def _file_id(self, label: str) -> int:
        if label not in self.files:
            self.files.append(label)
        return self.files.index(label)

    def _expand(self, path: Path, label: str, roots: list[Path], seen: set, depth: int) -> str:
        if depth > 16:
            raise ShaderError(f"{label}: includes nested too deeply")
        fid = self._file_id(label)
        out = [f"#line 1 {fid}"]
        for lineno, line in enumerate(path.read_text().splitlines(), 1):
            m = _INCLUDE.match(line)
            if not m:
                out.append(line)
                continue
            inc = m.group(1)
            inc_path = _find(inc, [path.parent] + roots)
            if inc_path is None:
                raise ShaderError(f"{label}:{lineno}: included file {inc!r} not found")
            if inc in seen:  # every include acts as if guarded (#pragma once)
                out.append("")
                continue
            seen.add(inc)
            out.append(self._expand(inc_path, inc, roots, seen, depth + 1))
            out.append(f"#line {lineno + 1} {fid}")
        return "\n".join(out)

    def _code(self) -> str:
        return _COMMENTS.sub(" ", self.text)

    def names(self) -> set[str]:
        """Every identifier the source (comments left out) mentions."""
        return set(_WORD.findall(self._code()))

    def define_names(self) -> list[str]:
        """The macros the source tests in ``#if``/``#ifdef``/``#ifndef``/``#elif``
        (the stage macros left out): the defines a program may be given."""
        found = []
        for cond in _DIRECTIVE.findall(self._code()):
            for w in _WORD.findall(cond):
                if w != "defined" and w not in STAGES and w not in found:
                    found.append(w)
        return sorted(found)

    def uniform_names(self) -> frozenset[str]:
        """The names of every uniform declared anywhere in the source (in any branch).

        Parsed once per text: `GPURuntime.set_uniforms` asks for every uniform a
        variant compiled out, every frame (a regex pass over the source each time was
        a few ms of a drag frame)."""
        cached = self.__dict__.get("_uniforms")
        if cached is not None and cached[0] is self.text:
            return cached[1]
        out = set()
        for decl in _UNIFORM.findall(self._code()):
            for item in decl.split(","):
                m = _WORD.match(item.strip())
                if m:
                    out.add(m.group(0))
        names = frozenset(out)
        self.__dict__["_uniforms"] = (self.text, names)
        return names

    def check_defines(self, defines: dict, program: str) -> None:
        """Raise :class:`ShaderError` for a define the source never mentions.

        Raises
        ------
        ShaderError
            ``hatch.glsl: unknown define 'WOBLE' in program hatch(WOBLE=1); its defines are ...``
        """
        names = self.names()
        for key in sorted(defines):
            if key not in names:
                known = ", ".join(self.define_names()) or "none"
                raise ShaderError(f"{self.name}: unknown define {key!r} in program {program}; its defines are {known}")

    def check_uniform(self, name: str, program: str) -> None:
        """Raise :class:`ShaderError` unless ``name`` is a uniform the source declares."""
        if name not in self.uniform_names():
            raise ShaderError(
                f"{self.name}: unknown uniform {name!r} in program {program}; it declares "
                + (", ".join(sorted(self.uniform_names())) or "none")
            )

    def stages(self) -> list[str]:
        return [s for s in STAGES if re.search(rf"defined\s*\(?\s*{s}\b", self.text)]

    def stage_source(self, stage: str, defines: dict[str, object]) -> str:
        head = [GLSL_VERSION, f"#define {stage}"]
        head += [f"#define {k} {_glsl_value(v)}" for k, v in sorted(defines.items())]
        return "\n".join(head) + "\n" + self.text

    def explain(self, log: str, stage: str) -> str:
        """Turn a driver's compile log into ``file:line: message`` lines."""
        lines = []
        for raw in log.strip().splitlines():
            m = _ERR.search(raw)
            if m:
                sid = int(m.group("src") or m.group("src2"))
                ln = int(m.group("line") or m.group("line2"))
                fname = self.files[sid] if sid < len(self.files) else self.name
                msg = raw[m.end():].lstrip(": ").strip()
                lines.append(f"{fname}:{ln}: {msg}")
            elif raw.strip() and not raw.strip().startswith(("GLSL Compiler failed", "---", "=")):
                lines.append(raw.strip())
        detail = "; ".join(dict.fromkeys(l for l in lines if "error" in l.lower()) or lines[:3]) or log.strip()
        return f"{self.name} ({stage.split('_')[0].lower()} shader): {detail}"


def _glsl_value(v: object) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    return str(v)


def _find(name: str, roots: list[Path]) -> Path | None:
    for r in roots:
        p = Path(r) / name
        if p.is_file():
            return p
    return None
