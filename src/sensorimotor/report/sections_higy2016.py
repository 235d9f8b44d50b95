"""Report sections of ``higy2016``: single contexts, object pairs, strategies, procedures, sessions."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from sensorimotor.report.figures import bars_with_reference, heatmap, lines
from sensorimotor.report.formatting import percent, plus_minus, yes_no
from sensorimotor.report.registry import register_headline, register_report
from sensorimotor.report.types import Figure, ReportInput, Section, SectionSpec, Table, build_sections

if TYPE_CHECKING:
    from sensorimotor.experiments.metrics.higy2016 import Higy2016Metrics, SpreadJSON

#: Session counts at which the paper reports 100% for all procedures together (Fig. 9).
PAPER_PERFECT_SESSIONS = (7, 8, 9)


def _bars(spreads: Mapping[str, SpreadJSON]) -> tuple[list[str], list[float], list[float]]:
    labels = list(spreads)
    return labels, [percent(spreads[k])[0] for k in labels], [percent(spreads[k])[1] for k in labels]


def _curves(
    groups: Mapping[str, Mapping[str, SpreadJSON]],
) -> tuple[list[int], dict[str, tuple[list[float], list[float]]]]:
    ks = sorted({int(k) for d in groups.values() for k in d})
    series = {
        name: ([percent(d.get(str(k)))[0] for k in ks], [percent(d.get(str(k)))[1] for k in ks])
        for name, d in groups.items()
    }
    return ks, series


def _chance(run: ReportInput[Higy2016Metrics]) -> float:
    return 100 * run.metrics["chance"]


def intro_paragraphs(run: ReportInput[Higy2016Metrics]) -> list[str]:
    """Sessions, splits, the RLS set-up and what the paper's numbers are for."""
    m, cfg, ref = run.metrics, run.config, run.reference
    return [
        f"{m['n_objects']} objects (chance {_chance(run):.1f}%), {m['n_sessions']} sessions in every selected context "
        f"({m['n_sessions_dropped']} dropped for missing a context); per object {cfg['n_test_sessions']} random "
        f"sessions test and the rest train ({m['n_train']} / {m['n_test']}), {cfg['repetitions']} repetition(s); "
        f"mean ± std over repetitions. Procedures: {', '.join(m['procedures'])}; studied alone: {m['procedure']}.",
        f"RLS with {cfg['kernel']} kernel (second layer {cfg['second_kernel']}), lambda and sigma by leave-one-out "
        f"({cfg['n_lambdas']} x {cfg['n_sigmas']} grid); second-layer training inputs: the first layer's "
        f"{cfg['train_scores']} scores. Streams become {cfg['features']} features "
        f"({cfg['n_fourier']} Fourier coefficients per channel).",
        f"The paper's numbers ({ref.get('source', 'Higy et al. 2016')}) are for its own iCub dataset; on other data "
        "only the shape of the results compares.",
    ]


def checks_table(run: ReportInput[Higy2016Metrics]) -> Table:
    """The paper's findings, ours beside them, and whether each holds."""
    return Table(
        "The paper's findings and ours (percent)",
        ["finding", "paper", "ours", "holds"],
        [[c["fact"], c["paper"], c["ours"], yes_no(c["holds"])] for c in run.metrics["shape_checks"]],
    )


def modality_table(run: ReportInput[Higy2016Metrics]) -> Table:
    """Fig. 3 as a table: the accuracy of every single context of the main procedure."""
    return Table(
        f"Fig. 3: single-context accuracy (%), {run.metrics['procedure']}",
        ["context", "accuracy"],
        [[n, plus_minus(s)] for n, s in run.metrics["accuracy_by_modality"].items()],
    )


def modality_figure(run: ReportInput[Higy2016Metrics]) -> Figure:
    """Fig. 3: single-context accuracy as bars."""
    main = run.metrics["procedure"]
    labels, means, stds = _bars(run.metrics["accuracy_by_modality"])
    return Figure(
        "accuracy_by_modality",
        f"Fig. 3: accuracy of each context of {main} alone (multiclass RLS)",
        bars_with_reference(labels, means, stds, chance=_chance(run), title=f"{main}: single contexts"),
    )


