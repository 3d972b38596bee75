"""``Navigator``: the goal API, path following and event-driven replanning.

    nav = Navigator(mapper=mapper, robot=profile, params=NavigatorParams(), planner=planner)
    handle = nav.go_to((7.0, 0.0))          # (x, y), (x, y, yaw) or a 4×4 pose
    while not handle.done:
        frame = sim.step(cmd); mapper.process(frame)   # map events reach nav at once
        cmd = nav.step(frame.pose, frame.stamp)        # pure pursuit along the plan
    handle.status, handle.result.reason, handle.feedback.replans

One goal at a time: a new goal preempts the old one (CANCELED, "preempted"), as Nav2
does. The plan is checked on every map-change event of the mapper: a node of the rest of
the path deleted, an edge removed, or a new obstacle within the clearance makes it
invalid and forces a replan (an unreachable goal then aborts with the planning error);
a plan that became clearly cheaper (a layout change opened a shorter route) replaces a
valid one; a sub-goal plan is refreshed as the map grows. Small obstacles from a local
source veto the global edges they block (the plan is re-checked after a veto's replan, so
it is clear of them within the same step), and a speed-limit source caps the forward
speed (the local layer slows the robot near attention nodes). Every method is thread
safe.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from topo_nav.core.command import STOP, Command
from topo_nav.core.params.navigation import NavigatorParams
from topo_nav.core.pose import xy_yaw
from topo_nav.core.robots import RobotProfile
from topo_nav.navigation.follower import PathFollower
from topo_nav.navigation.goal import GoalFeedback, GoalHandle, GoalResult, GoalStatus, run_callbacks
from topo_nav.navigation.replan import (
    arc_hits,
    is_better,
    points_near_path,
    progress_index,
    segment_distance,
    vetoed_edges,
)
from topo_nav.navigation.source import LocalObstacleSource, MapProvider, SpeedLimitSource
from topo_nav.planners import (
    Embodiment,
    GoalNotOnMap,
    NoPathFound,
    Plan,
    Planner,
    PlannerParams,
    PlanningError,
    get_planner,
)
from topo_nav.planners.snapping import PoseRequest, parse_pose

__all__ = [
    "GoalFeedback",
    "GoalHandle",
    "GoalResult",
    "GoalStatus",
    "Navigator",
    "embodiment_of",
    "make_planner",
]

log = logging.getLogger(__name__)
Calls = list[Callable[[], None]]
# a replan after a veto may route over another edge near the same obstacle: re-check
# the new plan this many times within the step
_VETO_ROUNDS = 4
# default local-veto clearance beyond half the robot's width (m), see NavigatorParams
_LOCAL_MARGIN = 0.1
# when no plan keeps that clearance, edges passing at least this beyond the footprint's
# circumradius are allowed again (m): the body can still turn there
_TIGHT_MARGIN = 0.03
# a detour on the local map is replanned this often (s) while the vetoes hold the robot
_DETOUR_EVERY_S = 1.0
# the command's arc is swept with the footprint this far ahead (s) and this much grown
# (m) against the local obstacles: pure pursuit cuts corners, and a plan clear of a small
# obstacle does not make the arc from where the robot stands clear of it. The margin:
# a non-traversable node stands for the surface round it (relearned nodes are 5 cm
# apart; a 10 cm protrusion's near edge lay 6-7 cm from its nearest node), plus 2 cm
_SWEEP_S = 0.5
_SWEEP_MARGIN = 0.08
# yaw rate (rad/s) of the turn on the spot when the arc ahead is blocked, and the speed
# (m/s) of backing off when the turn is blocked too
_SWEEP_TURN = 0.4
_BACK_OFF = 0.1


class Navigator:
    """Goal API + replanning + pure pursuit for one robot (see the module docstring).

    Args:
        mapper: the map provider (``GlobalMapper``, ``MapSource``, or anything with
            ``map_`` and ``subscribe``); its ``lock`` is used when it has one.
        robot: the robot profile (speed limits, width).
        params: navigator parameters.
        planner: a ``topo_nav.planners`` planner.
        local: optional local obstacle source (small obstacles veto global edges).
        speed_limit: optional speed-limit source (the forward speed is capped to what it
            returns; the yaw rate is scaled with it, so the arc stays the same).
    """

    def __init__(
        self,
        *,
        mapper: MapProvider,
        robot: RobotProfile,
        params: NavigatorParams | None = None,
        planner: Planner,
        local: LocalObstacleSource | None = None,
        speed_limit: SpeedLimitSource | None = None,
    ) -> None:
        self.mapper = mapper
        self.robot = robot
        self.params = params or NavigatorParams()
        self.planner = planner
        self.local = local
        self.speed_limit = speed_limit
        self._map_lock: Any = getattr(mapper, "lock", None) or threading.RLock()
        self._lock = threading.RLock()
        p = self.params
        self.max_linear = p.max_linear or robot.speed.max_linear
        self.follower = PathFollower(
            lookahead=p.lookahead,
            max_linear=self.max_linear,
            max_angular=p.max_angular or robot.speed.max_angular,
            turn_in_place=math.radians(p.turn_in_place_deg),
            max_decel=robot.speed.max_linear_accel,
            # with a local layer its footprint sweep of each command guards the swing
            # near obstacles; the bound on top turned DIABLO on the spot into a bump
            max_deviation=self._turn_margin() if local is None else None,
        )
        self.plan: Plan | None = None
        self._handle: GoalHandle | None = None
        self._pose: tuple[float, float, float] | None = None
        self._pose4: NDArray[np.float64] | None = None
        self._stamp = math.nan
        self._reset_goal_state()
        self.last_replan_ms = math.nan
        self.counts = {"map_events": 0, "replans_forced": 0, "replans_better": 0, "vetoes": 0,
                       "detours": 0, "sweep_stops": 0}  # fmt: skip
        self._unsubscribe = mapper.subscribe(self._on_map_update)

    def _reset_goal_state(self) -> None:
        self.plan = None
        self._progress = 0
        self._replans = 0
        self._driven = 0.0
        self._last_plan_stamp = -math.inf
        self._stall_since: float | None = None
        self._blocked: dict[tuple[int, int], float] = {}
        self._block_gap: dict[tuple[int, int], float] = {}  # obstacle to edge, m
        # local obstacle points on the drivable path (until when): every graph edge and
        # shortcut near them is left out of the next plans (the shortcut and the
        # ground-support links cut between nodes, past the vetoed edges)
        self._blocked_points: list[tuple[NDArray[np.float64], float]] = []
        self._detour: NDArray[np.float64] | None = None  # local-map path while held
        self._detour_stamp: float | None = None
        self._veto_hold_since: float | None = None
        self._visited: set[int] = set()  # sub-goal nodes reached while exploring

    # ------------------------------------------------------------------ public API
    @property
    def goal(self) -> GoalHandle | None:
        """The current (or last) goal handle."""
        return self._handle

    @property
    def held_by_veto(self) -> bool:
        """The robot is stopped because local vetoes cut every way on (see
        ``_held_by_veto``)."""
        return self._veto_hold_since is not None

    @property
    def clearance(self) -> float:
        return float(getattr(self.planner, "clearance", self.robot.half_width))

    def _turn_margin(self) -> float | None:
        """How far (m) the follower may swing off a path the planner kept ``clearance``
        from obstacles: the clearance less the footprint's half-diagonal (the reach of a
        turning box); ``None`` when nothing is left (the clearance alone decides)."""
        fp = self.robot.footprint
        margin = self.clearance - math.hypot(0.5 * fp.length, 0.5 * fp.width)
        return margin if margin > 0.0 else None

    def close(self) -> None:
        """Stop listening to the mapper and cancel the active goal."""
        self._unsubscribe()
        if self._handle is not None:
            self._handle.cancel()

    def go_to(self, goal: ArrayLike | PoseRequest, *, z: float | None = None) -> GoalHandle:
        """Start a goal: (x, y), (x, y, yaw), a 4×4 pose or a ``PoseRequest``. Preempts
        the active goal. A height (``z``, a 4×4's translation, ``PoseRequest.z``) names
        the level of a multi-level map the goal is on; without one the goal takes the
        level nearest the robot's.

        A bad goal (NaN, wrong shape, no map yet, farther than ``explore_radius`` from the
        map, inside an obstacle, unreachable) comes back REJECTED with its reason. Before
        the first ``step`` the robot's pose is unknown: the goal stays PENDING, is planned
        in that ``step`` and, if planning fails then, ends ABORTED with the reason.
        """
        calls: Calls = []
        with self._map_lock, self._lock:
            try:
                req = parse_pose(goal, "goal", GoalNotOnMap)
                if z is not None:
                    req = parse_pose(PoseRequest(req.xy, float(z), req.yaw), "goal", GoalNotOnMap)
            except GoalNotOnMap as exc:
                handle = GoalHandle(np.full(2, np.nan), self._cancel)
                calls += handle._finish(self._result(GoalStatus.REJECTED, str(exc), exc))
                run_callbacks(calls)
                return handle
            vec = req.xy if req.yaw is None else np.array([*req.xy, req.yaw])
            handle = GoalHandle(vec, self._cancel, req.z)
            if self._handle is not None and not self._handle.done:
                calls += self._end(GoalStatus.CANCELED, "preempted")
            self._handle = handle
            self._reset_goal_state()
            error = self._check_goal(req)
            if error is not None:
                calls += self._end(GoalStatus.REJECTED, str(error), error)
            elif self._pose is not None:
                try:
                    self._adopt(self._make_plan(), initial=True)
                    handle._activate()
                except PlanningError as exc:
                    calls += self._end(GoalStatus.REJECTED, str(exc), exc)
        run_callbacks(calls)
        return handle

    def cancel(self) -> None:
        """Cancel the active goal, if any."""
        if self._handle is not None:
            self._handle.cancel()

    def set_params(self, params: NavigatorParams) -> None:
        """Swap the parameters at run time (speeds, tolerances, periods; the ROS 2
        node's ``ros2 param set``): they are read at each step."""
        with self._lock:
            self.params = params
            self.max_linear = params.max_linear or self.robot.speed.max_linear
            f = self.follower
            f.lookahead, f.max_linear = params.lookahead, self.max_linear
            f.max_angular = params.max_angular or self.robot.speed.max_angular
            f.turn_in_place = math.radians(params.turn_in_place_deg)

    def replan(self, reason: str = "requested") -> None:
        """Plan the active goal again from the last pose, now (a relocalization moved
        the robot in the map); a failure aborts the goal with the planning error."""
        calls: Calls = []
        with self._map_lock, self._lock:
            h = self._handle
            if h is None or h.status is not GoalStatus.ACTIVE or self._pose4 is None:
                return
            try:
                self._adopt(self._make_plan())
                self.counts["replans_forced"] += 1
            except PlanningError as exc:
                calls += self._end(GoalStatus.ABORTED, f"replanning ({reason}) failed: {exc}", exc)
        run_callbacks(calls)

    def step(self, pose: ArrayLike, stamp: float) -> Command:
        """The command for the robot at ``pose`` (4×4, or x, y, yaw) at time ``stamp`` (s)."""
        x, y, yaw = xy_yaw(pose)
        calls: Calls = []
        with self._map_lock, self._lock:
            cmd = self._step(x, y, yaw, np.asarray(pose, np.float64), float(stamp), calls)
        run_callbacks(calls)
        return cmd

    # ------------------------------------------------------------------ internals
    def _result(
        self, status: GoalStatus, reason: str, error: Exception | None = None
    ) -> GoalResult:
        pose = np.array(self._pose) if self._pose is not None else np.full(3, np.nan)
        return GoalResult(status, reason, error, pose, self._driven, self._replans)

    def _end(self, status: GoalStatus, reason: str, error: Exception | None = None) -> Calls:
        h = self._handle
        if h is None or h.done:
            return []
        if status is not GoalStatus.SUCCEEDED:
            log.info("goal %s %s: %s", h.goal.tolist(), status.value, reason)
        return h._finish(self._result(status, reason, error))

    def _cancel(self, handle: GoalHandle) -> None:
        with self._lock:
            calls = self._end(GoalStatus.CANCELED, "canceled") if handle is self._handle else []
        run_callbacks(calls)

    def _check_goal(self, req: PoseRequest) -> PlanningError | None:
        graph_of = getattr(self.planner, "graph", None)
        if graph_of is None:
            return None
        g = graph_of(self.mapper.map_)
        if g.n_nodes == 0:
            return GoalNotOnMap("no map yet: the map has no traversable nodes")
        d = float(np.min(np.hypot(*(g.pos[:, :2] - req.xy).T)))
        if d > self.params.explore_radius:
            return GoalNotOnMap(
                f"goal ({req.xy[0]:.2f}, {req.xy[1]:.2f}) is off the map: {d:.2f} m from the "
                f"nearest traversable node (explore radius {self.params.explore_radius:.2f} m)"
            )
        return None

    def _make_plan(self) -> Plan:
        h = self._handle
        assert h is not None and self._pose4 is not None
        now = self._stamp
        blocked = frozenset(e for e, until in self._blocked.items() if until > now)
        goal = self._goal_request(h)
        points = self._live_points()
        tight = self._tight(blocked)
        visited = frozenset(self._visited)
        # the vetoed edges, then only those the body cannot squeeze past (on a coarse
        # map the full local clearance can cut every way round a small obstacle); the
        # visited frontiers, then through them again when they cut the way to the goal
        tries = [(blocked, visited)]
        if tight is not None:
            tries.append((tight, visited))
        if visited:
            tries += [
                (b, frozenset[int]()) for b in ([blocked] if tight is None else [blocked, tight])
            ]
        error: NoPathFound | None = None
        for edges, nodes in tries:
            try:
                return self.planner.plan(
                    self.mapper.map_, self._pose4, goal, blocked_edges=edges or None,
                    blocked_nodes=nodes or None, blocked_points=points, explore=True,
                )  # fmt: skip
            except NoPathFound as exc:
                error = error or exc
        assert error is not None
        raise error

    def _tight(self, blocked: frozenset[tuple[int, int]]) -> frozenset[tuple[int, int]] | None:
        """The vetoed edges a local obstacle lies within the footprint's circumradius
        plus ``_TIGHT_MARGIN`` of (``None`` when that keeps them all)."""
        limit = self.robot.footprint.radius + _TIGHT_MARGIN
        tight = frozenset(e for e in blocked if self._block_gap.get(e, 0.0) < limit)
        return None if tight == blocked else tight

    def _live_points(self) -> NDArray[np.float64] | None:
        """(P, 3) the local obstacle points still blocking, or None."""
        live = [p for p, until in self._blocked_points if until > self._stamp]
        return np.vstack(live) if live else None

    def _path_blocked_by_points(self) -> bool:
        """A blocking local obstacle point lies on the drivable path ahead."""
        pts = self._live_points()
        if pts is None or self.plan is None or self._pose is None:
            return False
        here = np.array(self._pose[:2])
        hit = points_near_path(
            pts, self.plan.poses[:, :2], here, self.params.local_horizon, self.clearance
        )
        return bool(hit.any())

    @staticmethod
    def _goal_request(h: GoalHandle) -> ArrayLike | PoseRequest:
        """What the planner gets: the goal vector, or with a height a ``PoseRequest``."""
        if h.z is None:
            return h.goal
        yaw = float(h.goal[2]) if len(h.goal) == 3 else None
        return PoseRequest(h.goal[:2].copy(), h.z, yaw)

    def _level_reached(self, h: GoalHandle) -> bool:
        """A goal with a height is reached on its level only (under a platform is not on
        it)."""
        if h.z is None or self._pose4 is None:
            return True
        params = getattr(self.planner, "params", None)
        tol = float(getattr(params, "level_tolerance", 0.5))
        return abs(float(self._pose4[2, 3]) - h.z) <= tol

    def _adopt(self, plan: Plan, *, initial: bool = False) -> None:
        self.plan = plan
        xy = plan.poses[:, :2]
        h = self._handle
        assert h is not None
        gap = float(np.hypot(*(xy[-1] - h.goal[:2])))
        if gap > 1e-6 and (not plan.subgoal or self._last_mile_clear(xy[-1], gap)):
            xy = np.vstack([xy, h.goal[None, :2]])  # the exact goal off the last node
        self.follower.set_path(xy)
        self._progress = 0
        self._last_plan_stamp = self._stamp
        self._stall_since = None
        self._veto_hold_since = None
        self._detour, self._detour_stamp = None, None
        if not plan.subgoal:
            self._visited.clear()  # the goal is known: frontiers no longer matter
        if not initial:
            self._replans += 1

    def _last_mile_clear(self, end: NDArray[np.float64], gap: float) -> bool:
        """A goal in unknown space within ``last_mile`` of the sub-goal is driven to
        straight when no obstacle node is within the clearance of that segment (the
        sensor sees the ground ahead before the robot gets there; the map then replans)."""
        graph_of = getattr(self.planner, "graph", None)
        if graph_of is None or gap > self.params.last_mile or self._handle is None:
            return False
        from topo_nav.planners.clearance import wall_segments
        from topo_nav.planners.snapping import segment_clear

        m = self.mapper.map_
        g = graph_of(m)
        return segment_clear(g, end, self._handle.goal[:2], self.clearance, wall_segments(m, g))

    def _remaining_ids(self) -> NDArray[np.int64]:
        assert self.plan is not None
        return self.plan.node_ids[max(self._progress - 1, 0) :]

    def _better(self, new: Plan, cost_now: float) -> bool:
        assert self.plan is not None and self._handle is not None
        return is_better(self.plan, new, cost_now, self._handle.goal[:2], self.params)

    def _evaluate(self, *, refresh: bool, calls: Calls) -> None:
        """Check the plan against the map now; replan when it is invalid, and when
        ``refresh`` (the topology changed, a sub-goal, the fallback timer) adopt a
        clearly better plan."""
        h = self._handle
        if (
            h is None
            or h.status is not GoalStatus.ACTIVE
            or self.plan is None
            or self._pose4 is None
        ):
            return
        t0 = time.perf_counter()
        path_cost = getattr(self.planner, "path_cost", None)
        ids = self._remaining_ids()
        cost_now = path_cost(self.mapper.map_, ids) if path_cost else None
        if cost_now is not None and self._blocked:
            live = {e for e, until in self._blocked.items() if until > self._stamp}
            hops = zip(ids[:-1].tolist(), ids[1:].tolist(), strict=True)
            if any((a, b) in live or (b, a) in live for a, b in hops):
                cost_now = None  # a local obstacle vetoed an edge of the path
        if cost_now is not None and self._path_blocked_by_points():
            cost_now = None  # ... or lies on the drivable path between the nodes
        if cost_now is None:
            try:
                self._adopt(self._make_plan())
                self.counts["replans_forced"] += 1
            except PlanningError as exc:
                if not self._held_by_veto():
                    calls += self._end(GoalStatus.ABORTED, f"replanning failed: {exc}", exc)
                return
        elif refresh or self.plan.subgoal:
            self._veto_hold_since = None  # the plan is valid again: nothing holds the robot
            try:
                new = self._make_plan()
            except PlanningError:
                return  # the current plan is still valid
            self._last_plan_stamp = self._stamp
            if self._better(new, cost_now):
                self._adopt(new)
                self.counts["replans_better"] += 1
            else:
                return
        else:
            return
        self.last_replan_ms = 1e3 * (time.perf_counter() - t0)

    def _held_by_veto(self) -> bool:
        """A replan failed while local vetoes block edges: on a sparse map they can cut
        every way on for a while (the map grows, the blocks expire), so the robot takes
        a detour on the local map (or stands) and replans every step for up to
        ``local_block_s`` before the goal aborts."""
        if not any(until > self._stamp for until in self._blocked.values()):
            return False
        if self._veto_hold_since is None:
            self._veto_hold_since = self._stamp
        if self._detour is not None:
            return True  # driving round the obstacle on the local map
        return self._stamp - self._veto_hold_since < self.params.local_block_s

    def _on_map_update(self, update: Any) -> None:
        calls: Calls = []
        with self._lock:
            self.counts["map_events"] += 1
            refresh = bool(getattr(update, "topology_changed", True))
            self._evaluate(refresh=refresh, calls=calls)
        run_callbacks(calls)

    def _local_veto(self) -> bool:
        """Block the global edges ahead that a local obstacle sits on; True if any new."""
        if self.local is None or self.plan is None:
            return False
        pts = np.asarray(self.local.obstacle_points(), np.float64).reshape(-1, 3)
        if len(pts) == 0:
            return False
        start = max(self._progress - 1, 0)
        ahead = self.plan.positions[start:].copy()
        if self._pose is not None:  # what is driven starts at the robot, not at a node
            ahead[0, :2] = self._pose[:2]
        lc = self.params.local_clearance
        clearance = self.robot.footprint.radius + _LOCAL_MARGIN if lc is None else lc
        hits = vetoed_edges(
            pts, self.plan.node_ids[start:], ahead, self.params.local_horizon, clearance
        )
        new = False
        for edge, gap in hits.items():
            new |= edge not in self._blocked or self._blocked[edge] <= self._stamp
            self._blocked[edge] = self._stamp + self.params.local_block_s
            self._block_gap[edge] = gap
        here = np.array(self._pose[:2]) if self._pose is not None else pts[0, :2]
        on_path = points_near_path(
            pts, self.plan.poses[:, :2], here, self.params.local_horizon, self.clearance
        )
        if on_path.any():
            self._blocked_points = [
                (p, until) for p, until in self._blocked_points if until > self._stamp
            ]
            self._blocked_points.append((pts[on_path], self._stamp + self.params.local_block_s))
            new = True
            # every graph edge near them, not only the plan's: the ground-support links
            # give many parallel ways past one obstacle, more than the veto rounds
            for edge, gap in self._edges_near(pts[on_path], clearance).items():
                if self._blocked.get(edge, -math.inf) <= self._stamp:
                    self._blocked[edge] = self._stamp + self.params.local_block_s
                    self._block_gap[edge] = gap
        if new:
            self.counts["vetoes"] += 1
        return new

    def _edges_near(
        self, pts: NDArray[np.float64], clearance: float
    ) -> dict[tuple[int, int], float]:
        """{(id, id): xy gap} of the planning graph's edges within ``clearance`` of the
        points (P, 3) (the planner's cached graph; none for a planner without one)."""
        graph_of = getattr(self.planner, "graph", None)
        if graph_of is None or len(pts) == 0:
            return {}
        from topo_nav.planners.graph_rules import csr_pairs

        g = graph_of(self.mapper.map_)
        pairs = csr_pairs(g.indptr, g.indices)
        if len(pairs) == 0:
            return {}
        a, b = g.pos[pairs[:, 0], :2], g.pos[pairs[:, 1], :2]
        # an edge within the clearance of a point has an end within it plus its length
        reach = clearance + float(np.hypot(*(b - a).T).max())
        tree = g.tree()
        near = np.zeros(g.n_nodes, bool)
        for p in pts:
            near[np.asarray(tree.query_ball_point(p[:2], reach), np.int64)] = True
        keep = near[pairs[:, 0]] | near[pairs[:, 1]]
        pairs, a, b = pairs[keep], a[keep], b[keep]
        if len(pairs) == 0:
            return {}
        gap = segment_distance(pts[:, :2], a, b).min(axis=0)
        return {
            (int(g.ids[pairs[k, 0]]), int(g.ids[pairs[k, 1]])): float(gap[k])
            for k in np.flatnonzero(gap < clearance).tolist()
        }

    def _detour_command(self, x: float, y: float, yaw: float) -> Command:
        """While local vetoes cut every way on the global map: follow a detour planned on
        the local map (``local.map_``, when the local source has one) towards the goal,
        as far as that map reaches, until a global plan is found again; else stand."""
        local_map = getattr(self.local, "map_", None)
        h = self._handle
        if local_map is None or h is None or self._pose4 is None:
            return STOP
        if self._detour_stamp is None or self._stamp - self._detour_stamp >= _DETOUR_EVERY_S:
            self._detour_stamp = self._stamp
            try:
                detour = self.planner.plan(local_map, self._pose4, h.goal, explore=True)
            except PlanningError:
                self._detour = None
            else:
                self._detour = detour.poses[:, :2]
                self.follower.set_path(self._detour)
                self.counts["detours"] += 1
        if self._detour is None:
            return STOP
        return self._guarded(self._capped(self.follower.command(x, y, yaw), x, y), x, y, yaw)

    def _guarded(self, cmd: Command, x: float, y: float, yaw: float) -> Command:
        """``cmd`` unless its arc (a turn on the spot included) sweeps the footprint over a
        local obstacle or an unresolved attention region (its disc S_i holds the
        deviating points, so the node grown by r_pos + the margin; the local source's
        ``unresolved_regions``, when it has them) within ``_SWEEP_S``: then a
        turn on the spot the way it was turning, else backing straight off at
        ``_BACK_OFF`` m/s, whichever is clear first, else a stop. The pitch set-point
        is kept."""
        if self.local is None or (cmd.linear <= 0.0 and cmd.angular == 0.0):
            return cmd
        pts = self.local.obstacle_points()
        regions = getattr(self.local, "unresolved_regions", None)  # the LocalMapper's
        att, radius = regions() if regions is not None else (np.zeros((0, 3)), 0.0)
        fp = self.robot.footprint

        def hits(v: float, w: float) -> bool:
            pose = (x, y, yaw)
            return arc_hits(pts, pose, v, w, length=fp.length, width=fp.width,
                            horizon_s=_SWEEP_S, margin=_SWEEP_MARGIN) or arc_hits(
                att, pose, v, w, length=fp.length, width=fp.width, horizon_s=_SWEEP_S,
                margin=radius + _SWEEP_MARGIN)  # fmt: skip

        if not hits(cmd.linear, cmd.angular):
            return cmd
        self.counts["sweep_stops"] += 1
        if cmd.linear > 0.0 and abs(cmd.angular) > 1e-3:
            w = math.copysign(max(abs(cmd.angular), _SWEEP_TURN), cmd.angular)
            if not hits(0.0, w):
                return Command(0.0, w, cmd.pitch)
        if not hits(-_BACK_OFF, 0.0):
            return Command(-_BACK_OFF, 0.0, cmd.pitch)
        return Command(0.0, 0.0, cmd.pitch)

    def _capped(self, cmd: Command, x: float, y: float) -> Command:
        """``cmd`` with its forward speed capped by the speed-limit source (the yaw rate
        scaled alike, so the arc is kept; a turn on the spot is left alone)."""
        if self.speed_limit is None or cmd.linear <= 0.0:
            return cmd
        ahead = self.follower.path[self.follower.segment + 1 :]
        cap = self.speed_limit.speed_limit(x, y, ahead)
        if cap is None or cmd.linear <= cap:
            return cmd
        k = max(cap, 0.0) / cmd.linear
        return Command(cmd.linear * k, cmd.angular * k, cmd.pitch)

    def _next_frontier(self) -> bool:
        """At a sub-goal: mark it visited and head for the next frontier (frontier
        exploration, greedy on the distance to the goal); True when there is one."""
        assert self.plan is not None
        end = int(self.plan.node_ids[-1])
        if end in self._visited or len(self._visited) >= self.params.max_frontiers:
            return False
        self._visited.add(end)
        try:
            new = self._make_plan()
        except PlanningError:
            return False
        if new.subgoal and int(new.node_ids[-1]) in self._visited:
            return False
        self._adopt(new)
        return True

    def _update_progress(self, x: float, y: float) -> None:
        assert self.plan is not None
        window = 2.0 * self.params.lookahead + 1.0
        self._progress = progress_index(self.plan.positions, self._progress, x, y, window)

    def _step(
        self, x: float, y: float, yaw: float, pose: NDArray[np.float64], stamp: float, calls: Calls
    ) -> Command:
        h = self._handle
        if self._pose is not None and h is not None and h.status is GoalStatus.ACTIVE:
            self._driven += math.hypot(x - self._pose[0], y - self._pose[1])
        self._pose, self._stamp = (x, y, yaw), stamp
        if pose.shape == (4, 4):
            self._pose4 = pose.copy()
        else:
            c, s = math.cos(yaw), math.sin(yaw)
            self._pose4 = np.array([[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, 0], [0, 0, 0, 1.0]])
        if h is None or h.done:
            return STOP
        if h.status is GoalStatus.PENDING:
            try:
                self._adopt(self._make_plan(), initial=True)
                h._activate()
            except PlanningError as exc:
                calls += self._end(GoalStatus.ABORTED, str(exc), exc)
                return STOP
        vetoed = self._local_veto()  # runs every step: it also refreshes the blocks
        if vetoed or stamp - self._last_plan_stamp >= self.params.replan_fallback_s:
            self._evaluate(refresh=True, calls=calls)
        for _ in range(_VETO_ROUNDS if vetoed else 0):  # the new plan must be clear too
            if h.done or self.plan is None or not self._local_veto():
                break
            self._evaluate(refresh=True, calls=calls)
        if self._veto_hold_since is not None and not h.done:  # vetoes cut every way on
            self._evaluate(refresh=True, calls=calls)
            if self._veto_hold_since is not None:
                return self._detour_command(x, y, yaw)
        if h.done or self.plan is None:
            return STOP
        goal = h.goal
        if math.hypot(goal[0] - x, goal[1] - y) <= self.params.goal_tolerance and (
            self._level_reached(h)
        ):
            turn = None
            if len(goal) == 3:
                turn = self.follower.turn_to(yaw, float(goal[2]), self.params.yaw_tolerance)
            if turn is None:
                calls += self._end(GoalStatus.SUCCEEDED, "reached")
                return STOP
            return turn
        self._update_progress(x, y)
        cmd = self.follower.command(x, y, yaw)
        end = self.follower.path[-1]
        if self.plan.subgoal and math.hypot(end[0] - x, end[1] - y) <= self.params.goal_tolerance:
            cmd = STOP
            if self._next_frontier():
                cmd = self.follower.command(x, y, yaw)
            elif self._stall_since is None:
                self._stall_since = stamp
            elif stamp - self._stall_since >= self.params.stall_s:
                reason = (
                    f"goal ({goal[0]:.2f}, {goal[1]:.2f}) is in unknown space and no "
                    "frontier of the map leads closer to it"
                )
                calls += self._end(GoalStatus.ABORTED, reason, GoalNotOnMap(reason))
                return STOP
        cmd = self._guarded(self._capped(cmd, x, y), x, y, yaw)
        remaining = self.follower.remaining(x, y)
        fb = GoalFeedback(
            distance_remaining=remaining,
            eta=remaining / self.max_linear,
            replans=self._replans,
            current_node=int(self.plan.node_ids[min(self._progress, len(self.plan) - 1)]),
            pose=np.array([x, y, yaw]),
            subgoal=self.plan.subgoal,
            stamp=stamp,
        )
        calls += h._publish(fb)
        return cmd


def embodiment_of(robot: RobotProfile) -> Embodiment:
    """The planner's view of a robot profile (half width, step height, body height)."""
    return Embodiment(
        half_width=robot.half_width,
        max_step_height=robot.max_step_height,
        height=robot.footprint.height,
    )


def make_planner(robot: RobotProfile, params: PlannerParams, name: str | None = None) -> Planner:
    """``get_planner`` for ``robot`` (its width sets the default clearance)."""
    return get_planner(name, params, embodiment=embodiment_of(robot))
