"""``sensorimotor model ...``: train the online recogniser and the active model, and recognise with the first."""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path
from typing import Any

from sensorimotor.cli._common import EXIT_OK, _removed_if_new_on_failure, common_options
from sensorimotor.errors import SensorimotorError
from sensorimotor.wording import printable


def _cmd_model_fit(args: argparse.Namespace) -> int:
    from sensorimotor.data.store import open_dataset
    from sensorimotor.experiments.runner import prepare_out_dir
    from sensorimotor.tasks.live_recognizer import InteractiveRecognizer

    prepare_out_dir(args.out, keep=False, kind="model")  # before the training, not after it
    dataset = open_dataset(args.data)
    if args.hold_out_trial is not None:
        trials = sorted({r.trial for r in dataset.records})
        if args.hold_out_trial not in trials:
            # Otherwise it would train on every trial, and `recognize --trial T` test on training data.
            raise SensorimotorError(
                f"--hold-out-trial {args.hold_out_trial}: {args.data} has no such trial; "
                f"its trials: {', '.join(map(str, trials))}"
            )
        keep = [t for t in trials if t != args.hold_out_trial]
        if not keep:
            raise SensorimotorError(f"--hold-out-trial {args.hold_out_trial}: no other trial left to train on")
        dataset = dataset.select(trial=keep)
    model = InteractiveRecognizer.fit(
        dataset,
        behaviors=args.behaviors.split(",") if args.behaviors else None,
        modalities=args.modalities.split(",") if args.modalities else None,
        k=_auto_or_count("--k", args.k),
        seed=args.seed,
    )
    with _removed_if_new_on_failure(Path(args.out)):
        out = model.save(args.out)
    weights = ", ".join(f"{b}/{m} {ctx['weight']:.2f} (k={ctx['k']})" for (b, m), ctx in model.contexts.items())
    print(f"trained on {len(dataset)} interactions of {len(model.classes)} objects; reliability weights: {weights}")
    print(f"wrote {out}")
    return EXIT_OK


def _cmd_model_recognize(args: argparse.Namespace) -> int:
    from sensorimotor.data.store import open_dataset
    from sensorimotor.tasks.live_recognizer import (
        InteractiveRecognizer,
        RecognitionStep,
        recognize_object,
        trial_interactions,
    )

    model = InteractiveRecognizer.load(args.model)
    dataset = open_dataset(args.data)
    available = trial_interactions(dataset, args.object, args.trial)
    if not available:
        raise SensorimotorError(f"{args.data}: no interaction of object {args.object!r} with trial {args.trial}")
    order = None if args.order == "auto" else args.order.split(",")

    def streams(behavior: str) -> dict[str, Any]:
        return {m: sig.samples for m, sig in dataset.interaction(available[behavior]).signals.items()}

    def show(step: RecognitionStep) -> None:
        if step.expected is None:
            why = "given order"
        else:
            why = "expected entropy " + ", ".join(f"{b} {e:.2f}" for b, e in step.expected.items())
        top = ", ".join(f"{printable(o)} {p:.2f}" for o, p in step.top)
        print(printable(f"{step.number}. {step.behavior:<8} ({why})") + f"\n   posterior: {top}")

    session = recognize_object(model, streams, available, order=order, on_step=show)
    best = printable(session.top(1)[0][0]) if session.tried else "nothing tried"
    print(f"recognised: {best} (truth: {printable(args.object)})")
    return EXIT_OK


def _cmd_model_fit_active(args: argparse.Namespace) -> int:
    from sensorimotor.data.store import open_dataset
    from sensorimotor.experiments.runner import prepare_out_dir
    from sensorimotor.tasks.active_model import ActiveModel

    prepare_out_dir(args.out, keep=False, kind="model")  # before the training, not after it
    dataset = open_dataset(args.data)
    _require_active_data(dataset, args)
    model = ActiveModel.fit(
        dataset,
        query=args.query,
        buckets=args.buckets,
        behaviors=args.behaviors.split(",") if args.behaviors else None,
        modalities=args.modalities.split(",") if args.modalities else None,
        C=_auto_or_positive("--C", args.C),
        calibration=args.calibration,
        costs=args.costs,
        seed=args.seed,
        features=args.features,
        progress=not args.quiet,
    )
    with _removed_if_new_on_failure(Path(args.out)):
        out = model.save(args.out)
    costs = ", ".join(f"{b} {c:.2f}" for b, c in model.costs.items())
    print(f"trained on {len(dataset)} interactions for query {model.query!r} ({len(model.classes)} answers)")
    print(f"costs ({model.cost_source}): {costs}; best fixed order: {', '.join(model.fixed_order)}")
    print(f"wrote {out}")
    return EXIT_OK


