"""Arm control: inverse kinematics, smooth trajectories and a gravity-compensated PD law.

The behaviours describe motions as Cartesian waypoints of the gripper's ``grip`` site. A
segment between two waypoints follows a minimum-jerk profile; its path is sampled every
few control steps, each sample solved by damped-least-squares IK (warm-started from the
previous one, with a null-space pull towards a comfortable posture), and the joint samples
are joined by a clamped cubic spline evaluated at every control step. The joint PD law then
tracks that trajectory on top of MuJoCo's bias forces (gravity, Coriolis), as a real
torque-controlled arm does with its dynamic model:

    tau = Kp (q_des - q) + Kd (qd_des - qd) + qfrc_bias(q, qd)

The PD part runs inside MuJoCo's actuators (an affine bias ``-Kp q - Kd qd``), which keeps
the per-step Python work to one addition and lets the implicit integrator treat the damping
implicitly; the control input of joint i is the feed-forward ``Kp q_des + Kd qd_des + bias``
(see :func:`feedforward`). Loads the model does not know (the grasped object, a pressing
contact) show up as the PD part of the torque, so heavier objects need more torque.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

#: Default proportional gains, N*m/rad (shoulder to wrist).
DEFAULT_KP = np.array([700.0, 700.0, 450.0, 450.0, 180.0, 120.0, 50.0])
#: Default derivative gains, N*m*s/rad.
DEFAULT_KD = np.array([45.0, 45.0, 28.0, 28.0, 10.0, 7.0, 2.5])
#: A comfortable posture above the workspace (elbow up, gripper pointing down).
Q_NOMINAL = np.array([0.0, 0.76, 0.0, 1.62, 0.0, 0.76, 0.0])


def min_jerk(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-jerk profile and its derivative at normalised times ``s`` in [0, 1].

    Returns
    -------
    (pos, vel) : ndarrays shaped like ``s``
        ``pos`` goes from 0 to 1 with zero velocity and acceleration at both ends;
        ``vel`` is d pos / d s.
    """
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4


