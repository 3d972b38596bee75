"""``NavStack``: the one way to assemble and run topo-nav for one robot.

    stack = NavStack.from_config("crawler", load_config("run.yaml"), seed=0)
    handle = stack.go_to((6.5, 0.0, 0.0))
    while not handle.done:
        cmd = stack.tick(frame)            # map, local layer, navigator: one call a frame
    stack.map_.save("run.topomap")

Inside one ``tick``: ``GlobalMapper.process`` (ATC-DT, node deletion, the navigator's
event-driven replans run synchronously inside it), ``LocalMapper.process`` when the
robot runs the local layer (GNG-DT, attention nodes, gaze), then ``Navigator.step``
(pure pursuit; the local layer's small obstacles veto global edges and its attention
nodes on the route cap the speed); the gaze pitch rides on the returned ``Command``.
A middleware that receives scans and poses at different rates calls the two halves
itself: ``observe(frame)`` per scan and ``step(pose, stamp)`` per pose (the ROS 2 node
does).
"""

from __future__ import annotations

import logging
from dataclasses import replace

from numpy.typing import ArrayLike

from topo_nav.core.command import Command
from topo_nav.core.config import Config, load_config
from topo_nav.core.errors import TopoNavError
from topo_nav.core.events import MapUpdate
from topo_nav.core.frame import Frame
from topo_nav.core.robots import RobotProfile, load_profile
from topo_nav.local import LocalMapper, LocalUpdate, wants_local_layer
from topo_nav.mapping import GlobalMapper
from topo_nav.maps import TopoMap
from topo_nav.navigation.fleet_map import FleetMapProvider
from topo_nav.navigation.goal import GoalHandle
from topo_nav.navigation.navigator import Navigator, make_planner
from topo_nav.navigation.source import MapProvider
from topo_nav.planners import Planner, PoseRequest

log = logging.getLogger(__name__)

__all__ = ["NavStack"]