def hard_pairs_paragraphs(run: ReportInput[Higy2016Metrics]) -> list[str] | None:
    """Where no pair is below 100%, say so (the table would be a header alone)."""
    m = run.metrics
    if any(r["best_accuracy"] < 1.0 - 1e-9 for r in m["pair_table"]):
        return None
    return [f"Every one of the {len(m['pair_table'])} object pairs is told apart 100% by some context."]


def hard_pairs_table(run: ReportInput[Higy2016Metrics]) -> Table | None:
    """Figs. 4-5 as a table: the object pairs no context separates perfectly, hardest first (None: there are none)."""
    m = run.metrics
    hard = sorted(m["pair_table"], key=lambda r: r["best_accuracy"])
    rows = [
        [" vs ".join(r["pair"]), f"{100 * r['best_accuracy']:.1f}", ", ".join(r["best_modalities"])]
        for r in hard
        if r["best_accuracy"] < 1.0 - 1e-9
    ]
    if not rows:
        return None
    return Table(
        "Figs. 4-5: object pairs below 100% with every context "
        f"(mean best pair accuracy {100 * m['pair_best_mean']:.1f}%)",
        ["pair", "best accuracy (%)", "best contexts"],
        rows,
    )


def pair_figure(run: ReportInput[Higy2016Metrics]) -> Figure:
    """Fig. 4: the best accuracy of every object pair as a symmetric heatmap."""
    rows = run.metrics["pair_table"]
    objects = sorted({o for r in rows for o in r["pair"]})
    grid = np.full((len(objects), len(objects)), np.nan)
    for r in rows:
        i, j = (objects.index(o) for o in r["pair"])
        grid[i, j] = grid[j, i] = 100 * r["best_accuracy"]
    return Figure(
        "pair_best_accuracy",
        f"Fig. 4: best accuracy over the contexts of {run.metrics['procedure']} of a binary RLS for each object "
        "pair (%)",
        heatmap(objects, objects, grid, title="best pair accuracy (%)", vmax=100.0),
    )


def pair_share_figure(run: ReportInput[Higy2016Metrics]) -> Figure:
    """Fig. 5: how often each context is the best one for a pair."""
    share = run.metrics["pair_best_share"]
    return Figure(
        "pair_best_share",
        "Fig. 5: share of object pairs for which each context reaches the best accuracy (%)",
        bars_with_reference(
            list(share), [100 * v for v in share.values()], [0.0] * len(share), ylabel="pairs (%)", title="best context"
        ),
    )


def strategy_table(run: ReportInput[Higy2016Metrics]) -> Table:
    """Fig. 6 for the main procedure: accuracy per combination strategy."""
    return Table(
        f"Fig. 6: accuracy (%), {run.metrics['procedure']}",
        ["strategy", "accuracy"],
        [[s, plus_minus(v)] for s, v in run.metrics["accuracy_by_strategy"].items()],
    )


def strategy_by_procedure_table(run: ReportInput[Higy2016Metrics]) -> Table:
    """Fig. 6 for every procedure: strategies by rows, procedures by columns."""
    by_proc = run.metrics["accuracy_by_strategy_by_procedure"]
    names = list(dict.fromkeys(s for d in by_proc.values() for s in d))
    return Table(
        "Fig. 6: accuracy (%) by strategy and procedure ('all': every procedure's contexts together)",
        ["strategy", *by_proc],
        [[s, *[plus_minus(by_proc[p].get(s)) for p in by_proc]] for s in names],
    )


def strategy_figure(run: ReportInput[Higy2016Metrics]) -> Figure:
    """Fig. 6: the strategies of the main procedure as bars."""
    m = run.metrics
    labels, means, stds = _bars(m["accuracy_by_strategy"])
    return Figure(
        "accuracy_by_strategy",
        f"Fig. 6: the combination strategies over the contexts of {m['procedure']}; best-single = {m['best_single']}",
        bars_with_reference(labels, means, stds, chance=_chance(run), title=f"{m['procedure']}: strategies"),
    )


def _procedures(m: Higy2016Metrics) -> dict[str, SpreadJSON]:
    """Accuracy per procedure, then per procedure with one feature kind only."""
    proc = dict(m["accuracy_by_procedure"])
    for p, d in m["accuracy_by_procedure_feature"].items():
        for f, v in d.items():
            if f != "both":
                proc[f"{p} ({f})"] = v
    return proc


