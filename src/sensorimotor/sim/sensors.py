"""What the robot's sensors report: noise on the ideal readings, and contact events for sound.

Sensor noise (:func:`add_sensor_noise`) is white Gaussian noise, a per-trial offset (a
torque sensor's bias drifts between trials) and rare isolated spikes of several standard
deviations - the glitches the sinapov2011 spike filter (median of 10, 3 std) removes.

Contact events (:class:`ContactEventDetector`) are read from MuJoCo's contact list after
every step:

- an **impact** is a geom pair that comes into contact (after at least ``memory`` steps
  apart, so a resting contact that flickers is not a new impact) with a normal approach
  speed above ``impact_speed``; all contact points of the pair in that step merge into one
  event with the largest speed and the summed normal force;
- a **rattle** is the same for a pair involving a content piece (bead, grain, screw), and
  for a piece reaching one of the container's walls, bottom or lid (those are its joint
  limits: the approach speed is the constraint velocity before the step resolves it);
- a **slide** is emitted every ``slide_window`` steps for each pair in contact whose
  tangential slip speed exceeds ``slide_speed`` (one event per pair and window, with the
  window as its duration), and for a compliant object while it is being deformed (crushed
  paper crackles; both surfaces are the object itself).
"""

from __future__ import annotations

from typing import overload

import numpy as np

from sensorimotor.sim.events import ContactEvent, Surface
from sensorimotor.sim.scenes.arm.world import ROLE_CONTENT, ROLE_OBJECT, World


def add_sensor_noise(
    x: np.ndarray,
    *,
    std: float | np.ndarray,
    rng: np.random.Generator,
    offset_std: float | np.ndarray = 0.0,
    spike_prob: float = 0.0,
    spike_size: float = 8.0,
) -> np.ndarray:
    """A noisy copy of ideal sensor readings.

    Parameters
    ----------
    x : ndarray of shape (n_timepoints, n_channels)
        Ideal readings.
    std : float or ndarray of shape (n_channels,)
        Standard deviation of the white noise.
    rng : numpy.random.Generator
    offset_std : float or ndarray of shape (n_channels,)
        Standard deviation of a constant offset per channel (drawn once per call, i.e. per
        trial).
    spike_prob : float
        Probability that a sample of a channel is a spike.
    spike_size : float
        Typical spike amplitude in units of ``std`` (each spike is 0.7-1.5 times this, with
        a random sign).

    Returns
    -------
    ndarray of shape (n_timepoints, n_channels), float64
    """
    x = np.asarray(x, dtype=np.float64)
    n, c = x.shape
    std_arr = np.broadcast_to(np.asarray(std, dtype=np.float64), (c,))
    out = x + rng.standard_normal((n, c)) * std_arr
    off = np.broadcast_to(np.asarray(offset_std, dtype=np.float64), (c,))
    if np.any(off > 0):
        out += rng.standard_normal(c) * off
    if spike_prob > 0 and n > 0:
        mask = rng.random((n, c)) < spike_prob
        k = int(mask.sum())
        if k:
            sign = np.where(rng.random(k) < 0.5, -1.0, 1.0)
            size = rng.uniform(0.7, 1.5, size=k) * spike_size
            cols = np.nonzero(mask)[1]
            out[mask] += sign * size * std_arr[cols]
    return out


def mujoco_constants() -> dict[str, int]:
    """MuJoCo enum values the detector needs (imported lazily: MuJoCo is optional)."""
    import mujoco

    return {"limit_joint": int(mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT)}