def _require_active_data(dataset: Any, args: argparse.Namespace) -> None:
    """What ``reproduce active`` (and ``data info``) require of the data, for the model's query and selection."""
    from sensorimotor.experiments import get_experiment
    from sensorimotor.experiments.requirements import require_data

    experiment = get_experiment("active")
    chosen: dict[str, Any] = {"query": args.query, "buckets": args.buckets, "features": args.features}
    if args.behaviors:
        chosen["behaviors"] = args.behaviors.split(",")
    if args.modalities:
        chosen["modalities"] = args.modalities.split(",")
    config = experiment.make_config(chosen, quick=False, seed=args.seed)
    require_data(experiment, dataset, config)


def _auto_or_positive(flag: str, value: str) -> float | str:
    """``auto``, or a positive number, from a flag's text."""
    if value == "auto":
        return value
    try:
        number = float(value)
    except ValueError:
        number = float("nan")
    if not (math.isfinite(number) and number > 0):
        raise SensorimotorError(f"{flag} {value}: expected auto or a positive number")
    return number


def _auto_or_count(flag: str, value: str) -> int | str:
    """``auto``, or an integer >= 1, from a flag's text."""
    if value == "auto":
        return value
    if not re.fullmatch(r"[0-9]+", value) or int(value) < 1:
        raise SensorimotorError(f"{flag} {value}: expected auto or an integer >= 1")
    return int(value)



def _add_model_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    common = [common_options()]
    model = sub.add_parser("model", help="train an online recogniser, and recognise with it")
    msub = model.add_subparsers(dest="model_command", required=True, metavar="COMMAND")
    p = msub.add_parser("fit", parents=common, help="train the sinapov2011 recogniser on a dataset; save arrays + JSON")
    p.add_argument("--data", required=True, help="a dataset directory with stream modalities")
    p.add_argument("--out", required=True, help="model directory to write (model.json, arrays.npz)")
    p.add_argument("--behaviors", help="comma-separated behaviours (default: all)")
    p.add_argument("--modalities", help="comma-separated stream modalities (default: all)")
    p.add_argument(
        "--k", default="auto", help="neighbours of the k-NN, or auto: chosen per context inside the training data"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the SOMs (default 0)")
    p.add_argument(
        "--hold-out-trial", type=int, metavar="T", help="train without trial T (to test `model recognize --trial T`)"
    )
    p.set_defaults(func=_cmd_model_fit)
    p = msub.add_parser(
        "recognize", parents=common, help="feed one object's interactions to a model, one behaviour at a time"
    )
    p.add_argument("model", metavar="MODEL", help="a directory written by `sensorimotor model fit`")
    p.add_argument("--data", required=True, help="dataset holding the test object's interactions")
    p.add_argument("--object", required=True, help="the test object's name (used only to pick its recordings)")
    p.add_argument("--trial", type=int, required=True, help="which trial of each behaviour to feed")
    p.add_argument(
        "--order", default="auto", help="auto (the model picks the next behaviour) or a comma-separated order"
    )
    p.set_defaults(func=_cmd_model_recognize)
    p = msub.add_parser(
        "fit-active", parents=common, help="train the model `explore` answers a query with (arrays + JSON)"
    )
    p.add_argument("--data", required=True, help="a dataset directory (the simulated preset's, for explore)")
    p.add_argument("--out", required=True, help="model directory to write (model.json, arrays.npz)")
    p.add_argument("--query", default="object", help="object, category, property:NAME or word:WORD (default object)")
    p.add_argument("--buckets", type=int, default=3, help="classes of a numeric property query (default 3)")
    p.add_argument("--behaviors", help="comma-separated behaviours (default: all)")
    p.add_argument("--modalities", help="comma-separated modalities (default: all)")
    p.add_argument("--costs", help="a behavior,cost CSV (default: mean recorded durations)")
    p.add_argument(
        "--C", default="auto", help="inverse regularisation, or auto: chosen per context inside the training data"
    )
    p.add_argument(
        "--calibration",
        choices=("temperature", "none"),
        default="temperature",
        help="calibrate the belief by a temperature per number of behaviours (default temperature)",
    )
    p.add_argument(
        "--features",
        choices=("binned", "minirocket"),
        default="binned",
        help="features of stream contexts: binned, or minirocket (fitted on the training streams; the peers extra) "
        "(default binned)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the classifiers (default 0)")
    p.set_defaults(func=_cmd_model_fit_active)