def procedure_table(run: ReportInput[Higy2016Metrics]) -> Table:
    """Fig. 7 as a table."""
    return Table(
        "Fig. 7: accuracy (%)",
        ["procedure", "accuracy"],
        [[p, plus_minus(v)] for p, v in _procedures(run.metrics).items()],
    )


def procedure_figure(run: ReportInput[Higy2016Metrics]) -> Figure:
    """Fig. 7: every procedure (and feature kind) as bars, the paper's 'all' beside ours."""
    proc = _procedures(run.metrics)
    labels, means, stds = _bars(proc)
    paper = {"all": run.reference.get("accuracy_by_procedure", {}).get("all")} if "all" in proc else {}
    return Figure(
        "accuracy_by_procedure",
        f"Fig. 7: {run.config['procedure_strategy']} over each procedure's contexts (and one feature only), "
        "and all together",
        bars_with_reference(
            labels,
            means,
            stds,
            reference={k: v for k, v in paper.items() if v is not None} or None,
            reference_label="Higy et al. 2016",
            chance=_chance(run),
            title="procedures",
        ),
    )


def sessions_table(run: ReportInput[Higy2016Metrics]) -> Table:
    """Figs. 8-9 as a table: accuracy by number of sessions combined, per context and per procedure."""
    curves = run.metrics["accuracy_by_n_sessions"]
    ks, _ = _curves(curves["modality"])
    return Table(
        "Figs. 8-9: accuracy (%) by number of sessions combined",
        ["group", *[str(k) for k in ks]],
        [
            [name, *[plus_minus(d.get(str(k))) for k in ks]]
            for name, d in {**curves["modality"], **curves["procedure"]}.items()
        ],
    )


def sessions_modality_figure(run: ReportInput[Higy2016Metrics]) -> Figure:
    """Fig. 8: accuracy by sessions combined, each context of the main procedure."""
    ks, series = _curves(run.metrics["accuracy_by_n_sessions"]["modality"])
    return Figure(
        "accuracy_by_n_sessions_modality",
        "Fig. 8: accuracy when the scores of k test sessions of an object are summed, each context of "
        f"{run.metrics['procedure']}",
        lines(ks, series, xlabel="sessions combined", chance=_chance(run)),
    )


def sessions_procedure_figure(run: ReportInput[Higy2016Metrics]) -> Figure:
    """Fig. 9: accuracy by sessions combined, per procedure; the paper's 100% for all of them as points."""
    by_proc = run.metrics["accuracy_by_n_sessions"]["procedure"]
    ks, series = _curves(by_proc)
    paper_ks = [k for k in PAPER_PERFECT_SESSIONS if ks and k <= ks[-1]]
    ref = {"paper, all procedures": (paper_ks, [100.0] * len(paper_ks))} if "all" in by_proc and paper_ks else None
    return Figure(
        "accuracy_by_n_sessions_procedure",
        f"Fig. 9: the same for {run.config['procedure_strategy']} over each procedure and all together",
        lines(ks, series, xlabel="sessions combined", chance=_chance(run), reference=ref),
    )


def _single_contexts_title(run: ReportInput[Higy2016Metrics]) -> str:
    return f"Single contexts ({run.metrics['procedure']})"


SECTIONS = (
    SectionSpec("Summary", paragraphs=[intro_paragraphs], tables=[checks_table]),
    SectionSpec(_single_contexts_title, tables=[modality_table], figures=[modality_figure]),
    SectionSpec(
        "Object pairs",
        paragraphs=[hard_pairs_paragraphs],
        tables=[hard_pairs_table],
        figures=[pair_figure, pair_share_figure],
    ),
    SectionSpec(
        "Combination strategies", tables=[strategy_table, strategy_by_procedure_table], figures=[strategy_figure]
    ),
    SectionSpec("Procedures", tables=[procedure_table], figures=[procedure_figure]),
    SectionSpec(
        "Repeated sessions", tables=[sessions_table], figures=[sessions_modality_figure, sessions_procedure_figure]
    ),
)


def higy2016_sections(run: ReportInput[Higy2016Metrics]) -> list[Section]:
    """The report of a ``higy2016`` run."""
    return build_sections(SECTIONS, run)


def headline(run: ReportInput[Higy2016Metrics]) -> list[Table]:
    """Fig. 6: accuracy per combination strategy for the main procedure."""
    return [strategy_table(run)]


register_headline("higy2016", headline)

register_report("higy2016", higy2016_sections)
