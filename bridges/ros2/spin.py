"""Running a node: a fresh ``rclpy.Context``, a multi-threaded executor, spin until
SIGINT/SIGTERM (``topo-nav ros2`` and ``ros2-sim`` call this)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from topo_nav.core.errors import ConfigError, OptionalDependencyError


def spin(make_node: Callable[[Any], Any], argv: list[str], threads: int = 4) -> None:
    """Create a node in a fresh context and spin it until shutdown (SIGINT/SIGTERM)."""
    try:
        import rclpy
        from rclpy.executors import ExternalShutdownException

        from topo_nav.bridges.ros2.executor import HandOffExecutor
    except ImportError:
        raise OptionalDependencyError("rclpy", "ros2") from None
    from rclpy._rclpy_pybind11 import RCLError

    context = rclpy.Context()
    try:
        rclpy.init(args=argv, context=context)
    except RCLError as exc:  # unparsable --ros-args / params file
        raise ConfigError(f"ROS 2 arguments: {str(exc).splitlines()[0]}") from None
    node = None
    executor = HandOffExecutor(num_threads=threads, context=context)
    try:
        node = make_node(context)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=2.0)
        if node is not None:
            node.destroy_node()
        context.try_shutdown()
