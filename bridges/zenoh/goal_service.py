"""The goal and cancel queryables of one robot: JSON in, ``Navigator`` goals, JSON out.

Transport-agnostic: ``on_goal``/``on_cancel`` take anything shaped like a Zenoh query
(``payload``, ``key_expr``, ``reply``). Every refusal is answered with its reason and
counted; nothing raised by one request stops the service.
"""

from __future__ import annotations

import logging
import math
import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from topo_nav.bridges.zenoh.goals import GoalRequestError, answer, parse_cancel, parse_goal
from topo_nav.bridges.zenoh.sharing import RateLimitedLog

if TYPE_CHECKING:
    from topo_nav.navigation.goal import GoalHandle

log = logging.getLogger("topo_nav.zenoh")
MAX_HANDLES = 64  # goal ids remembered for cancel and status


class GoalService:
    """Goals for ``stack`` (a ``topo_nav.navigation.stack.NavStack``: its ``go_to`` plans
    on the fleet map as it is when the goal comes) in ``frame_id``.

    Args:
        can_drive: False when the node has no robot to move (no simulator): every goal
            is refused with that reason.
    """

    def __init__(
        self,
        *,
        stack: Any,
        frame_id: str,
        can_drive: bool,
        fleet_frame: str | None = None,
        to_own: Callable[[], NDArray[np.float64] | None] | None = None,
    ) -> None:
        self.stack = stack
        self.frame_id = frame_id
        self.can_drive = can_drive
        # goals in the fleet frame are converted with own <- fleet (None: not aligned)
        self.fleet_frame = fleet_frame if fleet_frame != frame_id else None
        self.to_own = to_own
        self.counts = {"goals": 0, "goals_refused": 0, "cancels": 0, "cancels_refused": 0}
        self.external: GoalHandle | None = None  # the last goal that came over Zenoh
        self._handles: OrderedDict[int, GoalHandle] = OrderedDict()
        self._next = 1
        self._lock = threading.Lock()
        self._log = RateLimitedLog(log)

    def remember(self, handle: GoalHandle) -> int:
        """A new goal id for ``handle`` (the oldest ids are forgotten past MAX_HANDLES)."""
        with self._lock:
            gid = self._next
            self._next += 1
            self._handles[gid] = handle
            while len(self._handles) > MAX_HANDLES:
                self._handles.popitem(last=False)
            return gid

    def id_of(self, handle: GoalHandle | None) -> int | None:
        with self._lock:
            return next((g for g, h in self._handles.items() if h is handle), None)

    @staticmethod
    def _payload(query: Any) -> bytes | None:
        return query.payload.to_bytes() if query.payload is not None else None

    def on_goal(self, query: Any) -> None:
        from topo_nav.navigation.goal import GoalStatus

        self.counts["goals"] += 1
        try:
            if not self.can_drive:
                raise GoalRequestError("no sensor source: run the node with --sim to navigate")
            others = (self.fleet_frame,) if self.fleet_frame and self.to_own else ()
            req = parse_goal(self._payload(query), frame_id=self.frame_id, other_frames=others)
            goal = np.asarray(req.as_array(), np.float64)
            z = req.z
            if req.frame != self.frame_id:
                goal, z = self._from_fleet(goal, z)
            handle = self.stack.go_to(goal, z=z)
            gid = self.remember(handle)
            self.external = handle
            if handle.status is GoalStatus.REJECTED:
                result = handle.result
                raise GoalRequestError(result.reason if result is not None else "rejected")
            query.reply(query.key_expr, answer(True, gid, handle.status.value))
        except GoalRequestError as exc:
            self.counts["goals_refused"] += 1
            self._log.warning("goal_refused", f"goal refused: {exc}")
            query.reply(query.key_expr, answer(False, None, str(exc)))
        except Exception as exc:  # keep serving whatever happens in one request
            self.counts["goals_refused"] += 1
            log.exception("goal request failed")
            query.reply(query.key_expr, answer(False, None, f"internal error: {exc}"))

    def _from_fleet(
        self, goal: NDArray[np.float64], z: float | None
    ) -> tuple[NDArray[np.float64], float | None]:
        """The goal (x, y[, yaw]) and its height in this robot's frame."""
        assert self.to_own is not None
        t = self.to_own()
        if t is None:
            raise GoalRequestError(
                f"goal: this robot is not aligned to the fleet frame {self.fleet_frame!r} yet"
            )
        xy = t[:2, :2] @ goal[:2] + t[:2, 3]
        own_z = None if z is None else float(z + t[2, 3])  # the fleet frame turns about z only
        if len(goal) == 3:
            return np.array([*xy, goal[2] + math.atan2(t[1, 0], t[0, 0])]), own_z
        return np.asarray(xy, np.float64), own_z

    def on_cancel(self, query: Any) -> None:
        self.counts["cancels"] += 1
        try:
            gid = parse_cancel(self._payload(query))
            with self._lock:
                if gid is None:
                    gid = next(reversed(self._handles), None)
                handle = self._handles.get(gid) if gid is not None else None
            if handle is None or handle.done:
                raise GoalRequestError(f"cancel: no active goal with id {gid}")
            handle.cancel()
            query.reply(query.key_expr, answer(True, gid, "canceled"))
        except GoalRequestError as exc:
            self.counts["cancels_refused"] += 1
            query.reply(query.key_expr, answer(False, None, str(exc)))
        except Exception as exc:
            self.counts["cancels_refused"] += 1
            log.exception("cancel request failed")
            query.reply(query.key_expr, answer(False, None, f"internal error: {exc}"))


__all__ = ["MAX_HANDLES", "GoalService"]
