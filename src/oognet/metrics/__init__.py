"""Grasp evaluation (thesis 4.7.3): the rectangle metric (eq. 4.18) and mAPg."""
