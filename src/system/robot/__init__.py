"""The ABB IRB 120 of thesis 4.2-4.3.3 with its gripper and arm-mounted RGB-D camera.

* :mod:`~system.robot.irb120_spec` - every number of the arm with its source;
* :mod:`~system.robot.dh` - the DH table (eqs. 4.5-4.6) and its mapping onto ABB's axes;
* :mod:`~system.robot.kinematics` - forward kinematics, closed-form inverse kinematics;
* :mod:`~system.robot.trajectory` - the synchronised quintic joint motion;
* :mod:`~system.robot.camera` - pixel + depth to 3-D, the camera-to-base transform (eq. 4.4);
* :mod:`~system.robot.urdf` - the URDF generated from the spec;
* :mod:`~system.robot.interface` - the robot interface; :mod:`~system.robot.pybullet_robot`
  its pybullet implementation.

Angles are radians in the ABB controller's convention, lengths metres, poses (4, 4)
homogeneous transforms in the robot's base frame.
"""
