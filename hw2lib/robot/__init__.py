"""The robot's own code, one room per problem, over the ROS-shaped infrastructure of `hw2lib.ros`.

- The student files of the handout: `pose_controller` (Problem 0's parking law, and the pose
  controller node Problem 5 drives), `detector` and `supervisor` (Problem 5), with their `checks`.
- `hw2lib.robot.lab`: Problem 0's lab: `run` (a simulated TurtleBot wired to its driver nodes,
  `Robot`, `run_to_goal`) and `teleop` (keyboard teleoperation).
- `hw2lib.robot.stop_sign`: Problem 5's run: `mission` (detector, supervisor and pose controller on
  the signs world), `cnn` (the detector's CNN method, from Problem 4's classifier) and `plots`.
"""
