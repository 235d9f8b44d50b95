"""``sensorimotor explore``: the simulated robot explores objects until the policy can answer the query."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from sensorimotor.cli._common import EXIT_OK, common_options
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.wording import printable


def _stop_rule(args: argparse.Namespace) -> Any:
    """``explore``'s stopping rule from its flags, each checked."""
    from sensorimotor.tasks.active import StopRule

    checks = (
        ("--confidence", args.confidence, 0 < args.confidence <= 1, "a number in (0, 1]"),
        ("--min-gain-per-cost", args.min_gain_per_cost, args.min_gain_per_cost >= 0, "a number >= 0"),
        ("--min-accuracy-gain", args.min_accuracy_gain, 0 <= args.min_accuracy_gain <= 1, "a number in [0, 1]"),
        ("--budget", args.budget, args.budget >= 0, "a number >= 0 (0: no budget)"),
    )
    for flag, value, ok, expected in checks:
        if not ok:
            raise SensorimotorError(f"{flag} {value}: expected {expected}")
    return StopRule(args.confidence, args.min_gain_per_cost, args.budget or float("inf"), args.min_accuracy_gain)


def _check_session_out(out: Path, stems: list[Path]) -> None:
    """Before the exploration: ``out`` can be written, and what it would write replaces only ours.

    ``out`` may not be a dataset, a run or a saved model; a session log or figure of the same
    name may be replaced only if it is a session of ours (its ``.jsonl`` says so).
    """
    from sensorimotor.data.store import SCHEMA_FILE
    from sensorimotor.experiments.runner import RUN_FILE, prepare_out_dir
    from sensorimotor.tasks.active_model import is_session_log

    prepare_out_dir(out, keep=False)  # a file, a read-only mount: one line now, not after the exploration
    for marker, what in ((SCHEMA_FILE, "a dataset"), (RUN_FILE, "a run"), ("model.json", "a saved model")):
        if (out / marker).is_file():
            raise SensorimotorError(
                f"--out {printable(str(out))}: is {what}; session logs go into a directory of their own "
                "(a new or empty one, or one of earlier sessions)"
            )
    for stem in stems:
        log, figure = stem.with_name(stem.name + ".jsonl"), stem.with_name(stem.name + ".png")
        taken = [p for p in (log, figure) if p.exists() or p.is_symlink()]
        if taken and not is_session_log(log):
            raise SensorimotorError(
                f"--out {printable(str(out))}: {printable(taken[0].name)} exists and is not a session of ours; "
                "refusing to replace it: use another --out"
            )


