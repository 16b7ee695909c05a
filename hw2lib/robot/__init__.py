"""The robot software: ROS-shaped messages, nodes, a sim-time scheduler, controllers, teleop, bags.

Nodes are plain classes that subscribe and publish by topic name; `hw2lib.robot.run` wires them to
the simulator. Perception code (the detector of Problem 5) plugs in as one more node.
"""