class NavStack:
    """Global mapper, optional local layer, planner and navigator of one robot.

    Build it with ``from_config``; the constructor takes already-built parts (tests,
    custom planners).

    Attributes:
        robot: the robot profile.
        config: the run's configuration.
        mapper: the ``GlobalMapper`` (its ``lock`` guards the map).
        local: the ``LocalMapper``, or ``None`` when the robot runs no local layer.
        planner: the global planner.
        navigator: the ``Navigator`` (goal API, replanning, path following); it plans
            on ``fleet_map`` with ``fleet.plan_on: fleet``, else on the mapper's map.
        last_update: the last accepted frame's ``MapUpdate`` (``None`` before one).
        last_local: the last ``LocalUpdate`` (``None`` without a local layer).
    """

    def __init__(
        self,
        *,
        robot: RobotProfile,
        config: Config,
        mapper: GlobalMapper,
        planner: Planner,
        navigator: Navigator,
        local: LocalMapper | None = None,
    ) -> None:
        self.robot = robot
        self.config = config
        self.mapper = mapper
        self.local = local
        self.planner = planner
        self.navigator = navigator
        self.last_update: MapUpdate | None = None
        self.last_local: LocalUpdate | None = None
        #: the planning map with ``fleet.plan_on: fleet`` (``None``: plans on the own map)
        self.fleet_map: FleetMapProvider | None = None

    @classmethod
    def from_config(
        cls,
        robot: RobotProfile | str,
        config: Config | str | None = None,
        *,
        seed: int = 0,
        robot_id: str = "robot",
        frame_id: str = "map",
        map_: TopoMap | None = None,
        planner: str | None = None,
        local_layer: bool | None = None,
    ) -> NavStack:
        """Assemble the stack for ``robot`` (a profile, a built-in name or a YAML path).

        Args:
            config: a ``Config``, the path of a config YAML, or ``None`` for the defaults.
            seed: seeds both learners (same frames + seed -> same maps and commands).
            robot_id: recorded on the map's nodes.
            frame_id: the world frame of frames, maps and goals.
            map_: continue on this map (one loaded from a file).
            planner: a planner registry name overriding ``config.planner.planner``.
            local_layer: run the local layer; ``None`` follows ``navigator.local_layer``
                (``auto``: robots with a controllable pitch).
        """
        profile = robot if isinstance(robot, RobotProfile) else load_profile(robot)
        if config is None:
            cfg = Config()
        elif isinstance(config, Config):
            cfg = config
        else:
            cfg = load_config(config)
        mapper = GlobalMapper(
            robot=profile, config=cfg, seed=seed, robot_id=robot_id, frame_id=frame_id, map_=map_
        )
        use_local = wants_local_layer(profile, cfg) if local_layer is None else local_layer
        local = None
        if use_local:
            local = LocalMapper(
                robot=profile, config=cfg, seed=seed, robot_id=robot_id, frame_id=frame_id
            )
        chosen = make_planner(profile, cfg.planner, planner)
        source: MapProvider = mapper
        fleet_map = None
        if cfg.fleet.plan_on == "fleet":
            fleet_map = FleetMapProvider(
                own=mapper, robot_id=robot_id, robot=profile, params=cfg.fleet,
                cos_nor=mapper.atc.cos_nor, contour_gap=mapper.atc.contour_gap,
            )  # fmt: skip
            source = fleet_map
        navigator = Navigator(
            mapper=source,
            robot=profile,
            params=cfg.navigator,
            planner=chosen,
            local=local,
            speed_limit=local,
        )
        stack = cls(
            robot=profile,
            config=cfg,
            mapper=mapper,
            planner=chosen,
            navigator=navigator,
            local=local,
        )
        stack.fleet_map = fleet_map
        return stack

    # ------------------------------------------------------------------ access
    @property
    def map_(self) -> TopoMap:
        """The global map (learned in place; hold ``lock`` to read it from another thread)."""
        return self.mapper.map_

    @property
    def lock(self) -> object:
        """The mapper's re-entrant lock (the navigator takes it too)."""
        return self.mapper.lock

    @property
    def frame_id(self) -> str:
        return self.mapper.frame_id

    # ------------------------------------------------------------------ per frame
    def observe(self, frame: Frame) -> MapUpdate | None:
        """Learn one frame in the global map and the local layer (no command).

        Returns the ``MapUpdate`` (``None`` when the mapper refused the frame; the
        reason is counted in ``mapper.stats``). The local layer's result is in
        ``last_local``.
        """
        update = self.mapper.process(frame)
        if update is not None:
            self.last_update = update
        if self.local is not None:
            self.last_local = self.local.process(frame)
        return update

    def step(self, pose: ArrayLike, stamp: float) -> Command:
        """The command for the robot at ``pose`` (4x4 or x, y, yaw) at ``stamp`` (s),
        carrying the gaze pitch of the last local update."""
        cmd = self.navigator.step(pose, stamp)
        pitch = self.last_local.pitch_command if self.last_local is not None else None
        return cmd if pitch is None else replace(cmd, pitch=pitch)

    def tick(self, frame: Frame) -> Command:
        """``observe(frame)`` then ``step(frame.pose, frame.stamp)``: one call a frame."""
        self.observe(frame)
        return self.step(frame.pose, frame.stamp)

    # ------------------------------------------------------------------ goals
    def go_to(self, goal: ArrayLike | PoseRequest, *, z: float | None = None) -> GoalHandle:
        """Start a goal ((x, y), (x, y, yaw), 4x4 or ``PoseRequest`` in ``frame_id``;
        ``z``: its height, the level of a multi-level map); preempts the last.

        With a fleet map, the goal is planned on the peers' maps and frames as they are
        when it comes (``FleetMapProvider.catch_up``), whoever sends it: a goal right
        after a new alignment or a peer's delta is otherwise planned on the previous
        fusion for up to ``fleet.refresh_s``. A fusion that fails is logged and the goal
        planned on the fleet map as it was."""
        if self.fleet_map is not None:
            try:
                self.fleet_map.catch_up()
            except TopoNavError as exc:
                log.warning("goal planned on the previous fleet map: %s", exc)
        return self.navigator.go_to(goal, z=z)

    def cancel(self) -> None:
        """Cancel the active goal, if any."""
        self.navigator.cancel()

    def close(self) -> None:
        """Stop the navigator listening to the mapper and cancel its goal."""
        self.navigator.close()
