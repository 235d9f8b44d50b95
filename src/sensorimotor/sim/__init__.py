"""The simulated robot: a MuJoCo world that performs exploratory behaviours on a catalogue of
objects and records torques, positions, forces and synthesised sound, and a robot hand that
explores objects held in it (grasp, weigh, rotate; :mod:`sensorimotor.sim.scenes.handheld.episode`).

Each scene is a package under :mod:`sensorimotor.sim.scenes` (its MuJoCo world and its
episode); the modules here are what the scenes share: the catalogue, the controller
(``control``), sensors, events, materials, sound (``acoustics``, ``audio``), MJCF helpers
(``mjcf``), the presets and the generator.

In Python, :func:`~sensorimotor.sim.generate.generate_dataset` simulates a preset into a
dataset (what ``sensorimotor simulate`` does) and
:class:`~sensorimotor.sim.generate.LiveSimulator` performs one behaviour on one object when
asked.

``sim`` depends on ``sensorimotor.data`` only.
"""
