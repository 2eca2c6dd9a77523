"""The camera of a graph: azimuth, elevation and zoom about the scene's centre."""
from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["View", "Vec3"]

Vec3 = tuple[float, float, float]


class View(BaseModel):
    """Where the camera looks from.

    Angles are in degrees in world RAS.  Azimuth 0 and elevation 0 look at the left
    hemisphere from the subject's left (anterior to the image's left, superior up);
    azimuth 90 looks from behind, 180 from the right, 270 from the front; elevation
    90 looks down from above.  ``zoom`` 1 fits the scene's bounding sphere to the
    frame; 2 shows it twice as large, about the scene's centre.
    """

    model_config = ConfigDict(extra="forbid", validate_assignment=True)

    azimuth: float = Field(0.0, ge=-3600, le=3600, description="Rotation about the superior axis, degrees.")
    elevation: float = Field(0.0, ge=-90, le=90, description="Angle above the axial plane, degrees.")
    zoom: float = Field(1.0, gt=0, le=1000, description="Magnification; 1 fits the scene's bounding sphere to the frame.")
    roll: float = Field(0.0, ge=-360, le=360, description="Rotation about the viewing axis, degrees.")
    fov: float = Field(30.0, ge=1, le=120, description="Vertical field of view at zoom 1, degrees (perspective).")
    projection: Literal["perspective", "orthographic"] = Field("perspective", description="Projection kind.")
    center: Optional[Vec3] = Field(None, description="Orbit centre in world mm; default: the scene's centre.")
    eye_offset: float = Field(0.0, ge=-1000, le=1000, description="Sideways eye shift in mm (stereo); 0 = mono.")
    convergence: float = Field(0.0, ge=0, le=100000, description="Stereo: distance (mm) of zero parallax from the eye; 0 = the scene's centre.")