def down_orientation(yaw: float) -> np.ndarray:
    """Rotation matrix of a gripper pointing down (site z = -world z), turned by ``yaw``.

    Returns
    -------
    ndarray of shape (3, 3)
        Columns are the site's x, y (closing direction) and z (approach) axes.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
    return rz @ ry


def _rotation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """World-frame rotation vector (small-angle) that turns ``current`` towards ``target``.

    Equals ``0.5 * sum_i cross(current[:, i], target[:, i])``, computed as the axial vector
    of ``target current^T - current target^T`` (one matrix product instead of three crosses).
    """
    s = target @ current.T
    return 0.5 * np.array([s[2, 1] - s[1, 2], s[0, 2] - s[2, 0], s[1, 0] - s[0, 1]])


class Kinematics:
    """Forward and inverse kinematics of the grip site, on a private ``MjData``.

    Parameters
    ----------
    model : mujoco.MjModel
        The world's model (only the arm's seven joints are moved).
    site : int
        Id of the site to control.
    qpos, dofs : slice
        Where the arm's seven joints lie in ``qpos`` and among the degrees of freedom
        (``ArmLayout.arm_qpos`` and ``arm_dofs`` of the scene, found by name).
    q_nominal : ndarray of shape (7,)
        Posture the null-space term pulls towards.
    damping : float
        Damping of the least-squares solve (m); larger is more robust near singularities.
    """

    def __init__(
        self,
        model: Any,
        site: int,
        *,
        qpos: slice,
        dofs: slice,
        q_nominal: np.ndarray = Q_NOMINAL,
        damping: float = 0.02,
    ) -> None:
        import mujoco

        if len(range(model.nq)[qpos]) != 7 or len(range(model.nv)[dofs]) != 7:
            raise ValueError(f"the arm has 7 joints: qpos {qpos} and dofs {dofs} of the model do not name 7")
        self.qpos, self.dofs = qpos, dofs

        self._mj = mujoco
        self.model = model
        self.data = mujoco.MjData(model)
        self.site = site
        self.q_nominal = np.asarray(q_nominal, dtype=float)
        self.damping = damping
        joints = [int(j) for j in model.dof_jntid[dofs]]
        self.lower = np.asarray(model.jnt_range[joints, 0], dtype=float)
        self.upper = np.asarray(model.jnt_range[joints, 1], dtype=float)
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))

    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Site position (3,) and rotation matrix (3, 3) at joint angles ``q`` (7,)."""
        d = self.data
        d.qpos[self.qpos] = q
        self._mj.mj_kinematics(self.model, d)
        return d.site_xpos[self.site].copy(), d.site_xmat[self.site].reshape(3, 3).copy()

    def solve(
        self,
        position: np.ndarray,
        rotation: np.ndarray,
        q_start: np.ndarray,
        *,
        iterations: int = 60,
        tol: float = 1e-4,
        null_gain: float = 0.1,
    ) -> np.ndarray:
        """Joint angles that put the site at ``position`` with ``rotation``.

        Damped least squares, ``dq = J^T (J J^T + lambda^2 I)^-1 e``, plus a null-space step
        towards the nominal posture; joint limits are enforced by clipping.

        Parameters
        ----------
        position : ndarray of shape (3,)
        rotation : ndarray of shape (3, 3)
        q_start : ndarray of shape (7,)
            Initial guess (the previous sample of a trajectory).
        iterations : int
            Most iterations.
        tol : float
            Stop when the position error (m) plus the rotation error (rad) is below this.
        null_gain : float
            Weight of the pull towards the nominal posture.

        Returns
        -------
        ndarray of shape (7,)
        """
        mj, m, d = self._mj, self.model, self.data
        q = np.array(q_start, dtype=float)
        reg = self.damping**2 * np.eye(6)
        eye7 = np.eye(7)
        err = np.empty(6)
        rhs = np.empty((6, 8))
        site_pos = d.site_xpos[self.site]
        site_mat = d.site_xmat[self.site]
        for _ in range(iterations):
            d.qpos[self.qpos] = q
            mj.mj_kinematics(m, d)
            mj.mj_comPos(m, d)
            err[:3] = position - site_pos
            err[3:] = _rotation_error(site_mat.reshape(3, 3), rotation)
            if float(np.abs(err).sum()) < tol:
                break
            mj.mj_jacSite(m, d, self._jacp, self._jacr, self.site)
            jac = np.vstack([self._jacp[:, self.dofs], self._jacr[:, self.dofs]])
            # One solve gives both the step and the pseudo-inverse for the null space.
            rhs[:, 0] = err
            rhs[:, 1:] = jac
            sol = np.linalg.solve(jac @ jac.T + reg, rhs)
            dq = jac.T @ sol[:, 0]
            dq += (eye7 - jac.T @ sol[:, 1:]) @ (null_gain * (self.q_nominal - q))
            # Small steps keep the solution on the same branch as the previous sample.
            step = float(np.abs(dq).max())
            if step > 0.3:
                dq *= 0.3 / step
            q = np.clip(q + dq, self.lower, self.upper)
        return q


@dataclass(frozen=True)
class JointTrajectory:
    """Desired joint angles and velocities at every control step.

    Attributes
    ----------
    q : ndarray of shape (n_steps, 7)
        rad.
    qd : ndarray of shape (n_steps, 7)
        rad/s.
    """

    q: np.ndarray
    qd: np.ndarray

    def __len__(self) -> int:
        return int(self.q.shape[0])


