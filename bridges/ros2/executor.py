"""A multi-threaded executor whose spin thread does not starve its own workers.

rclpy's ``MultiThreadedExecutor`` (Jazzy, rclpy 7.x) hands a ready callback to its thread
pool and at once looks for work again. Until a worker has *started* that callback, the
executor's generator yields it again as ready work and submits it again, without ever
blocking in ``rcl_wait``: the spin thread runs Python in a loop, holding the GIL, while the
worker it is waiting for needs the GIL to start (rclpy issue 1452, fixed upstream in
rclpy 10 by pull request 1547, which Jazzy does not have).

Measured on ``topo-nav bench --only ros2`` (2 cores, near idle): the spin thread held the
GIL ~26 % of the wall time; a cloud callback whose NumPy copies release and re-take the
GIL waited up to 0.8 s to get it back, the sensor queue (depth 5 at 10 Hz) filled, and the
cloud-to-plan latency had a p90 of ~0.5 s against a median of ~15 ms of work per cloud.

Here the spin thread waits, after each hand-off, until the worker has taken the callback
(bounded by ``handoff_timeout_s``, so a pool whose workers are all busy delays the next
dispatch by at most that long instead of blocking it), which removes the loop.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import (
    ConditionReachedException,
    ExternalShutdownException,
    MultiThreadedExecutor,
    ShutdownException,
    TimeoutException,
)

HANDOFF_TIMEOUT_S = 0.05
#: wait sets in a row that may fail to build before the error is raised
WAIT_SET_RETRIES = 10


class HandOffExecutor(MultiThreadedExecutor):
    """``MultiThreadedExecutor`` that waits for each callback to reach a worker.

    Same constructor and semantics as rclpy's (callback groups, ``num_threads``,
    ``spin``/``spin_once``/``spin_until_future_complete``); only the dispatch differs.
    """

    def __init__(
        self,
        num_threads: int | None = None,
        *,
        context: Any = None,
        handoff_timeout_s: float = HANDOFF_TIMEOUT_S,
    ) -> None:
        super().__init__(num_threads=num_threads, context=context)
        if not handoff_timeout_s > 0.0:
            raise ValueError(f"handoff_timeout_s must be > 0, got {handoff_timeout_s}")
        self.handoff_timeout_s = float(handoff_timeout_s)
        # the pool's task for a handler not yet taken by a worker (handler -> started)
        self._queued: dict[Any, threading.Event] = {}
        self._queued_lock = threading.Lock()
        self._wait_set_failures = 0

    def _spin_once_impl(
        self,
        timeout_sec: Any = None,
        wait_condition: Callable[[], bool] = lambda: False,
    ) -> None:
        try:
            ready: tuple[Any, Any, Any] = self.wait_for_ready_callbacks(
                timeout_sec, None, wait_condition
            )
        except (
            ExternalShutdownException,
            ShutdownException,
            TimeoutException,
            ConditionReachedException,
        ):
            return
        except RCLError:
            # An action server destroyed by a callback (a lifecycle cleanup) while this
            # thread builds the wait set: rclpy adds every gathered waitable, also one
            # whose handle it could no longer take, and ``rcl_action`` refuses its
            # freed pointer. The next wait set is gathered without it. (The same race
            # stopped `topo-nav ros2` in 3 of 8 lifecycle rounds of `bench --only ros2`.)
            self._wait_set_failures += 1
            if self._wait_set_failures > WAIT_SET_RETRIES:
                raise
            return
        self._wait_set_failures = 0
        handler = ready[0]
        with self._queued_lock:
            started = self._queued.get(handler)
            fresh = started is None
            if started is None:
                started = self._queued[handler] = threading.Event()
        if fresh:  # a handler queued or running is yielded again: it is not queued twice
            self._executor.submit(self._run, handler, started)
            self._futures.append(handler)
        started.wait(self.handoff_timeout_s)
        for future in self._futures[:]:
            if future.done():
                self._futures.remove(future)
                future.result()  # raise any exception of a callback, as rclpy does

    def _run(self, handler: Any, started: threading.Event) -> None:
        """In a worker: let the spin thread go on, run the callback (a coroutine callback
        that awaits returns early, undone, and is handed over again to resume)."""
        started.set()
        try:
            handler()
        finally:
            with self._queued_lock:
                self._queued.pop(handler, None)
