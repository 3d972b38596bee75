"""HandOffExecutor (bridges/ros2/executor.py) on a real rclpy node in a fresh context: a
callback is never in the thread pool twice, callbacks of every group run, a callback's
exception surfaces from ``spin_once``, a coroutine callback resumes after it awaited."""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from typing import Any

import pytest

rclpy = pytest.importorskip("rclpy", reason="the ros2 extra is not installed")

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup  # noqa: E402
from rclpy.task import Future  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from topo_nav.bridges.ros2.executor import HandOffExecutor  # noqa: E402

pytestmark = pytest.mark.slow  # a ROS 2 context per test

DEADLINE_S = 60.0  # generous: the counts below take ~1 s on an idle machine


@pytest.fixture
def node() -> Iterator[Any]:
    context = rclpy.Context()
    rclpy.init(context=context)
    n = rclpy.create_node("executor_probe", context=context)
    try:
        yield n
    finally:
        n.destroy_node()
        context.try_shutdown()


def _spin_until(ex: HandOffExecutor, done: Callable[[], bool], what: str) -> None:
    deadline = time.monotonic() + DEADLINE_S
    while not done():
        assert time.monotonic() < deadline, f"not within {DEADLINE_S} s: {what}"
        ex.spin_once(timeout_sec=0.1)


def _busy(seconds: float) -> None:
    """Python work that holds the GIL (what makes a slow hand-off to a worker)."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        pass


def test_a_callback_is_never_in_the_pool_twice_and_every_group_runs(node: Any) -> None:
    busy, fast = MutuallyExclusiveCallbackGroup(), MutuallyExclusiveCallbackGroup()
    counts: Counter[str] = Counter()

    def slow() -> None:
        counts["slow"] += 1
        _busy(0.03)

    pub = node.create_publisher(String, "probe", 10)
    node.create_subscription(
        String, "probe", lambda _m: counts.update(["message"]), 10, callback_group=fast
    )
    node.create_timer(0.05, slow, callback_group=busy)
    node.create_timer(0.01, lambda: counts.update(["tick"]), callback_group=fast)
    node.create_timer(0.01, lambda: pub.publish(String(data="x")))
    ex = HandOffExecutor(num_threads=4, context=node.context)
    ex.add_node(node)
    in_pool: Counter[int] = Counter()
    most: Counter[int] = Counter()
    lock = threading.Lock()
    submit = ex._executor.submit

    def counting_submit(fn: Any, *args: Any) -> Any:
        # HandOffExecutor submits (self._run, handler, started); rclpy's, the handler
        task = id(args[0] if args else fn)
        with lock:
            in_pool[task] += 1
            most[task] = max(most[task], in_pool[task])

        def run() -> None:
            try:
                fn(*args)
            finally:
                with lock:
                    in_pool[task] -= 1

        return submit(run)

    ex._executor.submit = counting_submit  # type: ignore[method-assign,assignment]
    try:
        _spin_until(
            ex,
            lambda: min(counts["slow"], counts["tick"] // 5, counts["message"] // 5) >= 20,
            f"20 slow callbacks and 100 ticks and messages (have {dict(counts)})",
        )
    finally:
        ex.shutdown(timeout_sec=5.0)
    worst = max(most.values())
    # rclpy Jazzy's MultiThreadedExecutor hands the same task over again until a worker
    # starts it (~13 hand-offs per callback run in this scene)
    assert worst == 1, f"a callback was in the pool {worst} times at once"


def test_an_exception_in_a_callback_surfaces_from_spin_once(node: Any) -> None:
    def fail() -> None:
        raise RuntimeError("callback failed on purpose")

    node.create_timer(0.01, fail)
    ex = HandOffExecutor(num_threads=2, context=node.context)
    ex.add_node(node)
    try:
        with pytest.raises(RuntimeError, match="on purpose"):
            _spin_until(ex, lambda: False, "the callback's RuntimeError to surface")
    finally:
        ex.shutdown(timeout_sec=5.0)


def test_a_coroutine_callback_resumes_after_it_awaited(node: Any) -> None:
    gate: Future = Future()
    steps: list[str] = []
    once = threading.Event()

    async def waiter() -> None:
        if once.is_set():
            return
        once.set()
        steps.append("awaiting")
        await gate
        steps.append("resumed")

    def opener() -> None:
        if steps and not gate.done():
            gate.set_result(True)

    node.create_timer(0.01, waiter, callback_group=MutuallyExclusiveCallbackGroup())
    node.create_timer(0.01, opener, callback_group=MutuallyExclusiveCallbackGroup())
    ex = HandOffExecutor(num_threads=2, context=node.context)
    ex.add_node(node)
    try:
        _spin_until(ex, lambda: "resumed" in steps, f"the coroutine to resume ({steps})")
    finally:
        ex.shutdown(timeout_sec=5.0)
    assert steps == ["awaiting", "resumed"], steps


def test_a_handoff_timeout_must_be_positive(node: Any) -> None:
    with pytest.raises(ValueError, match="handoff_timeout_s"):
        HandOffExecutor(num_threads=2, context=node.context, handoff_timeout_s=0.0)


def test_a_wait_set_that_fails_to_build_is_retried_then_raised(node: Any) -> None:
    """rclpy adds a waitable destroyed meanwhile (an action server torn down by a
    lifecycle cleanup) to the wait set and ``rcl_action`` refuses it: the spin goes on
    with the next wait set; a failure that repeats is raised."""
    from rclpy._rclpy_pybind11 import RCLError

    ex = HandOffExecutor(num_threads=2, context=node.context)
    ex.add_node(node)
    fails = [1]

    def flaky(*_a: Any, **_k: Any) -> Any:
        if fails[0] > 0:
            fails[0] -= 1
            raise RCLError("Failed to add 'rcl_action_server_t' to wait set")
        raise TimeoutError("not reached")

    ex.wait_for_ready_callbacks = flaky  # type: ignore[method-assign]
    try:
        ex.spin_once(timeout_sec=0.01)  # one failure: retried, nothing raised
        fails[0] = 100
        with pytest.raises(RCLError, match="wait set"):
            for _ in range(20):
                ex.spin_once(timeout_sec=0.01)
    finally:
        ex.shutdown(timeout_sec=5.0)
