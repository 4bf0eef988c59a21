"""pybullet table-top scenes and a Kinect-like RGB-D camera (thesis 4.2, 4.6.1).

Reusable by the robot simulation (``system`` may import ``oognet``, never the reverse).
"""