def _cmd_explore(args: argparse.Namespace) -> int:
    import numpy as np

    from sensorimotor.data.store import atomic_write_bytes
    from sensorimotor.report.figures import exploration_figure
    from sensorimotor.tasks.active import POLICIES
    from sensorimotor.tasks.active_model import (
        ActiveModel,
        explore_object,
        first_unseen_trial,
        live_simulator,
        live_streams,
        session_header,
        session_log,
        session_stem,
        write_session_log,
    )

    model = ActiveModel.load(args.model)
    if args.query is not None and args.query != model.query:
        raise SensorimotorError(
            f"--query {args.query}: the model answers {model.query!r}; train one for {args.query!r} with "
            f"`sensorimotor model fit-active --data DATA --query {args.query} --out MODEL`"
        )
    if args.policy not in POLICIES:
        raise InvalidOptionError("--policy", args.policy, POLICIES)
    sim = live_simulator(model, args.scene, seed=args.seed)
    objects = args.objects.split(",") if args.objects else sim.objects[:1]
    unknown = [o for o in objects if o not in sim.objects]
    if unknown:
        raise InvalidOptionError("--objects", unknown[0], tuple(sim.objects))
    trial = args.trial or first_unseen_trial(model, args.seed)
    if trial < first_unseen_trial(model, args.seed):
        raise SensorimotorError(
            f"--trial {trial}: with seed {args.seed} that trial is in the model's training data; "
            f"use --trial {first_unseen_trial(model, args.seed)} or later, or another --seed"
        )
    rule = None if args.policy == "all" else _stop_rule(args)
    out = Path(args.out)
    _check_session_out(out, [session_stem(out, obj, trial, args.policy) for obj in objects])

    def show(step: Any) -> None:
        top = np.argsort(-step.posterior)[:3]
        belief = ", ".join(f"{model.classes[i]} {step.posterior[i]:.2f}" for i in top)
        print(f"  {step.behavior:<8} cost {step.cost:.2f} (spent {step.spent:.2f}; expected gain "
              f"{step.gain_per_cost:.3f} bits per unit)  ->  {belief}")  # fmt: skip

    correct = 0
    for obj in objects:
        truth = model.answers.get(obj)
        print(f"{obj} (trial {trial}, seed {args.seed}; query {model.query!r}, truth {truth}), policy {args.policy}:")
        perform = live_streams(sim, obj, trial)
        result = explore_object(model, perform, policy=args.policy, rule=rule, seed=args.seed, on_step=show)
        header = session_header(model, model_dir=str(args.model), scene=args.scene, obj=obj, trial=trial,
                                seed=args.seed, policy=args.policy, rule=rule, budget=args.budget)  # fmt: skip
        records = session_log(model, result, header=header, truth=truth)
        decision = records[-1]
        correct += bool(decision["correct"])
        verdict = {True: "correct", False: "wrong", None: "truth unknown"}[decision["correct"]]
        print(f"  answer: {decision['answer']} ({verdict}) after {decision['behaviors']} behaviour(s), "
              f"cost {decision['spent']:.2f}; stopped: {decision['stopped']}")  # fmt: skip
        stem = session_stem(out, obj, trial, args.policy)
        write_session_log(stem, records)
        atomic_write_bytes(stem.with_name(stem.name + ".png"), exploration_figure(records))
        print(f"  wrote {stem}.jsonl and {stem}.png")
    if len(objects) > 1:
        print(f"{correct} of {len(objects)} answered correctly")
    return EXIT_OK


def _add_explore_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    common = [common_options()]
    p = sub.add_parser(
        "explore",
        parents=common,
        help="closed loop: the simulated robot explores objects until the policy can answer the query",
    )
    p.add_argument("--model", required=True, help="a directory written by `sensorimotor model fit-active`")
    p.add_argument("--scene", required=True, help="the simulation preset the model was trained on")
    p.add_argument("--objects", help="comma-separated objects of the scene (default: its first)")
    p.add_argument("--query", help="the model's query (checked; a model answers the query it was trained for)")
    p.add_argument("--seed", type=int, default=0, help="seed of the live interactions and of the random policy")
    p.add_argument("--trial", type=int, help="trial number to perform (default: the first the model never saw)")
    p.add_argument("--policy", default="info-gain-per-cost", help="info-gain-per-cost (default), greedy-entropy, "
                   "random, best-fixed or all")  # fmt: skip
    p.add_argument("--confidence", type=float, default=0.9, help="stop at this belief in the top answer (0.9)")
    p.add_argument("--min-gain-per-cost", type=float, default=0.0, help="stop below this expected gain per cost")
    # The default is tasks.active.ACCURACY_GAIN_STOP (a test holds them equal; that module is slow to import).
    p.add_argument("--min-accuracy-gain", type=float, default=0.02,
                   help="stop when no untried behaviour is expected to raise the chance of a right answer by this "
                   "much per mean behaviour's cost (0.02: two points; 0: never)")  # fmt: skip
    p.add_argument("--budget", type=float, default=0.0, help="stop before exceeding this cost (0: none)")
    p.add_argument("--out", default="runs/explore", help="where the session logs and figures go (runs/explore)")
    p.set_defaults(func=_cmd_explore)
