"""The simulated robot: a MuJoCo world that performs exploratory behaviours on a catalogue of
objects and records torques, positions, forces and synthesised sound.

``sim`` depends on ``sensorimotor.data`` only.
"""
