"""topo-nav: topological navigation for ground robots with a 3D LiDAR.

The core (this package, ``topo_nav.maps`` and ``topo_nav.planners``) works on numpy
arrays and frozen dataclasses only. Middleware lives in ``topo_nav.bridges`` and is
imported lazily: ``import topo_nav`` never imports rclpy, zenoh, rerun or ompl.
"""

from __future__ import annotations

from topo_nav.command import Command
from topo_nav.errors import TopoNavError
from topo_nav.frame import Frame

__version__ = "0.1.0"

__all__ = ["Command", "Frame", "TopoNavError", "__version__"]
