"""The arm scene: a torque-controlled 7-DOF arm with a parallel gripper explores an object on a table.

The presets ``sinapov2011``, ``demo`` and ``ordering32`` run in it. Its physics is this
package's modules and some shared ones of :mod:`sensorimotor.sim`; this module only names them
for the registry (importing it imports no physics):

- :mod:`sensorimotor.sim.catalogue` - the objects (``"sinapov2011"``: household-like,
  ``"ordering32"``: spread in weight, height and width);
- :mod:`sensorimotor.sim.scenes.arm.world` - the MuJoCo world (table, arm, gripper, one object);
- :mod:`sensorimotor.sim.scenes.arm.behaviors` and :mod:`sensorimotor.sim.control` - the scripted
  behaviours and the controller that performs them;
- :mod:`sensorimotor.sim.scenes.arm.episode` - one interaction: runs a behaviour and records torques,
  positions, wrist force/torque and fingers (:class:`~sensorimotor.sim.scenes.arm.episode.SimConfig`);
- :mod:`sensorimotor.sim.sensors`, :mod:`sensorimotor.sim.audio`,
  :mod:`sensorimotor.sim.acoustics` - sensor noise and the synthesised sound.
"""

from __future__ import annotations

from sensorimotor.sim.scenes.base import Backend, Scene, SceneBackend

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
    from sensorimotor.sim.scenes.arm.episode import SimConfig, simulate_interaction

    return Backend(config_type=SimConfig, make_catalogue=make_catalogue, simulate=simulate_interaction)


SCENE = Scene(
    name=NAME,
    description="a 7-DOF arm with a parallel gripper performs scripted exploratory behaviours on an object on a table",
    catalogues=CATALOGUES,
    load=load,
    modalities=("torque", "position", "ft.wrist", "fingers", "audio"),
)
