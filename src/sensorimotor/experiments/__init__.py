"""Paper protocols as registered experiments, and the runner that executes them."""

from sensorimotor.experiments import (  # noqa: F401 - registers the experiments
    higy2016,
    koonce,
    recognition,
    sinapov2011,
    sinapov2016,
    tatiya2019,
)
from sensorimotor.experiments.base import EXPERIMENTS, Experiment, Unit, UnitOutput, get_experiment, register

__all__ = ["EXPERIMENTS", "Experiment", "Unit", "UnitOutput", "get_experiment", "register"]
