"""Grasp execution with the simulated IRB 120 (thesis 4.3.3, Fig. 4.4; 4.7.3 "Physical
Evaluation", Table 4.5).

* :mod:`~system.grasping.settings` - the work cell and a trial's named parameters;
* :mod:`~system.grasping.scene` - the generator's layouts with the robot beside the table;
* :mod:`~system.grasping.perception` - masks and classes (detector or simulator truth), the
  centroid (eq. 4.3) and its 3-D point (eq. 4.4);
* :mod:`~system.grasping.predictors` - stage 2's grasp predictors behind one call;
* :mod:`~system.grasping.poses` - pan/tilt, the look-down pose, the grasp pose;
* :mod:`~system.grasping.gripper` - a grasp rectangle as a gripper configuration;
* :mod:`~system.grasping.trial` - one trial, its result and failure reasons;
* :mod:`~system.grasping.strip` - a picture of a trial's frames;
* :mod:`~system.grasping.table_4_5` - Table 4.5 over generated scenes;
* :mod:`~system.grasping.arm_view_dataset` - detection frames from the arm's camera.
"""
