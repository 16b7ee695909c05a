"""hw2lib: the library behind the AA274 Problem Set 2 (Perception) workbook.

A package per problem (calibration: P1, lines: P2; robot/pose_controller.py is P0's student file)
over a shared base (camera, room, angles, paths), the simulator (sim), the ROS-shaped infrastructure
(ros), the robot's nodes per problem (robot: lab for P0, stop_sign for P5) and the CLI (cli). Data
flows one way: generators/loaders -> algorithms -> plots, CLI, notebooks; README's Layout section
draws the tree.
"""

__version__ = "0.1.0"
