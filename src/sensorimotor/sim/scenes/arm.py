"""The arm scene: a torque-controlled 7-DOF arm with a parallel gripper explores an object on a table.

The presets ``sinapov2011``, ``demo`` and ``ordering32`` run in it. Its physics spreads over
several modules, which this one only names for the registry:

- :mod:`sensorimotor.sim.catalogue` - the objects (``"sinapov2011"``: household-like,
  ``"ordering32"``: spread in weight, height and width);
- :mod:`sensorimotor.sim.world` - the MuJoCo world (table, arm, gripper, one object);
- :mod:`sensorimotor.sim.behaviors` and :mod:`sensorimotor.sim.control` - the scripted
  behaviours and the controller that performs them;
- :mod:`sensorimotor.sim.episode` - one interaction: runs a behaviour and records torques,
  positions, wrist force/torque and fingers (:class:`~sensorimotor.sim.episode.SimConfig`);
- :mod:`sensorimotor.sim.sensors`, :mod:`sensorimotor.sim.audio`,
  :mod:`sensorimotor.sim.acoustics` - sensor noise and the synthesised sound.
"""

from __future__ import annotations

from sensorimotor.sim.scenes.base import Scene, SceneBackend

#: The scene's registry key.
NAME = "arm"
#: Catalogue kinds of :func:`sensorimotor.sim.catalogue.make_catalogue` that this scene simulates.
CATALOGUES = ("sinapov2011", "ordering32")


def load() -> SceneBackend:
    """The arm's physics: :class:`SimConfig`, :func:`make_catalogue` and :func:`simulate_interaction`.

    Raises
    ------
    ImportError
        When the physics cannot be imported.
    """
    from sensorimotor.sim.catalogue import make_catalogue
    from sensorimotor.sim.episode import SimConfig, simulate_interaction

    return SceneBackend(config_type=SimConfig, make_catalogue=make_catalogue, simulate=simulate_interaction)


SCENE = Scene(
    name=NAME,
    description="a 7-DOF arm with a parallel gripper performs scripted exploratory behaviours on an object on a table",
    catalogues=CATALOGUES,
    load=load,
)
