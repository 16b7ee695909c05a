"""The ROS-shaped infrastructure the robot's nodes run on, in place of ROS itself.

- `messages`: the real ROS 2 message types (rosbags' type store) and helpers to build and read them.
- `graph`: nodes that publish and subscribe by topic name, and a scheduler on simulation time.
- `sim_nodes`: the TurtleBot's driver nodes (base, lidar, camera) over the simulator.
- `bag`: a recorder of every topic into a ROS 2 bag (sqlite3 or mcap).
"""
