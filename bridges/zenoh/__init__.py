"""Zenoh bridge (imports as ``topo_nav.bridges.zenoh``): map codec, map sharing, node.

``decode_map`` and the rest of the codec are pure numpy and importable without Zenoh;
the session, the map-sharing peer and the navigation node import ``zenoh`` lazily and
raise ``OptionalDependencyError`` when the ``zenoh`` extra is missing. Key space,
payload layout and security configuration: docs/ZENOH.md.
"""

from __future__ import annotations

from topo_nav.bridges.zenoh.codec import (
    CODEC_VERSION,
    PayloadError,
    decode_delta,
    decode_map,
    encode_delta,
    encode_map,
)

__all__ = [
    "CODEC_VERSION",
    "PayloadError",
    "decode_delta",
    "decode_map",
    "encode_delta",
    "encode_map",
]