def _slerp_rotations(r0: np.ndarray, r1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Rotations from ``r0`` to ``r1`` at fractions ``s``; shape (len(s), 3, 3)."""
    rel = r0.T @ r1
    angle = math.acos(float(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)))
    if angle < 1e-9:
        return np.repeat(r0[None], len(s), axis=0)
    axis = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]])
    norm = np.linalg.norm(axis)
    if norm < 1e-9:  # 180 degrees: any perpendicular axis of the symmetric part
        w, v = np.linalg.eigh(rel)
        axis = v[:, int(np.argmax(w))]
    else:
        axis = axis / norm
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    out = np.empty((len(s), 3, 3))
    for i, si in enumerate(s):
        a = si * angle
        out[i] = r0 @ (np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * (k @ k))
    return out


def cartesian_segment(
    kin: Kinematics,
    q_start: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    duration: float,
    *,
    rate: float,
    sample_every: int = 20,
) -> JointTrajectory:
    """A minimum-jerk straight-line move of the site from where ``q_start`` puts it.

    Parameters
    ----------
    kin : Kinematics
    q_start : ndarray of shape (7,)
        Joint angles at the start (the previous segment's end).
    position : ndarray of shape (3,)
        Target site position in m.
    rotation : ndarray of shape (3, 3)
        Target site orientation.
    duration : float
        Seconds.
    rate : float
        Control rate in Hz.
    sample_every : int
        Control steps between IK samples.

    Returns
    -------
    JointTrajectory
        ``round(duration * rate)`` steps (at least 1), starting after ``q_start``.
    """
    from scipy.interpolate import CubicSpline

    n = max(round(duration * rate), 1)
    p0, r0 = kin.forward(q_start)
    n_samples = max(n // sample_every, 2)
    s_samples = np.linspace(0.0, 1.0, n_samples + 1)
    pos_s, _ = min_jerk(s_samples)
    rots = _slerp_rotations(r0, rotation, pos_s)
    q_samples = np.empty((n_samples + 1, 7))
    q_samples[0] = q_start
    q = np.array(q_start, dtype=float)
    for i in range(1, n_samples + 1):
        target = p0 + pos_s[i] * (position - p0)
        q = kin.solve(target, rots[i], q, iterations=2 if i < n_samples else 30)
        q_samples[i] = q
    t_samples = s_samples * duration
    spline = CubicSpline(t_samples, q_samples, axis=0, bc_type="clamped")
    t = np.arange(1, n + 1) / rate
    return JointTrajectory(spline(t), spline(t, 1))


def hold_segment(q: np.ndarray, duration: float, *, rate: float) -> JointTrajectory:
    """Stay at joint angles ``q`` for ``duration`` seconds."""
    n = max(round(duration * rate), 1)
    return JointTrajectory(np.repeat(np.asarray(q, float)[None], n, axis=0), np.zeros((n, 7)))


def oscillation_segment(
    q: np.ndarray, amplitude: np.ndarray, frequency: float, duration: float, *, rate: float, ramp: float = 0.25
) -> JointTrajectory:
    """Joint-space sinusoid around ``q`` (a shake), faded in and out over ``ramp`` seconds.

    Parameters
    ----------
    q : ndarray of shape (7,)
        Centre posture.
    amplitude : ndarray of shape (7,)
        Peak excursion per joint in rad.
    frequency : float
        Hz.
    duration : float
        Seconds; the motion ends back at ``q`` at rest.
    rate : float
        Control rate in Hz.
    ramp : float
        Fade-in and fade-out time in seconds.
    """
    n = max(round(duration * rate), 1)
    t = np.arange(1, n + 1) / rate
    ramp = min(ramp, duration / 2)
    up, dup = min_jerk(t / ramp)
    down, ddown = min_jerk((duration - t) / ramp)
    env = up * down
    denv = dup / ramp * down - up * ddown / ramp
    w = 2 * math.pi * frequency
    sin, cos = np.sin(w * t), np.cos(w * t)
    amp = np.asarray(amplitude, float)[None, :]
    qs = np.asarray(q, float)[None, :] + amp * (env * sin)[:, None]
    qds = amp * (denv * sin + env * w * cos)[:, None]
    return JointTrajectory(qs, qds)


def feedforward(traj: JointTrajectory, kp: np.ndarray = DEFAULT_KP, kd: np.ndarray = DEFAULT_KD) -> np.ndarray:
    """The trajectory part of the actuators' input, ``Kp q_des + Kd qd_des``.

    Adding MuJoCo's bias forces (``data.qfrc_bias``) at each step gives the control input of
    the world's PD actuators, whose force is ``input - Kp q - Kd qd`` clipped to the torque
    limits: together, ``tau = Kp (q_des - q) + Kd (qd_des - qd) + bias``.

    Returns
    -------
    ndarray of shape (n_steps, 7)
    """
    return traj.q * np.asarray(kp)[None, :] + traj.qd * np.asarray(kd)[None, :]

