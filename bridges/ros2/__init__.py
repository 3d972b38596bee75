"""ROS 2 bridge: rclpy nodes around the topo-nav core, and pure message conversions.

``conversions`` and ``markers`` turn ROS messages into numpy arrays and dataclasses and
back (no ``sensor_msgs_py``); ``node`` is the navigation node (``topo-nav ros2``) and
``sim_node`` the simulator as a FAST-LIO-like source (``topo-nav ros2-sim``).
``interfaces`` tells whether the generated ``nav2_msgs`` / ``motion_msgs`` packages are
installed. Importing this package does not import rclpy; its modules do.
"""