class ContactEventDetector:
    """Turns MuJoCo's per-step contacts into :class:`~sensorimotor.sim.events.ContactEvent` s.

    Call :meth:`start` once when recording begins (contacts present then are not
    impacts), :meth:`step` after every ``mj_step`` (or ``mj_step2``) with the time since
    the start, and read :attr:`events`.

    Parameters
    ----------
    world : World
    dt : float
        Time step in seconds.
    impact_speed : float
        Least normal approach speed of an impact or rattle (m/s).
    slide_speed : float
        Least tangential slip speed of a slide (m/s).
    slide_window : int
        Steps per slide event.
    memory : int
        Steps a pair must have been apart before touching again counts as a new impact.
    """

    def __init__(
        self,
        world: World,
        *,
        dt: float,
        impact_speed: float = 0.01,
        slide_speed: float = 0.01,
        slide_window: int = 10,
        memory: int = 5,
    ) -> None:
        self.world = world
        self.dt = dt
        self.impact_speed = impact_speed
        self.slide_speed = slide_speed
        self.slide_window = slide_window
        self.memory = memory
        self.events: list[ContactEvent] = []
        m = world.model
        self._ngeom = int(m.ngeom)
        self._role = world.geom_role
        self._surface = world.geom_surface
        self._step = 0
        self._prev_bytes = b""
        self._prev_keys: list[int] = []
        self._last_seen: dict[int, int] = {}
        obj = world.obj
        self._obj_surface = Surface(obj.material, max(obj.width, obj.depth, obj.height), obj.mass, "object")
        # Content pieces hit the container's walls as joint limits, not contacts.
        self._limit_type = int(mujoco_constants()["limit_joint"])
        self._is_piece_joint = np.zeros(world.model.njnt, dtype=bool)
        self._is_piece_joint[world.piece_joints] = True
        self._has_pieces = bool(world.piece_joints.size)
        self._jnt_qadr = np.asarray(world.model.jnt_qposadr, dtype=np.int64)
        self._prev_limits = b""
        self._prev_limit_keys: list[int] = []
        self._limit_seen: dict[int, int] = {}
        self._piece_surface = next((s for s in world.geom_surface if s is not None and s.role == "content"), None)
        self._crush_dof = world.crush_dadr
        self._crush_qpos = world.crush_qadr
        self._stiffness = obj.stiffness

    def _surfaces(self, g1: int, g2: int) -> tuple[Surface, Surface, bool] | None:
        """(a, b, is_rattle) with the object or content first; None for silent pairs."""
        s1, s2 = self._surface[g1], self._surface[g2]
        if s1 is None or s2 is None:
            return None
        r1, r2 = int(self._role[g1]), int(self._role[g2])
        if r2 == ROLE_CONTENT and r1 != ROLE_CONTENT:
            g1, g2, s1, s2, r1, r2 = g2, g1, s2, s1, r2, r1
        if r1 == ROLE_CONTENT:
            if r2 == ROLE_OBJECT:
                s2 = self.world.container_surface
            return s1, s2, True
        if r2 == ROLE_OBJECT and r1 != ROLE_OBJECT:
            s1, s2 = s2, s1
        return s1, s2, False

    # -- API -------------------------------------------------------------------------
    def start(self) -> None:
        """Take the contacts present now as already known (no impact events for them)."""
        d = self.world.data
        self._step = 0
        self.events = []
        if d.ncon:
            g = d.contact.geom
            self._prev_bytes = g.tobytes()
            self._prev_keys = self._keys(g).tolist()
        else:
            self._prev_bytes, self._prev_keys = b"", []
        self._last_seen = dict.fromkeys(self._prev_keys, 0)
        if self._has_pieces:
            keys_l = self._limit_keys()
            self._prev_limits = keys_l[0].tobytes()
            self._prev_limit_keys = keys_l[0].tolist()
            self._limit_seen = dict.fromkeys(self._prev_limit_keys, 0)

    def step(self, t: float) -> None:
        """Read the contacts of the step just taken; ``t`` is its time in seconds."""
        d = self.world.data
        ncon = d.ncon
        self._step += 1
        geom = d.contact.geom if ncon else None
        kb = geom.tobytes() if geom is not None else b""
        keys = None
        if kb != self._prev_bytes:
            keys = self._keys(geom)
            self._on_change(t, geom, keys)
            self._prev_bytes = kb
        if self._has_pieces:
            self._limits(t)
        if self._step % self.slide_window == 0:
            if geom is not None:
                self._slides(t, geom, keys if keys is not None else self._keys(geom))
            if self._crush_dof >= 0:
                self._deformation(t)

    @overload
    def _keys(self, geom: np.ndarray) -> np.ndarray: ...
    @overload
    def _keys(self, geom: None) -> None: ...
    def _keys(self, geom: np.ndarray | None) -> np.ndarray | None:
        """One integer per contact naming its geom pair."""
        return None if geom is None else geom[:, 0] * self._ngeom + geom[:, 1]

    def _on_change(self, t: float, geom: np.ndarray | None, keys: np.ndarray | None) -> None:
        step = self._step
        last = self._last_seen
        for k in self._prev_keys:
            last[k] = step - 1
        new_keys = [] if keys is None else keys.tolist()
        prev = set(self._prev_keys)
        self._prev_keys = new_keys
        fresh = [j for j, k in enumerate(new_keys) if k not in prev and step - last.get(k, -10**9) > self.memory]
        for k in new_keys:
            last[k] = step
        if not fresh or geom is None:
            return
        assert keys is not None  # fresh names some of keys
        d = self.world.data
        idx = np.asarray(fresh)
        g = geom[idx]
        adr = d.contact.efc_address[idx]
        ok = adr >= 0
        adr = np.maximum(adr, 0)
        # efc_vel of a contact's first row is d(distance)/dt before this step resolved it:
        # negative while the two surfaces approach.
        approach = np.where(ok, -d.efc_vel[adr], 0.0)
        force = np.where(ok, d.efc_force[adr], 0.0)
        merged: dict[int, list[float]] = {}
        for j, key in enumerate(keys[idx].tolist()):
            entry = merged.setdefault(key, [0.0, 0.0, float(g[j, 0]), float(g[j, 1])])
            entry[0] = max(entry[0], float(approach[j]))
            entry[1] += max(float(force[j]), 0.0)
        for speed, f, g1, g2 in merged.values():
            if speed < self.impact_speed:
                continue
            pair = self._surfaces(int(g1), int(g2))
            if pair is None:
                continue
            a, b, rattle = pair
            self.events.append(ContactEvent(t, "rattle" if rattle else "impact", speed, f, 0.0, a, b))

    def _slides(self, t: float, geom: np.ndarray, keys: np.ndarray) -> None:
        d = self.world.data
        con = d.contact
        adr = con.efc_address
        # Contacts with friction have two tangential rows after the normal one; their
        # efc_vel is the slip velocity in the contact plane (frictionless pieces have none).
        ok = np.flatnonzero((adr >= 0) & (con.dim >= 3))
        if ok.size == 0:
            return
        a = adr[ok]
        vel = d.efc_vel
        slip2 = vel[a + 1] ** 2 + vel[a + 2] ** 2
        moving = np.flatnonzero(slip2 > self.slide_speed * self.slide_speed)
        if moving.size == 0:
            return
        rows = a[moving]
        slip = np.sqrt(slip2[moving])
        force = np.maximum(d.efc_force[rows], 0.0)
        merged: dict[int, list[float]] = {}
        for j, i in enumerate(ok[moving].tolist()):
            key = int(keys[i])
            entry = merged.get(key)
            if entry is None:
                merged[key] = [float(slip[j]), float(force[j]), float(geom[i, 0]), float(geom[i, 1])]
            else:
                entry[0] = max(entry[0], float(slip[j]))
                entry[1] += float(force[j])
        duration = self.slide_window * self.dt
        for speed, f, g1, g2 in merged.values():
            if f <= 0.01:
                continue
            pair = self._surfaces(int(g1), int(g2))
            if pair is None:
                continue
            a_s, b_s, _ = pair
            self.events.append(ContactEvent(t - duration, "slide", speed, f, duration, a_s, b_s))

    def _limit_keys(self) -> tuple[np.ndarray, np.ndarray]:
        """(keys, efc rows) of the pieces' active wall limits; key = 2 * joint + side."""
        d = self.world.data
        nefc = d.nefc
        rows = np.flatnonzero(d.efc_type[:nefc] == self._limit_type)
        if rows.size:
            ids = d.efc_id[rows]
            mine = self._is_piece_joint[ids]
            rows, ids = rows[mine], ids[mine]
            keys = 2 * ids + (d.qpos[self._jnt_qadr[ids]] > 0)
        else:
            keys = rows
        return keys.astype(np.int64), rows

    def _limits(self, t: float) -> None:
        keys, rows = self._limit_keys()
        kb = keys.tobytes()
        if kb == self._prev_limits:
            return
        self._prev_limits = kb
        step = self._step
        seen = self._limit_seen
        for k in self._prev_limit_keys:
            seen[k] = step - 1
        prev = set(self._prev_limit_keys)
        new_keys = keys.tolist()
        self._prev_limit_keys = new_keys
        d = self.world.data
        for j, k in enumerate(new_keys):
            fresh = k not in prev and step - seen.get(k, -(10**9)) > self.memory
            seen[k] = step
            if not fresh or self._piece_surface is None:
                continue
            # efc_vel is the constraint-space velocity before this step resolved it.
            speed = abs(float(d.efc_vel[rows[j]]))
            if speed < self.impact_speed:
                continue
            force = max(float(d.efc_force[rows[j]]), 0.0)
            self.events.append(
                ContactEvent(t, "rattle", speed, force, 0.0, self._piece_surface, self.world.container_surface)
            )

    def _deformation(self, t: float) -> None:
        d = self.world.data
        v = abs(float(d.qvel[self._crush_dof]))
        if v <= self.slide_speed:
            return
        compression = -float(d.qpos[self._crush_qpos])
        if compression < 5e-4:  # the top block bobbing at rest makes no sound
            return
        duration = self.slide_window * self.dt
        force = self._stiffness * compression
        s = self._obj_surface
        self.events.append(ContactEvent(t - duration, "slide", v, force, duration, s, s))
