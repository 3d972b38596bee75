"""Middleware bridges (imports as ``topo_nav.bridges``): ROS 2 and Zenoh.

Nothing here is imported by ``import topo_nav``; each sub-package imports its
middleware lazily and raises ``OptionalDependencyError`` with the extra to install.
"""
