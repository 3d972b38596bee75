"""The compiled ATC-DT builds the same map as the plain-numpy linear-scan reference."""

from __future__ import annotations

import numpy as np
import pytest

from tests.mapping.atc_scenes import CEILING, PATCHES, SENSOR_HEIGHT, deck_frames, scene_frames
from topo_nav.core.params.atc_dt import ATCDTParams
from topo_nav.core.robots import load_profile
from topo_nav.mapping.atc.dt import ATCDT
from topo_nav.mapping.atc.reference import ATCDTReference


def _reference_for(atc: ATCDT) -> ATCDTReference:
    return ATCDTReference(
        vigilance=atc.vigilance_,
        winner_divisor=atc.params.winner_divisor,
        neighbour_divisor=atc.params.neighbour_divisor,
        edge_age_reset=atc.params.edge_age_reset,
        cos_nor=atc.cos_nor,
        max_step=atc.robot.max_step_height,
        max_slope=atc.robot.max_slope,
        contour_gap=atc.contour_gap,
        max_degree=atc.params.max_degree,
        min_edge_age_threshold=atc.params.min_edge_age_threshold,
        edge_age_win_fraction=atc.params.edge_age_win_fraction,
        normal_min_points=atc.params.normal_min_points,
        sided_winners=atc.params.sided_winners,
        plane_gate=atc.params.plane_gate,
    )


def _compare(atc: ATCDT, ref: ATCDTReference) -> None:
    m = atc.map_
    m.check()
    assert len(m) == len(ref.pos)
    # no deletions happened, so node i of the reference is node id i of the map
    order = np.argsort(m.ids)
    assert np.array_equal(m.ids[order], np.arange(len(ref.pos)))
    np.testing.assert_allclose(m.positions[order], ref.pos, atol=1e-9, rtol=0)
    np.testing.assert_allclose(m.wins[order], ref.wins)
    np.testing.assert_allclose(m.normals[order], ref.nor, atol=1e-9, rtol=0)
    assert np.array_equal(m.traversable[order], ref.traversable)
    assert np.array_equal(m.contour[order], ref.contour)
    assert np.array_equal(m.unknown[order], ref.unknown)
    assert np.array_equal(m.underside[order], ref.underside)
    assert np.array_equal(m.sided[order], ref.sided)
    np.testing.assert_allclose(m.evidence[order], ref.evidence, atol=1e-9, rtol=0)
    rows, mask, age = m.edge_table()
    ids = m.ids
    got = {}
    for (a, b), bits, g in zip(rows.tolist(), mask.tolist(), age.tolist(), strict=True):
        i, j = sorted((int(ids[a]), int(ids[b])))
        got[(i, j)] = (bits, g)
    assert got == ref.edge_set()
    assert atc.deleted_edges_ == ref.deleted_count


@pytest.mark.parametrize(
    ("seed", "edge_age_reset", "age_floor", "win_fraction"),
    [(0, 0, 40.0, 0.2), (1, 0, 0.0, 0.0), (2, 1, 10.0, 0.05)],
)
@pytest.mark.parametrize("ceiling", [False, True])
def test_same_map_as_reference_on_a_fixed_seed(
    seed: int, edge_age_reset: int, age_floor: float, win_fraction: float, ceiling: bool
) -> None:
    robot = load_profile("crawler")
    params = ATCDTParams(
        samples_per_frame=1500,
        edge_age_reset=edge_age_reset,
        min_edge_age_threshold=age_floor,
        edge_age_win_fraction=win_fraction,
    )
    atc = ATCDT(params, robot, seed=seed)
    ref = _reference_for(atc)
    patches = [*PATCHES, CEILING] if ceiling else None
    for frame in scene_frames(seed, n_frames=6, n_points=2000, patches=patches):
        idx = atc.sample_indices(len(frame))
        pts = frame.points.astype(np.float64)
        atc.fit_samples(pts, idx, stamp=frame.stamp, origin=frame.origin)
        touched = ref.fit_samples(pts, idx, frame.origin)
        assert set(atc.map_.state.ids[atc.touched_].tolist()) == touched
        _compare(atc, ref)
    # the run exercised every branch: nodes, edges in all topologies, edge deletions
    assert len(atc.map_) > 50
    assert len(atc.map_.edges("tra")) > 0 and len(atc.map_.edges("nor")) > 0
    assert atc.deleted_edges_ > 0
    if ceiling:  # the underside rule ran: the ceiling is flat but not traversable
        above = atc.map_.positions[:, 2] > SENSOR_HEIGHT + 0.5
        assert above.sum() > 10 and not atc.map_.traversable[above].any()


@pytest.mark.parametrize(("sided", "gate"), [(True, False), (True, True), (False, False)])
def test_same_map_as_reference_on_a_deck_seen_from_both_sides(sided: bool, gate: bool) -> None:
    """The sided winners (with and without the plane gate) and the side evidence,
    compiled and in numpy, on a deck thinner than V_thv learned from above and then from
    below."""
    robot = load_profile("crawler")
    params = ATCDTParams(samples_per_frame=1500, sided_winners=sided, plane_gate=gate)
    atc = ATCDT(params, robot, seed=3)
    ref = _reference_for(atc)
    for frame in deck_frames(3, n_frames=6, n_points=2000):
        idx = atc.sample_indices(len(frame))
        pts = frame.points.astype(np.float64)
        atc.fit_samples(pts, idx, stamp=frame.stamp, origin=frame.origin)
        touched = ref.fit_samples(pts, idx, frame.origin)
        assert set(atc.map_.state.ids[atc.touched_].tolist()) == touched
        _compare(atc, ref)
    m = atc.map_
    top = m.positions[:, 2] > 1.1
    assert top.sum() > 10 and m.sided[top].sum() > 10, "the deck top was learned and decided"
    if sided:
        assert m.underside[(m.positions[:, 2] > 0.7) & (m.positions[:, 2] < 0.9)].sum() > 10


def test_reference_started_from_a_map_continues_identically() -> None:
    robot = load_profile("crawler")
    atc = ATCDT(ATCDTParams(samples_per_frame=1000), robot, seed=5)
    frames = scene_frames(5, n_frames=4, n_points=2000)
    for frame in frames[:2]:
        atc.partial_fit(frame)
    ref = ATCDTReference.from_map(
        atc.map_, **{k: v for k, v in vars(_reference_for(atc)).items() if k in _KW}
    )
    ref.deleted_count = float(atc.deleted_edges_)
    ref.deleted_age_sum = float(atc.map_.params["atc_dt_state"]["deleted_age_sum"])
    for frame in frames[2:]:
        idx = atc.sample_indices(len(frame))
        pts = frame.points.astype(np.float64)
        atc.fit_samples(pts, idx, stamp=frame.stamp, origin=frame.origin)
        ref.fit_samples(pts, idx, frame.origin)
    _compare(atc, ref)


_KW = (
    "vigilance",
    "winner_divisor",
    "neighbour_divisor",
    "edge_age_reset",
    "cos_nor",
    "max_step",
    "max_slope",
    "contour_gap",
    "max_degree",
    "min_edge_age_threshold",
    "edge_age_win_fraction",
    "normal_min_points",
    "sided_winners",
    "plane_gate",
)
