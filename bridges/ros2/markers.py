"""``visualization_msgs/MarkerArray`` of a ``TopoMap`` for RViz.

One array replaces the previous one whole: a DELETEALL marker first, then one
SPHERE_LIST of the nodes (a colour per node) and one LINE_LIST per topology (``pos``,
``nor``, ``tra``: each edge is a pair of points). Namespaces ``topo_nav/nodes`` and
``topo_nav/edges/<topology>`` let RViz toggle each layer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import Point
from numpy.typing import NDArray
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from topo_nav.bridges.ros2.conversions import header
from topo_nav.maps import TOPOLOGIES, TopoMap

RGBA = tuple[float, float, float, float]
#: Node colours, by priority (attention over contour over traversable).
TRAVERSABLE_RGBA: RGBA = (0.15, 0.75, 0.25, 1.0)
BLOCKED_RGBA: RGBA = (0.85, 0.15, 0.15, 1.0)
CONTOUR_RGBA: RGBA = (0.15, 0.45, 0.95, 1.0)
ATTENTION_RGBA: RGBA = (1.0, 0.65, 0.0, 1.0)
#: Edge colours per topology (translucent so overlapping topologies stay readable).
EDGE_RGBA: dict[str, RGBA] = {
    "pos": (0.6, 0.6, 0.6, 0.5),
    "nor": (0.55, 0.3, 0.8, 0.5),
    "tra": (0.1, 0.6, 0.2, 0.9),
}
NODES_NS = "topo_nav/nodes"
EDGES_NS = "topo_nav/edges/"


@dataclass(frozen=True)
class MarkerStyle:
    """Sizes in metres: ``node_diameter`` of the spheres, ``edge_width`` of the lines;
    ``topologies``: which edge layers to draw."""

    node_diameter: float = 0.08
    edge_width: float = 0.02
    topologies: tuple[str, ...] = ("pos", "nor", "tra")

    def __post_init__(self) -> None:
        if not (self.node_diameter > 0.0 and self.edge_width > 0.0):
            raise ValueError("marker sizes must be > 0 m")
        unknown = [t for t in self.topologies if t not in TOPOLOGIES]
        if unknown:
            raise ValueError(f"unknown topology {unknown[0]!r} (known: {', '.join(TOPOLOGIES)})")


def node_colours(m: TopoMap) -> NDArray[np.float32]:
    """(N, 4) RGBA per node: attention, else contour, else traversable/blocked."""
    trav = m.traversable
    out = np.where(
        trav[:, None],
        np.array(TRAVERSABLE_RGBA, np.float32),
        np.array(BLOCKED_RGBA, np.float32),
    )
    out[m.contour & trav] = CONTOUR_RGBA
    out[m.attention] = ATTENTION_RGBA
    return out.astype(np.float32)


def _points(xyz: NDArray[np.float64]) -> list[Point]:
    return [Point(x=x, y=y, z=z) for x, y, z in xyz.tolist()]


def map_markers(
    m: TopoMap, *, frame_id: str, stamp: float, style: MarkerStyle | None = None
) -> MarkerArray:
    """The whole map as a MarkerArray (see the module docstring for its layout)."""
    st = style or MarkerStyle()
    hdr = header(frame_id, stamp)
    markers = [Marker(header=hdr, action=Marker.DELETEALL)]
    pos = m.positions
    nodes = Marker(header=hdr, ns=NODES_NS, id=0, type=Marker.SPHERE_LIST, action=Marker.ADD)
    nodes.pose.orientation.w = 1.0
    nodes.scale.x = nodes.scale.y = nodes.scale.z = st.node_diameter
    nodes.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
    nodes.points = _points(pos)
    nodes.colors = [ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in node_colours(m).tolist()]
    markers.append(nodes)
    for i, topo in enumerate(st.topologies):
        pairs = m.edges(topo)
        line = Marker(
            header=hdr, ns=EDGES_NS + topo, id=i, type=Marker.LINE_LIST, action=Marker.ADD
        )
        line.pose.orientation.w = 1.0
        line.scale.x = st.edge_width
        r, g, b, a = EDGE_RGBA[topo]
        line.color = ColorRGBA(r=r, g=g, b=b, a=a)
        line.points = _points(pos[pairs.reshape(-1)]) if len(pairs) else []
        markers.append(line)
    return MarkerArray(markers=markers)


def markers_to_arrays(msg: MarkerArray) -> dict[str, NDArray[np.float64]]:
    """Inverse view for tests and tools: ``{"nodes": (N, 3), "colors": (N, 4),
    "edges/<topology>": (E, 2, 3)}`` from an array ``map_markers`` made."""
    out: dict[str, NDArray[np.float64]] = {}
    for mk in msg.markers:
        if mk.action != Marker.ADD:
            continue
        pts = np.array([[p.x, p.y, p.z] for p in mk.points], dtype=np.float64).reshape(-1, 3)
        if mk.ns == NODES_NS:
            out["nodes"] = pts
            out["colors"] = np.array(
                [[c.r, c.g, c.b, c.a] for c in mk.colors], dtype=np.float64
            ).reshape(-1, 4)
        elif mk.ns.startswith(EDGES_NS):
            out["edges/" + mk.ns[len(EDGES_NS) :]] = pts.reshape(-1, 2, 3)
    return out
