"""Topological maps (imports as ``topo_nav.maps``): ``TopoMap``, spatial index, file format.

from topo_nav import maps
m = maps.load("hall.topomap")
m.positions, m.normals, m.traversable, m.contour, m.attention, m.edges("tra")
"""

from __future__ import annotations

from topo_nav.maps.errors import MapError, MapFormatError, MapInvariantError, UnknownNodeError
from topo_nav.maps.io import FORMAT_VERSION, load, save
from topo_nav.maps.topomap import TOPOLOGIES, TopoMap

__all__ = [
    "FORMAT_VERSION",
    "TOPOLOGIES",
    "MapError",
    "MapFormatError",
    "MapInvariantError",
    "TopoMap",
    "UnknownNodeError",
    "load",
    "save",
]
