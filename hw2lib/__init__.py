"""hw2lib: the library behind the AA274 Problem Set 2 (Perception) workbook.

A package per problem (calibration: P1, lines: P2, pedestrians: P3, transfer: P4; robot: P0 and P5)
over a shared base (camera, room, angles, paths), the simulator (sim), the handout and grader
(handout) and the CLI (cli). Data flows one way: generators/loaders -> algorithms -> plots, CLI,
notebooks; docs/architecture.md draws the tree.
"""

__version__ = "0.1.0"
