"""The perception-action loop of paper 000 on a scripted approach (issue 14): DIABLO
drives at a 50 mm protrusion straight ahead with the local layer's speed limit, gazes
when it comes within 0.5 m of the attention region, relearns from what the gaze sees,
then backs away. The same approach with the gaze's points withheld leaves it unresolved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from topo_nav.core.command import Command
from topo_nav.core.config import Config
from topo_nav.core.frame import Frame
from topo_nav.core.params.attention import AttentionParams
from topo_nav.local import LocalMapper
from topo_nav.sim import Simulator, world_from_dict

BUMP = (1.2, 0.0)
WORLD = {
    "name": "approach",
    "ground": {"size": [4.0, 3.0], "origin": [-1.0, -1.5], "tile": 0.3, "roughness": 0.003},
    "objects": [
        {
            "id": "b50",
            "type": "protrusion",
            "center": list(BUMP),
            "size": [0.1, 0.1],
            "height": 0.05,
        },
    ],
    "robot": {"profile": "diablo", "start": [0.0, 0.0, 0.0]},
    "tasks": [{"goal": [2.0, 0.0]}],
}
APPROACH, RETREAT = 60, 40  # frames
WITHHELD = 0.5  # m round the protrusion: the attention region and its surroundings


@dataclass
class Run:
    local: LocalMapper
    region_distance: list[float] = field(default_factory=list)
    gazing: list[bool] = field(default_factory=list)
    pitch_deg: list[float] = field(default_factory=list)
    covered_after_approach: int = 0


def covered(lm: LocalMapper) -> int:
    """Non-traversable local nodes on the protrusion (its footprint + 5 cm)."""
    m = lm.map_
    on = np.all(np.abs(m.positions[:, :2] - BUMP) < 0.1, axis=1)
    return int((on & ~m.traversable).sum())


def attention_near(lm: LocalMapper) -> int:
    att = lm.map_.positions[lm.map_.attention]
    return int((np.hypot(att[:, 0] - BUMP[0], att[:, 1] - BUMP[1]) < 0.3).sum())


def approach(withhold: bool, seed: int = 0, attention: bool = True) -> Run:
    """Drive +x at min(0.3 m/s, the local layer's speed limit), then back off at 0.3 m/s.
    ``withhold``: the points within ``WITHHELD`` of the protrusion are taken out of every
    frame acquired while gazing or within the trigger distance of an attention region."""
    sim = Simulator(world_from_dict(WORLD, "<approach>"), seed=seed)
    cfg = Config(robot="diablo", attention=AttentionParams(enabled=attention))
    lm = LocalMapper(robot=sim.profile, config=cfg, seed=seed)
    run = Run(lm)
    pitch: float | None = None
    route = np.array([[2.0, 0.0]])
    for k in range(APPROACH + RETREAT):
        x, y, _ = sim.xy_yaw
        if not attention and x >= 0.5:  # plain GNG-DT: the same stand-off, scripted
            cap = 0.0 if k < APPROACH else None
        else:
            cap = lm.speed_limit(x, y, route) if k else None
        v = (0.3 if cap is None else min(0.3, cap)) if k < APPROACH else -0.3
        frame = sim.step(Command(v, 0.0, pitch))
        att = lm.map_.positions[lm.map_.attention]
        near = lm.gaze.nearest_distance(frame.position, att) <= lm.near_distance
        if withhold and (lm.gaze.gazing or near):
            keep = np.hypot(frame.points[:, 0] - BUMP[0], frame.points[:, 1] - BUMP[1]) > WITHHELD
            frame = Frame(points=frame.points[keep], pose=frame.pose, stamp=frame.stamp,
                          sensor_pose=frame.sensor_pose)  # fmt: skip
        u = lm.process(frame)
        assert u is not None
        pitch = u.pitch_command
        run.region_distance.append(lm.gaze.nearest_distance(frame.position, u.attention))
        run.gazing.append(u.gazing)
        run.pitch_deg.append(math.degrees(sim.pitch))
        if k == APPROACH - 1:
            run.covered_after_approach = covered(lm)
    return run


@pytest.fixture(scope="module")
def gazed() -> Run:
    return approach(withhold=False)


@pytest.fixture(scope="module")
def withheld() -> Run:
    return approach(withhold=True)


@pytest.fixture(scope="module")
def plain() -> Run:
    return approach(withhold=False, attention=False)


def test_the_gaze_fires_within_the_trigger_distance_and_is_released_after(gazed: Run) -> None:
    g = np.array(gazed.gazing)
    d = np.array(gazed.region_distance)
    assert g[:APPROACH].any(), "the gaze never fired on the approach"
    first = int(np.argmax(g))
    assert d[first] <= 0.5 + 1e-9, f"fired {d[first]:.2f} m from the attention region"
    assert np.all(~g[:first]), "no gaze before the region came within 0.5 m"
    assert max(gazed.pitch_deg[:APPROACH]) == pytest.approx(15.0, abs=0.5)
    assert not g[-1] and gazed.pitch_deg[-1] == pytest.approx(0.0), "released after backing off"
    assert d[-1] > 0.6 or not np.isfinite(d[-1])


def test_the_robot_stops_where_the_gaze_fires(gazed: Run) -> None:
    lm = gazed.local
    assert lm.config.gaze.stop_s > 0.0
    g = np.array(gazed.gazing[:APPROACH])
    assert g.sum() >= 10, f"the gaze looked for {g.sum()} frames only"


def test_relearning_on_the_gaze_points_resolves_the_protrusion(gazed: Run) -> None:
    assert gazed.covered_after_approach >= 1, "no non-traversable node on the 50 mm protrusion"


def test_the_resolved_protrusion_stays_an_obstacle_while_the_robot_backs_away(gazed: Run) -> None:
    """Backing off 1.2 m, the coarse far view erodes the map's non-traversable nodes on
    the protrusion (measured: gone 15-25 frames into the retreat); the obstacle set the
    navigator vetoes on holds what close data resolved (``local/resolved.py``)."""
    obs = gazed.local.obstacle_points()
    on = np.all(np.abs(obs[:, :2] - BUMP) < 0.1, axis=1) & (obs[:, 2] <= 0.1)
    assert on.sum() >= 1, "the resolved 50 mm protrusion was lost after the retreat"


def test_withholding_the_gaze_points_leaves_it_unresolved(withheld: Run) -> None:
    """Everything else equal (seed, script, far frames), relearning without the points
    acquired while gazing or within the trigger distance resolves nothing."""
    assert withheld.covered_after_approach == 0, "resolved without the gaze's points"
    assert attention_near(withheld.local) >= 1, "the attention node near it must remain"


def test_plain_gng_dt_absorbs_the_protrusion_that_attention_resolves(
    gazed: Run, plain: Run
) -> None:
    """The paper's premise: without attention the 50 mm protrusion is absorbed into the
    floor's planes, seen from the same stand-off (the node counts of Table 1 are the
    experiment's)."""
    assert plain.covered_after_approach == 0, "plain GNG-DT resolved the 50 mm protrusion"
    assert gazed.covered_after_approach >= 1
