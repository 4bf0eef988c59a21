"""The default :class:`~system.robot.interface.Robot`: the generated IRB 120 URDF in a headless
pybullet world (DIRECT mode).

The control cycle is the world's physics step (pybullet's 1/240 s unless the world sets
another). Each cycle sends the commanded position and speed of the quintic profile to
pybullet's position motors (capped at the axis' maximum speed and the spec's torque) and
steps the physics once; the joint states are read back every cycle. After the last command
the arm holds the target until every axis is within ``settle_tol_rad`` (at most
``settle_max_s``).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pybullet as pb

from oognet.sim.camera import DepthNoise, RGBDFrame, TopDownCamera
from system.robot.camera import INTRINSICS, view_matrix
from system.robot.errors import OutsideJointLimits
from system.robot.interface import JointState, Motion, Robot
from system.robot.irb120_spec import AXES, GRIPPER, max_speeds_rad_s
from system.robot.kinematics import homogeneous
from system.robot.trajectory import JointTrajectory, check_joint_target, plan_joint_motion
from system.robot.urdf import ARM_JOINTS, FINGER_JOINTS, write_irb120_urdf


class PybulletRobot(Robot):
    """The IRB 120 in pybullet.

    Parameters
    ----------
    client : int, optional
        A pybullet client to add the robot to (e.g. a table scene's); default a new DIRECT
        client with gravity, closed by :meth:`close`.
    base_position_m : (3,) float
        The robot base in the world.
    base_yaw_rad : float
        Rotation of the base about the world's z axis.
    q_initial_rad : ndarray (6,), optional
        Start configuration (default the ABB zero).
    rng : numpy Generator, optional
        Drives the camera's depth noise (default seed 0).
    depth_noise : DepthNoise, optional
        Kinect-like depth errors of :mod:`oognet.sim.camera`; default its defaults.
    settle_tol_rad, settle_max_s : float
        After the last command the arm holds the target until every axis is this close, for
        at most this long.
    """

    def __init__(self, client: int | None = None, base_position_m=(0.0, 0.0, 0.0),
                 base_yaw_rad: float = 0.0, q_initial_rad: np.ndarray | None = None,
                 rng: np.random.Generator | None = None,
                 depth_noise: DepthNoise | None = None, settle_tol_rad: float = 1e-4,
                 settle_max_s: float = 0.5) -> None:
        self._own_client = client is None
        self.client = pb.connect(pb.DIRECT) if client is None else client
        if self._own_client:
            pb.setGravity(0, 0, -9.81, physicsClientId=self.client)
        self._urdf_dir = tempfile.TemporaryDirectory(prefix="irb120_")
        urdf = write_irb120_urdf(Path(self._urdf_dir.name) / "irb120.urdf")
        orientation = pb.getQuaternionFromEuler([0.0, 0.0, base_yaw_rad])
        self.body = pb.loadURDF(str(urdf), list(base_position_m), orientation,
                                useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE,
                                physicsClientId=self.client)
        self.world_to_base = homogeneous(
            np.array(pb.getMatrixFromQuaternion(orientation)).reshape(3, 3),
            np.asarray(base_position_m, dtype=float))
        index = {pb.getJointInfo(self.body, j, physicsClientId=self.client)[1].decode(): j
                 for j in range(pb.getNumJoints(self.body, physicsClientId=self.client))}
        links = {pb.getJointInfo(self.body, j, physicsClientId=self.client)[12].decode(): j
                 for j in range(pb.getNumJoints(self.body, physicsClientId=self.client))}
        self.arm_joints = [index[n] for n in ARM_JOINTS]
        self.finger_joints = [index[n] for n in FINGER_JOINTS]
        self.camera_link, self.tcp_link = links["camera"], links["tcp"]
        self.dt_s = float(pb.getPhysicsEngineParameters(
            physicsClientId=self.client)["fixedTimeStep"])
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.depth_noise = depth_noise
        self.settle_tol_rad, self.settle_max_s = settle_tol_rad, settle_max_s
        self._renderer = TopDownCamera(intrinsics=INTRINSICS)
        q0 = check_joint_target(np.zeros(6) if q_initial_rad is None else q_initial_rad)
        for j, q in zip(self.arm_joints, q0, strict=True):
            pb.resetJointState(self.body, j, float(q), physicsClientId=self.client)
        for j in self.finger_joints:
            pb.resetJointState(self.body, j, GRIPPER.max_opening_m / 2,
                               physicsClientId=self.client)
        self._q_hold, self._finger_hold = q0, GRIPPER.max_opening_m / 2

    def close(self) -> None:
        """Remove the URDF's folder and disconnect a client this robot opened."""
        if self._own_client:
            pb.disconnect(self.client)
        self._urdf_dir.cleanup()

    # --- one control cycle -------------------------------------------------------------
    def _command(self, q_rad: np.ndarray, qdot_rad_s: np.ndarray) -> None:
        for j, q, qd, vmax, axis in zip(self.arm_joints, q_rad, qdot_rad_s, max_speeds_rad_s(),
                                        AXES, strict=True):
            pb.setJointMotorControl2(self.body, j, pb.POSITION_CONTROL, targetPosition=float(q),
                                     targetVelocity=float(qd), force=axis.max_torque_nm,
                                     maxVelocity=float(vmax), physicsClientId=self.client)
        for j in self.finger_joints:
            pb.setJointMotorControl2(self.body, j, pb.POSITION_CONTROL,
                                     targetPosition=self._finger_hold,
                                     force=GRIPPER.finger_force_n,
                                     maxVelocity=GRIPPER.finger_speed_m_s,
                                     physicsClientId=self.client)

    def _step(self, q_rad: np.ndarray, qdot_rad_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._command(q_rad, qdot_rad_s)
        pb.stepSimulation(physicsClientId=self.client)
        s = self.joint_state()
        return s.q_rad, s.qdot_rad_s

    # --- the interface --------------------------------------------------------------------
    def joint_state(self) -> JointState:
        arm = pb.getJointStates(self.body, self.arm_joints, physicsClientId=self.client)
        fingers = pb.getJointStates(self.body, self.finger_joints, physicsClientId=self.client)
        return JointState(q_rad=np.array([s[0] for s in arm]),
                          qdot_rad_s=np.array([s[1] for s in arm]),
                          gripper_opening_m=float(sum(s[0] for s in fingers)))

    def move_joints(self, q_target: np.ndarray, *, duration_s: float | None = None,
                    speed_fraction: float = 1.0) -> Motion:
        start = self.joint_state()
        plan = plan_joint_motion(start.q_rad, q_target, self.dt_s, duration_s, speed_fraction)
        t, q, qd = [0.0], [start.q_rad], [start.qdot_rad_s]
        for k in range(1, len(plan.t_s)):
            qk, qdk = self._step(plan.q_rad[k], plan.qdot_rad_s[k])
            t.append(plan.t_s[k])
            q.append(qk)
            qd.append(qdk)
        target, zero = plan.q_rad[-1], np.zeros(6)
        for _ in range(math.ceil(self.settle_max_s / self.dt_s)):
            if np.max(np.abs(q[-1] - target)) <= self.settle_tol_rad:
                break
            qk, qdk = self._step(target, zero)
            t.append(t[-1] + self.dt_s)
            q.append(qk)
            qd.append(qdk)
        self._q_hold = target
        measured = JointTrajectory(np.array(t), np.array(q), np.array(qd))
        return Motion(commanded=plan, measured=measured)

    def _move_fingers(self, opening_m: float, max_s: float) -> float:
        self._finger_hold = opening_m / 2
        still = 0
        for _ in range(math.ceil(max_s / self.dt_s)):
            self._step(self._q_hold, np.zeros(6))
            speeds = [s[1] for s in pb.getJointStates(self.body, self.finger_joints,
                                                      physicsClientId=self.client)]
            still = still + 1 if max(abs(v) for v in speeds) < 1e-4 else 0
            if still >= 5:
                break
        return self.joint_state().gripper_opening_m

    def open_gripper(self, width_m: float) -> float:
        if not 0.0 <= width_m <= GRIPPER.max_opening_m:
            raise OutsideJointLimits(f"gripper opening {width_m:.4f} m outside 0.."
                                     f"{GRIPPER.max_opening_m:.3f} m")
        return self._move_fingers(width_m, max_s=1.5)

    def close_gripper(self) -> float:
        return self._move_fingers(0.0, max_s=1.5)

    def camera_in_world(self) -> np.ndarray:
        """The camera link's pose as pybullet places it (what the renderer sees from)."""
        s = pb.getLinkState(self.body, self.camera_link, computeForwardKinematics=True,
                            physicsClientId=self.client)
        rotation = np.array(pb.getMatrixFromQuaternion(s[5])).reshape(3, 3)
        return homogeneous(rotation, np.array(s[4]))

    def camera_frame(self) -> RGBDFrame:
        """Rendered from the camera link with the generator's camera (intrinsics, renderer,
        Kinect-like depth noise); the robot itself is in the picture like any body."""
        self._renderer.view = view_matrix(self.camera_in_world())
        return self._renderer.render(self.client, self.rng, self.depth_noise)
