"""hw2lib: the library behind the AA274 Problem Set 2 (Perception) workbook.

A package per problem (calibration: P1, lines: P2, pedestrians: P3, transfer: P4; robot: the P0
and P5 student files, with lab/ for P0's run and teleop and stop_sign/ for P5's mission) over a
shared base (camera, room, angles, paths), the simulator (sim), the dataset renderers (datasets),
the ROS-shaped infrastructure (ros), the handout and grader (handout) and the CLI (cli). Data flows
one way: generators/loaders -> algorithms -> plots, CLI, notebooks; docs/architecture.md draws the
tree.
"""

__version__ = "0.1.0"
