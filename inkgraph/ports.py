"""Port types and the values that travel along links, under their long-standing names.

This module gathers what lives in three places since the second round:

- `inkgraph.porttypes`: the port type registry (`PortType`, `PORT_TYPES`, `port_type`);
- `inkgraph.values`: the value classes (`VolumeData`, `MeshData`, `TextureData`...);
- `inkgraph.regions`: pixel regions and voxel boxes (`Region`, `union_regions`...).

``from inkgraph.ports import TextureData`` and the like keep working for nodes and
plugins.
"""
from __future__ import annotations

from .values import Camera, GBufferData, MeshData, PlanesData, StreamlinesData, TextureData, VolumeData
from .porttypes import PORT_TYPES, PortType, port_type, port_type_of, register_port_type
from .regions import Region, grow_region, index_box_corners, resize_region, union_regions

__all__ = [
    "PortType",
    "PORT_TYPES",
    "port_type",
    "port_type_of",
    "register_port_type",
    "VolumeData",
    "index_box_corners",
    "Region",
    "union_regions",
    "resize_region",
    "grow_region",
    "MeshData",
    "StreamlinesData",
    "GBufferData",
    "TextureData",
    "PlanesData",
    "Camera",
]
