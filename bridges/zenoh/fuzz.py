"""Seeded fuzzing of the map decoders: random bytes and mutations of valid payloads.

``fuzz_decoders`` feeds every payload to both ``decode_delta`` and ``decode_map`` and
counts what they did; a decoder that raises anything but ``PayloadError`` is a crash
(counted, with its first messages kept). Used by the tests (which require 0 crashes)
and by ``topo-nav bench --only zenoh``.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from typing import Any

import numpy as np

from topo_nav.bridges.zenoh.codec import (
    HEADER_SIZE,
    MAGIC,
    PayloadError,
    decode_delta,
    decode_map,
    encode_delta,
    encode_map,
)
from topo_nav.maps import TopoMap
from topo_nav.maps.delta import make_delta, make_snapshot

HEADER_FIELDS = (8, 16, 24, 32, 40, 48, 56, 64, 68, 72, 76, 78)  # offsets (docs/ZENOH.md)
SPECIAL_F8 = (np.nan, np.inf, -np.inf, -1.0, 1e300, 0.0)


def seed_payloads(seed: int = 0) -> list[bytes]:
    """Valid payloads of every kind from a small seeded map: deltas (with deletions and
    edge changes), a snapshot and a whole map."""
    rng = np.random.default_rng(seed)
    m = TopoMap(cell_size=0.5, max_degree=8)
    out: list[bytes] = []
    rev = m.revision
    for batch in range(6):
        for _ in range(8):
            n = rng.normal(0, 0.1, 3) + np.array([0.0, 0.0, 1.0])
            p = rng.uniform(0, 4, 3) * np.array([1.0, 1.0, 0.05])
            w = float(rng.integers(1, 9))
            m.add_node(p, normal=n, traversable=True, stamp=float(batch), wins=w, robot="fuzz")
        ids = m.ids
        for _ in range(10):
            a, b = (int(v) for v in rng.choice(ids, 2, replace=False))
            m.add_edge(a, b, ("pos", "tra"), age=int(rng.integers(0, 9)))
        if batch % 2:
            m.remove_node(int(rng.choice(m.ids)))
        out.append(encode_delta(make_delta(m, robot="fuzz", epoch=1, seq=batch + 1,
                                           since_revision=rev)))  # fmt: skip
        rev = m.revision
    out.append(encode_delta(make_snapshot(m, robot="fuzz", epoch=1, seq=6)))
    out.append(encode_map(m, robot="fuzz"))
    return out


def fix_crc(buf: bytearray) -> bytearray:
    """Recompute the CRC-32 trailer so a mutation gets past the checksum."""
    if len(buf) >= 4:
        buf[-4:] = struct.pack("<I", zlib.crc32(bytes(buf[:-4])))
    return buf


def mutate(buf: bytearray, rng: np.random.Generator) -> bytearray:
    """One random mutation: byte flips, truncation/extension, an extreme header field,
    or a special float in the arrays; half of them get a valid checksum again."""
    op = int(rng.integers(4))
    if op == 0:
        for i in rng.integers(0, len(buf), int(rng.integers(1, 8))):
            buf[int(i)] = int(rng.integers(256))
    elif op == 1:
        buf = buf[: int(rng.integers(0, len(buf)))] if rng.random() < 0.5 else buf + bytes(8)
    elif op == 2:
        off = int(rng.choice(HEADER_FIELDS))
        width = 2 if off >= 76 else (4 if off >= 64 else 8)
        buf[off : off + width] = bytes([int(rng.choice([0, 1, 127, 255]))]) * width
    else:
        words = max(1, (len(buf) - HEADER_SIZE) // 8 - 1)
        off = HEADER_SIZE + 8 * int(rng.integers(0, words))
        buf[off : off + 8] = struct.pack("<d", SPECIAL_F8[int(rng.integers(len(SPECIAL_F8)))])
    return fix_crc(buf) if rng.random() < 0.5 else buf


def fuzz_decoders(
    n_random: int, n_mutated: int, *, seed: int = 0, seeds: Sequence[bytes] | None = None
) -> dict[str, Any]:
    """Run ``n_random`` random and ``n_mutated`` mutated payloads through both decoders."""
    rng = np.random.default_rng(seed)
    pool = list(seeds) if seeds is not None else seed_payloads(seed)
    counts: dict[str, Any] = {"random": n_random, "mutated": n_mutated, "decoder_calls": 0}
    counts |= {"refused": 0, "accepted": 0, "crashes": 0, "crash_examples": []}

    def run(blob: bytes) -> None:
        for decoder in (decode_delta, decode_map):
            counts["decoder_calls"] += 1
            try:
                decoder(blob)
                counts["accepted"] += 1
            except PayloadError:
                counts["refused"] += 1
            except Exception as exc:  # a crash: what the fuzzing is looking for
                counts["crashes"] += 1
                if len(counts["crash_examples"]) < 5:
                    counts["crash_examples"].append(f"{decoder.__name__}: {exc!r}")

    for _ in range(n_random):
        n = int(rng.integers(0, 400))
        blob = bytearray(rng.integers(0, 256, n, dtype=np.uint8).tobytes())
        if rng.random() < 0.5 and n >= 8:
            blob[:6] = MAGIC + b"\x01\x00"  # past the magic and version checks
        run(bytes(fix_crc(blob) if rng.random() < 0.5 else blob))
    for _ in range(n_mutated):
        run(bytes(mutate(bytearray(pool[int(rng.integers(len(pool)))]), rng)))
    return counts


__all__ = ["fix_crc", "fuzz_decoders", "mutate", "seed_payloads"]
