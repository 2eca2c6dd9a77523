"""The full scale of a map of fractions: a threshold given as a fraction means the same
voxels whether the map holds probabilities (0 to 1), percent (0 to 100) or bytes (0 to 255).

Tools store one map in many ways: a tissue probability map comes as floats 0-1, as
uint8 bytes with ``scl_slope`` 1/255 (the bundled one), as bytes 0-255 without scaling
or as floats 0-255 (nilearn's copy of ICBM152), or as percent (FSL's atlases).  A
node that thresholds such a map takes its threshold as a fraction and a ``scale``
parameter (`ScaleParam`): ``"auto"`` (infer it, below), ``"probability"`` (1),
``"percent"`` (100), ``"byte"`` (255), or the number that stands for the whole.

How ``"auto"`` decides, in order:

1. A file that stores integers with a scaling (``scl_slope``/``scl_inter``) whose
   largest code comes to 1, 100 or 255 (within 1 %) has that scale: uint8 with
   slope 1/255 is a probability map whatever its values reach.
2. Otherwise by the largest value: up to 1.05 (a little above 1 for resampling
   overshoot) a probability map, up to 105 percent, up to 260 bytes.  When the largest
   value is below half of the scale chosen (a map reaching 1.7 is taken as percent), or
   beyond 260 (the scale is then the largest value itself), or the map has negative
   values, the choice is a guess and comes with a warning that says so and names the
   parameter to set.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Annotated, Literal, Optional, Union

import numpy as np
from pydantic import Field, WrapValidator

__all__ = ["ValueScale", "infer_scale", "value_range", "ScaleName", "ScaleParam", "ValuesOrScaleParam", "FULL_SCALES", "scale_field"]

#: The named scales and the value that stands for the whole.
FULL_SCALES = {"probability": 1.0, "percent": 100.0, "byte": 255.0}

ScaleName = Literal["auto", "probability", "percent", "byte"]


def _scale_check(names: tuple[str, ...]):
    # one message for the whole union (pydantic would give one per member)
    def check(value, handler):
        if isinstance(value, str) and value in names:
            return value
        if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0:
            return float(value)
        raise ValueError(f"must be {', '.join(repr(n) for n in names)} or a number > 0 (the value that stands for the whole)")

    return WrapValidator(check)


#: A ``scale`` parameter: a name or the full-scale value itself (> 0).
ScaleParam = Annotated[Union[ScaleName, float], _scale_check(("auto", "probability", "percent", "byte"))]
#: The same, or ``"values"``: the threshold in the map's own units.
ValuesOrScaleParam = Annotated[
    Union[Literal["values"], ScaleName, float], _scale_check(("values", "auto", "probability", "percent", "byte"))
]

_OVERSHOOT = 1.05       # a probability map resampled with splines rises a little above 1
_BYTE_LIMIT = 260.0


def scale_field(default: str, what: str, *, allow_values: bool = False, **kw):
    """The pydantic ``Field`` of a node's ``scale`` parameter, with its description.

    ``what`` names the threshold it qualifies; ``allow_values`` adds ``"values"``
    (the threshold in the map's own units), meant for nodes whose input is often not a
    map of fractions (a T1).
    """
    values = "'values' (the threshold is in the map's own units, no scaling), " if allow_values else ""
    return Field(
        default,
        description=(
            f"The full scale that {what} is a fraction of: {values}'auto' (inferred from the file's "
            "voxel type, scl_slope/scl_inter and range: a probability map 0-1, percent 0-100 or "
            "bytes 0-255; `inkgraph validate` says what it found), 'probability' (1), "
            "'percent' (100), 'byte' (255), or the value that stands for the whole (a number > 0)."
        ),
        **kw,
    )


@dataclass(frozen=True)
class ValueScale:
    """The full scale a threshold is a fraction of, and how it was found.

    Attributes
    ----------
    full : float
        The value that stands for the whole (1, 100, 255 or another).
    name : str
        ``"probability"``, ``"percent"``, ``"byte"`` or ``"custom"``.
    why : str
        What it was inferred from, for messages (``"uint8 x 0.00392, values 0 to 1"``).
    warning : str or None
        Set when ``"auto"`` had to guess.
    """

    full: float
    name: str
    why: str
    warning: Optional[str] = None

    def of(self, fraction: float) -> float:
        """The map value at ``fraction`` of the full scale."""
        return float(fraction) * self.full

    def describe(self) -> str:
        """``"a probability map (full scale 1)"``."""
        kind = {"probability": "a probability map", "percent": "a percent map", "byte": "a byte map"}.get(self.name, "a map")
        return f"{kind} (full scale {self.full:g})"


def value_range(volume) -> tuple[float, float]:
    """``(min, max)`` of a volume's voxels, computed once per volume."""
    return volume.cached(("value range",), lambda: (float(np.min(volume.array)), float(np.max(volume.array))))


def _integer_levels(volume) -> Optional[int]:
    """How many distinct values a volume of integers holds (None when some is not an integer)."""

    def count():
        a = volume.array
        if np.any(a != np.round(a)):
            return None
        return int(len(np.unique(a)))

    return volume.cached(("integer levels",), count)


def infer_scale(volume, scale: ScaleParam = "auto", *, param: str = "scale", stored=None) -> ValueScale:
    """The full scale of ``volume`` for a threshold given as a fraction.

    Parameters
    ----------
    volume : VolumeData
    scale : str or float
        ``"auto"``, a name of `FULL_SCALES`, or the full-scale value.
    param : str
        The parameter's name, for the advice in a warning.
    stored : StoredValues, optional
        How the file stored the voxels (`inkgraph.readers.stored_values`); looked up
        when not given.
    """
    if stored is None:
        from .readers import stored_values

        stored = stored_values(volume)
    lo, hi = value_range(volume)
    where = f"{stored.describe()}, " if stored is not None else ""
    why = f"{where}values {lo:g} to {hi:g}"
    if not isinstance(scale, str) or scale != "auto":
        full = FULL_SCALES[scale] if isinstance(scale, str) else float(scale)
        name = scale if isinstance(scale, str) else "custom"
        warning = None
        if hi > full * _OVERSHOOT:
            warning = f"values reach {hi:g}, above the full scale {full:g} of {param} {scale!r}"
        return ValueScale(full, name, f"{param} {scale!r}; {why}", warning)

    if stored is not None and stored.is_integer and (stored.slope != 1.0 or stored.inter != 0.0):
        top = stored.slope * float(np.iinfo(np.dtype(stored.dtype)).max) + stored.inter
        for name, full in FULL_SCALES.items():
            if abs(top - full) <= 0.01 * full:
                return ValueScale(full, name, f"{why}; its largest stored code is {top:.4g}")

    advice = f"set {param!r} if that is wrong"
    if lo < 0:
        negative = f"it has negative values (down to {lo:g}), so it is no map of fractions; "
    else:
        negative = ""
    if hi <= 1.0 * _OVERSHOOT:
        name = "probability"
    elif hi <= 100.0 * _OVERSHOOT:
        name = "percent"
    elif hi <= _BYTE_LIMIT:
        name = "byte"
    else:
        levels = _integer_levels(volume)
        label = f"; its values are {levels} integers: a label volume?" if levels is not None else ""
        return ValueScale(
            hi, "custom", why,
            f"{negative}values reach {hi:g}, beyond any standard scale: the threshold is taken as a "
            f"fraction of that maximum{label}; {advice}",
        )
    full = FULL_SCALES[name]
    warning = None
    if hi < 0.5 * full and name != "probability":
        levels = _integer_levels(volume)
        label = f" (its values are {levels} integers: a label volume?)" if levels is not None and levels <= 32 else ""
        warning = (
            f"{negative}values reach only {hi:g}: taken as {name} (full scale {full:g}), "
            f"which is a guess{label}; {advice}"
        )
    elif negative:
        warning = f"{negative}taken as {name} (full scale {full:g}); {advice}"
    return ValueScale(full, name, why, warning)
