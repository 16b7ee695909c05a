"""Problem 0, the TurtleBot lab: the simulated robot with its driver nodes (`run`) and teleop (`teleop`)."""
