"""Brain-actuated position control of a robot arm (thesis chapters 2, 3 and 5)."""
