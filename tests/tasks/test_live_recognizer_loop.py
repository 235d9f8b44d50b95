"""The recognise loop of ``sensorimotor model recognize``: :func:`recognize_object` and :func:`trial_interactions`."""

import numpy as np
import pytest

from sensorimotor.data.synthetic import make_synthetic_recordings
from sensorimotor.tasks.live_recognizer import (
    InteractiveRecognizer,
    RecognitionStep,
    recognize_object,
    trial_interactions,
)


@pytest.fixture(scope="module")
def data():  # type: ignore[no-untyped-def]
    return make_synthetic_recordings(n_objects=4, behaviors=("lift", "drop"), n_trials=4, seed=2)


@pytest.fixture(scope="module")
def model(data):  # type: ignore[no-untyped-def]
    return InteractiveRecognizer.fit(data.select(trial=[1, 2, 3]), seed=0, som_shape=(3, 3), som_epochs=2)


def _feeder(data, obj: str, trial: int, calls: list[str]):  # type: ignore[no-untyped-def]
    ids = trial_interactions(data, obj, trial)

    def streams(behavior: str) -> dict[str, np.ndarray]:
        calls.append(behavior)
        return {m: s.samples for m, s in data.interaction(ids[behavior]).signals.items()}

    return ids, streams


def test_trial_interactions_map_each_behaviour_to_its_interaction(data) -> None:  # type: ignore[no-untyped-def]
    obj = str(data.records[0].object)
    ids = trial_interactions(data, obj, 4)
    assert ids == {"lift": f"{obj}/lift/4", "drop": f"{obj}/drop/4"}
    assert trial_interactions(data, obj, 99) == {} and trial_interactions(data, "no such object", 4) == {}


def test_the_model_chooses_every_behaviour_once(data, model) -> None:  # type: ignore[no-untyped-def]
    obj = str(model.classes[0])
    calls: list[str] = []
    steps: list[RecognitionStep] = []
    ids, streams = _feeder(data, obj, 4, calls)
    session = recognize_object(model, streams, ids, on_step=steps.append)
    assert sorted(session.tried) == ["drop", "lift"] and calls == session.tried  # each read once, when chosen
    assert [s.number for s in steps] == [1, 2] and [s.behavior for s in steps] == session.tried
    # The first choice is among both behaviours, by their expected entropy; the last has one candidate.
    assert steps[0].expected is not None and set(steps[0].expected) == {"lift", "drop"}
    assert steps[0].behavior == min(steps[0].expected, key=steps[0].expected.__getitem__)
    assert steps[1].expected is not None and set(steps[1].expected) <= {steps[1].behavior}
    assert len(steps[-1].top) == 3 and steps[-1].top == tuple(session.top(3))
    assert sum(p for _, p in steps[-1].top) <= 1 + 1e-9


def test_a_given_order_skips_what_the_model_or_the_object_lacks(data, model) -> None:  # type: ignore[no-untyped-def]
    obj = str(model.classes[1])
    calls: list[str] = []
    steps: list[RecognitionStep] = []
    ids, streams = _feeder(data, obj, 4, calls)
    session = recognize_object(model, streams, ids, order=["drop", "squeeze", "lift"], on_step=steps.append)
    assert session.tried == calls == ["drop", "lift"]
    assert all(s.expected is None for s in steps)
    # Only behaviours of the order: one left out is never fed.
    assert recognize_object(model, streams, ids, order=["lift"]).tried == ["lift"]


def test_only_the_available_behaviours_are_fed(data, model) -> None:  # type: ignore[no-untyped-def]
    obj = str(model.classes[2])
    calls: list[str] = []
    _, streams = _feeder(data, obj, 4, calls)
    assert recognize_object(model, streams, ["drop"]).tried == ["drop"] == calls
    nothing = recognize_object(model, streams, [], on_step=lambda s: pytest.fail("no step"))
    assert nothing.tried == [] and calls == ["drop"]
