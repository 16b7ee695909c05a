"""Problem 5, the stop-sign run: the mission that wires detector, supervisor and pose controller
(`mission`), the detector's CNN method (`cnn`) and the problem's figures (`plots`)."""
