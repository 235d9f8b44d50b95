"""What data an experiment needs, declared, and checked before any work.

Each experiment lists its requirements (:meth:`~sensorimotor.experiments.base.Experiment.requirements`):
frozen objects whose :meth:`Requirement.check` reads a dataset's index (records, specs and
objects; never an array) and the checked configuration, and returns a :class:`Problem` - one
line saying what is missing and which ``--set`` key or importer would fix it - or None.

- The runner checks every requirement before any unit runs and before the run directory is
  made (:func:`require_data`); every unmet one is named in the one line of its
  :class:`~sensorimotor.errors.DataRequirementError`.
- ``sensorimotor data info`` lists which experiments a dataset can run with their default
  configuration and, for the others, why not (:func:`experiment_readiness`).

The generic requirements below cover what several experiments need (names that exist, streams
or feature vectors, categories, objects per category, sessions per object, numeric
properties, interaction metadata); :class:`Condition` holds what only one experiment needs.
Configuration-only checks (options that must agree with each other, an extra that must be
installed) stay in the experiment's ``check_config``.

Examples
--------
>>> from sensorimotor.data.synthetic import make_synthetic_dataset
>>> from types import SimpleNamespace
>>> ds = make_synthetic_dataset(n_categories=2, objects_per_category=1, seed=0)
>>> ObjectsPerCategory(2).check(ds, SimpleNamespace()).message  # doctest: +ELLIPSIS
'2 of 2 categories have fewer than 2 objects (c0: 1, c1: 1)'
>>> KnownNames("behaviors", "behavior").check(ds, SimpleNamespace(behaviors=["lift"])) is None
True
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Literal

from sensorimotor.data.dataset import Dataset, InteractionRecord
from sensorimotor.errors import DataRequirementError, SensorimotorError
from sensorimotor.wording import plural

if TYPE_CHECKING:
    from sensorimotor.experiments.base import Experiment

#: A (behaviour, modality) pair.
Context = tuple[str, str]
#: The contexts a configuration selects: ``(dataset, config) -> contexts``.
ContextSelector = Callable[[Dataset, Any], Sequence[Context]]
#: What a context must hold: streams, feature vectors, or either.
Holding = Literal["streams", "features", "data"]
#: What a name given in an option must name.
NameKind = Literal["behavior", "modality", "category", "property"]
#: A count needed: a number, or one computed from the configuration.
Minimum = int | Callable[[Any], int]
#: How to fix a problem: a fixed text, or one made from the dataset and the configuration.
Fix = str | Callable[[Dataset, Any], str]

_HOLDING_WORDS = {"streams": "streams", "features": "feature vectors", "data": "streams or feature vectors"}
_KIND_WORDS = {
    "behavior": ("behaviour", "behaviours"),
    "modality": ("modality", "modalities"),
    "category": ("category", "categories"),
    "property": ("property", "properties"),
}
#: Names shown in a message before "and N more" (CY101 has 100 objects).
_SHOWN = 8


@dataclass(frozen=True)
class Problem:
    """One unmet requirement.

    Attributes
    ----------
    requirement : str
        Which requirement (its :attr:`Requirement.title`).
    message : str
        One line: what is missing and which ``--set`` key or importer would fix it.
    """

    requirement: str
    message: str

    def __str__(self) -> str:
        return self.message


class Requirement(ABC):
    """Something an experiment needs of a dataset; subclasses are frozen dataclasses."""

    #: Whether an unmet :class:`KnownNames` makes this requirement moot (not checked then): what a
    #: selection with a name that is not there leaves says nothing more.
    after_names: ClassVar[bool] = False

    @property
    def title(self) -> str:
        """A short name of the requirement (its class's, or a :class:`Condition`'s own)."""
        return type(self).__name__

    @abstractmethod
    def check(self, dataset: Dataset, config: Any) -> Problem | None:
        """The problem when ``dataset`` cannot give what ``config`` asks, else None; reads no array."""

    @abstractmethod
    def describe(self) -> str:
        """One line: what the requirement needs (for listings and documentation)."""

    def _problem(self, message: str) -> Problem:
        return Problem(self.title, message)


# -- helpers --------------------------------------------------------------------------------
def shown(names: Iterable[object], limit: int = _SHOWN) -> str:
    """Names as ``a, b, c`` (``a, b and 3 more`` past ``limit``); ``none`` for none."""
    items = [str(n) for n in names]
    if not items:
        return "none"
    if len(items) <= limit:
        return ", ".join(items)
    return ", ".join(items[:limit]) + f" and {len(items) - limit} more"


def _values(value: object) -> list[str]:
    """An option's names as a list (None: none; a string: itself)."""
    if value is None:
        return []
    if isinstance(value, str):
        return [value]
    return [str(v) for v in value]  # type: ignore[attr-defined]


def _minimum(minimum: Minimum, config: Any) -> int:
    return int(minimum(config) if callable(minimum) else minimum)


def _fix(fix: Fix, dataset: Dataset, config: Any) -> str:
    text = fix(dataset, config) if callable(fix) else fix
    return f"; {text}" if text else ""


def _holds(kinds: set[str] | None, holding: Holding) -> bool:
    if not kinds:
        return False
    return bool(kinds) if holding == "data" else holding in kinds


def contexts_holding(dataset: Dataset, holding: Holding) -> list[Context]:
    """The contexts of ``dataset`` that hold ``holding``, in :meth:`Dataset.contexts` order."""
    kinds = dataset.context_holdings()
    return [c for c in dataset.contexts() if _holds(kinds.get(c), holding)]


def context_name(context: Context) -> str:
    return f"{context[0]}/{context[1]}"


def _known(dataset: Dataset, kind: NameKind) -> Sequence[str]:
    if kind == "behavior":
        return dataset.behaviors
    if kind == "modality":
        return dataset.modalities
    if kind == "category":
        return dataset.categories
    return tuple(dataset.property_specs)


# -- generic requirements -------------------------------------------------------------------
@dataclass(frozen=True)
class KnownNames(Requirement):
    """The names given in option ``option`` (a name, a list of names or None) exist in the dataset.

    A name that is not there would silently select nothing.

    Parameters
    ----------
    option : str
        The configuration field (and ``--set`` key).
    kind : {"behavior", "modality", "category", "property"}
        What the names name; behaviours, modalities and categories count where they have an
        interaction.
    """

    option: str
    kind: NameKind

    def check(self, dataset: Dataset, config: Any) -> Problem | None:
        value = getattr(config, self.option)
        known = _known(dataset, self.kind)
        unknown = [v for v in _values(value) if v not in known]
        if not unknown:
            return None
        one, many = _KIND_WORDS[self.kind]
        what = f"is not a {one}" if len(unknown) == 1 else f"are not {many}"
        return self._problem(
            f"{self.option}={value!r}: {shown(repr(u) for u in unknown)} {what} of the dataset; "
            f"expected {'one' if isinstance(value, str) else 'some'} of: {shown(known, 20)} (--set {self.option}=...)"
        )

    def describe(self) -> str:
        return f"the {self.kind} names of option {self.option!r} exist in the dataset"


@dataclass(frozen=True)
class SelectedContexts(Requirement):
    """The configuration selects at least one context that holds ``holding``.

    Parameters
    ----------
    select : callable
        ``(dataset, config) -> contexts``: the experiment's own selection.
    holding : {"streams", "features", "data"}
    options : str
        The options that select, for the message (``"behaviors/modalities"``).
    fix : str or callable
        How to get some: which ``--set`` keys, or which importer.
    """

    select: ContextSelector
    holding: Holding = "data"
    options: str = "behaviors/modalities"
    fix: Fix = ""

    after_names: ClassVar[bool] = True

    def check(self, dataset: Dataset, config: Any) -> Problem | None:
        kinds = dataset.context_holdings()
        if any(_holds(kinds.get(c), self.holding) for c in self.select(dataset, config)):
            return None
        have = [context_name(c) for c in contexts_holding(dataset, self.holding)]
        return self._problem(
            f"no (behaviour, modality) context with {_HOLDING_WORDS[self.holding]} is left after the "
            f"{self.options} selection (the dataset's: {shown(have)}){_fix(self.fix, dataset, config)}"
        )

    def describe(self) -> str:
        return f"at least one selected context with {_HOLDING_WORDS[self.holding]}"


@dataclass(frozen=True)
class ContextsHold(Requirement):
    """Every context the configuration names is in the dataset and holds ``holding``.

    Parameters
    ----------
    contexts : callable
        ``(dataset, config) -> contexts`` the run reads.
    holding : {"streams", "features", "data"}
    fix : str or callable
    """

    contexts: ContextSelector
    holding: Holding = "data"
    fix: Fix = ""

    def check(self, dataset: Dataset, config: Any) -> Problem | None:
        kinds = dataset.context_holdings()
        wanted = list(dict.fromkeys(self.contexts(dataset, config)))
        absent = [c for c in wanted if c not in kinds]
        lacking = [c for c in wanted if c in kinds and not _holds(kinds[c], self.holding)]
        if not absent and not lacking:
            return None
        parts = []
        if absent:
            verb = "context {} is" if len(absent) == 1 else "contexts {} are"
            parts.append(verb.format(shown(context_name(c) for c in absent)) + " not in the dataset")
        if lacking:
            verb = "context {} has" if len(lacking) == 1 else "contexts {} have"
            parts.append(verb.format(shown(context_name(c) for c in lacking)) + f" no {_HOLDING_WORDS[self.holding]}")
        have = shown(context_name(c) for c in contexts_holding(dataset, self.holding))
        return self._problem(
            f"{', and '.join(parts)} (contexts with {_HOLDING_WORDS[self.holding]}: {have})"
            f"{_fix(self.fix, dataset, config)}"
        )

    def describe(self) -> str:
        return f"the contexts the configuration names, with {_HOLDING_WORDS[self.holding]}"


@dataclass(frozen=True)
class ModalitiesHold(Requirement):
    """Every modality named by option ``option`` holds ``holding`` (by its spec).

    Parameters
    ----------
    option : str
        A configuration field of modality names (None: not checked here).
    holding : {"streams", "features"}
    fix : str or callable
    """

    option: str
    holding: Literal["streams", "features"]
    fix: Fix = ""

    def check(self, dataset: Dataset, config: Any) -> Problem | None:
        specs = dataset.modality_specs
        bad = [
            m
            for m in _values(getattr(config, self.option))
            if m in specs and not (specs[m].has_stream if self.holding == "streams" else specs[m].has_features)
        ]
        if not bad:
            return None
        fitting = [m for m, s in specs.items() if (s.has_stream if self.holding == "streams" else s.has_features)]
        return self._problem(
            f"{self.option}: modality {shown(repr(m) for m in bad)} holds no {_HOLDING_WORDS[self.holding]} "
            f"(modalities with {_HOLDING_WORDS[self.holding]}: {shown(fitting)}){_fix(self.fix, dataset, config)}"
        )

    def describe(self) -> str:
        return f"the modalities of option {self.option!r} hold {_HOLDING_WORDS[self.holding]}"


@dataclass(frozen=True)
class EnoughObjects(Requirement):
    """At least ``minimum`` objects with interactions."""

    minimum: Minimum
    because: str = ""
    fix: Fix = ""

    def check(self, dataset: Dataset, config: Any) -> Problem | None:
        need, have = _minimum(self.minimum, config), len(dataset.object_names)
        if have >= need:
            return None
        why = f" ({self.because})" if self.because else ""
        return self._problem(
            f"{plural(have, 'object')} with interactions: at least {need} needed{why}{_fix(self.fix, dataset, config)}"
        )

    def describe(self) -> str:
        return "enough objects" + (f" ({self.because})" if self.because else "")


@dataclass(frozen=True)
class EnoughCategories(Requirement):
    """At least ``minimum`` categories of objects with interactions.

    ``because`` may be a callable of the configuration, to name the options that ask for them.
    """

    minimum: Minimum
    because: str | Callable[[Any], str] = ""
    fix: Fix = ""

    def check(self, dataset: Dataset, config: Any) -> Problem | None:
        need, have = _minimum(self.minimum, config), len(dataset.categories)
        if have >= need:
            return None
        because = self.because(config) if callable(self.because) else self.because
        why = f" ({because})" if because else ""
        return self._problem(
            f"{plural(have, 'category')} of objects: at least {need} needed{why}{_fix(self.fix, dataset, config)}"
        )

    def describe(self) -> str:
        return "enough object categories"


@dataclass(frozen=True)
class ObjectsPerCategory(Requirement):
    """Every category has at least ``minimum`` objects (in each context of ``contexts``, if given).

    Parameters
    ----------
    minimum : int or callable
    contexts : callable, optional
        ``(dataset, config) -> contexts`` in which to count the objects that have interactions;
        None: the whole dataset.
    categories : callable, optional
        ``(dataset, config) -> categories`` the run splits into folds; None: every one.
    because : str
        What needs them (``"the object folds inside the held-out categories"``).
    fix : str or callable
    """

    minimum: Minimum
    contexts: ContextSelector | None = None
    categories: Callable[[Dataset, Any], Iterable[str]] | None = None
    because: str = ""
    fix: Fix = ""

    def _places(self, dataset: Dataset, config: Any) -> list[tuple[str, Mapping[str, set[str]]]]:
        """(where, category -> its objects there) for the dataset or each context counted."""
        category_of = {o: dataset.objects[o].category for o in dataset.object_names}
        if self.contexts is None:
            return [("", _members(category_of, dataset.object_names))]
        present: dict[Context, set[str]] = {}
        for r in dataset.records:
            for m in r.modalities:
                present.setdefault((r.behavior, m), set()).add(r.object)
        # A context that is not there is another requirement's problem.
        wanted = [c for c in dict.fromkeys(self.contexts(dataset, config)) if c in present]
        return [(f" in context {context_name(c)}", _members(category_of, present[c])) for c in wanted]

    def check(self, dataset: Dataset, config: Any) -> Problem | None:
        need = _minimum(self.minimum, config)
        chosen = dataset.categories if self.categories is None else self.categories(dataset, config)
        checked = list(dict.fromkeys(chosen))
        short = []
        for where, members in self._places(dataset, config):
            few = [(c, len(members.get(c, ()))) for c in checked if len(members.get(c, ())) < need]
            if few:
                short.append((where, few))
        if not short:
            return None
        where, few = short[0]
        counts = shown(f"{c}: {n}" for c, n in few)
        more = f"; so do {plural(len(short) - 1, 'more context')}" if len(short) > 1 else ""
        why = f"; {self.because} need {need} per category" if self.because else ""
        return self._problem(
            f"{len(few)} of {plural(len(checked), 'category')} have fewer than {need} objects{where} ({counts}){more}"
            f"{why}{_fix(self.fix, dataset, config)}"
        )

    def describe(self) -> str:
        return "enough objects in every category" + (f" for {self.because}" if self.because else "")


def _members(category_of: Mapping[str, str], objects: Iterable[str]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for o in objects:
        out.setdefault(category_of[o], set()).add(o)
    return out


@dataclass(frozen=True)
class SessionsPerObject(Requirement):
    """Every object has at least ``minimum`` sessions (trials) that every selected context holds.

    Parameters
    ----------
    minimum : int or callable
    sessions : callable
        ``(dataset, config) -> (object, trial) pairs`` the run may use.
    because : str or callable
        Which options ask for them (a callable of the configuration).
    fix : str or callable
    """

    minimum: Minimum
    sessions: Callable[[Dataset, Any], Iterable[tuple[str, int]]]
    because: str | Callable[[Any], str] = ""
    fix: Fix = ""

    def check(self, dataset: Dataset, config: Any) -> Problem | None:
        counts = dict.fromkeys(dataset.object_names, 0)
        for o, _ in self.sessions(dataset, config):
            counts[o] = counts.get(o, 0) + 1
        need = _minimum(self.minimum, config)
        # No session at all: nothing is selected, which the requirements on contexts report.
        if not any(counts.values()) or min(counts.values()) >= need:
            return None
        fewest = min(counts, key=lambda o: counts[o])
        because = self.because(config) if callable(self.because) else self.because
        why = f": {because}" if because else f": at least {need} needed"
        return self._problem(
            f"object {fewest!r} has {plural(counts[fewest], 'session')} in every selected context{why}"
            f"{_fix(self.fix, dataset, config)}"
        )

    def describe(self) -> str:
        return "enough sessions (trials) of every object in every selected context"


@dataclass(frozen=True)
class NumericProperties(Requirement):
    """Every property ``names`` gives is a numeric object property, and there is at least one.

    Parameters
    ----------
    names : callable
        ``(dataset, config) -> property names`` the run orders or groups by.
    option : str
        The option that chooses them (for the message).
    default : str
        What the option's default takes, for the message when it finds none.
    """

    names: Callable[[Dataset, Any], Sequence[str]]
    option: str
    default: str = ""

    def check(self, dataset: Dataset, config: Any) -> Problem | None:
        specs = dataset.property_specs
        numeric = sorted(n for n, s in specs.items() if s.type == "number")
        names = list(self.names(dataset, config))
        if not names:
            default = f" ({self.default})" if self.default else ""
            return self._problem(
                f"{self.option}: no property to use{default}; the dataset's numeric object properties: "
                f"{shown(numeric)} (--set {self.option}='[\"NAME\"]', or give the objects numeric properties "
                "in objects.csv)"
            )
        bad = [n for n in names if n not in specs or specs[n].type != "number"]
        if not bad:
            return None
        return self._problem(
            f"{self.option}: {shown(repr(n) for n in bad)} is not a numeric object property of the dataset; "
            f"expected some of: {shown(numeric)} (--set {self.option}=...)"
        )

    def describe(self) -> str:
        return f"numeric object properties (option {self.option!r})"


@dataclass(frozen=True)
class DistinctValues(Requirement):
    """Every property ``names`` gives has at least ``minimum`` distinct values among the objects.

    Non-numeric or unknown properties are skipped (:class:`NumericProperties` reports them).
    """

    names: Callable[[Dataset, Any], Sequence[str]]
    minimum: Minimum
    because: str = ""
    fix: Fix = ""

    def check(self, dataset: Dataset, config: Any) -> Problem | None:
        need = _minimum(self.minimum, config)
        present = set(dataset.object_names)
        for name in self.names(dataset, config):
            spec = dataset.property_specs.get(name)
            if spec is None or spec.type != "number":
                continue
            values = {v for o, v in dataset.property_values(name).items() if o in present and v == v}  # not NaN
            if len(values) < need:
                why = f" ({self.because})" if self.because else ""
                return self._problem(
                    f"property {name!r} has {plural(len(values), 'distinct value')} among the objects: "
                    f"at least {need} needed{why}{_fix(self.fix, dataset, config)}"
                )
        return None

    def describe(self) -> str:
        return "enough distinct values of each numeric property used" + (f" ({self.because})" if self.because else "")


@dataclass(frozen=True)
class InteractionMetadata(Requirement):
    """Every interaction ``records`` gives has metadata ``key`` (None allowed as a value).

    Parameters
    ----------
    key : str
        The metadata key (``"entry_time"``).
    records : callable
        ``(dataset, config) -> records`` the run reads.
    because : str
        What the key means and who needs it.
    fix : str or callable
    """

    key: str
    records: Callable[[Dataset, Any], Iterable[InteractionRecord]]
    because: str = ""
    fix: Fix = ""

    def check(self, dataset: Dataset, config: Any) -> Problem | None:
        missing = [r.id for r in self.records(dataset, config) if self.key not in r.metadata]
        if not missing:
            return None
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        why = f": {self.because}" if self.because else ""
        return self._problem(
            f"interaction {missing[0]!r}{more} has no {self.key!r} metadata{why}{_fix(self.fix, dataset, config)}"
        )

    def describe(self) -> str:
        return f"metadata {self.key!r} on every interaction used"


@dataclass(frozen=True)
class Condition(Requirement):
    """A requirement of one experiment's own, given as a function.

    Parameters
    ----------
    name : str
        Its short name (:attr:`Requirement.title`).
    needs : str
        One line: what it needs (:meth:`describe`).
    test : callable
        ``(dataset, config) -> str or None``: the problem's one line, or None.
    """

    name: str
    needs: str
    test: Callable[[Dataset, Any], str | None]

    @property
    def title(self) -> str:
        return self.name

    def check(self, dataset: Dataset, config: Any) -> Problem | None:
        message = self.test(dataset, config)
        return None if message is None else self._problem(message)

    def describe(self) -> str:
        return self.needs


# -- checking -------------------------------------------------------------------------------
def check_requirements(requirements: Iterable[Requirement], dataset: Dataset, config: Any) -> list[Problem]:
    """Every unmet requirement's problem, in declaration order.

    A requirement that raises a :class:`SensorimotorError` (a protocol that cannot even be set
    up on the data) counts as unmet, with that error's message.
    """
    out: list[Problem] = []
    names_unknown = False
    for req in requirements:
        if req.after_names and names_unknown:
            continue
        try:
            problem = req.check(dataset, config)
        except SensorimotorError as exc:
            problem = Problem(req.title, str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
        if problem is not None:
            out.append(problem)
            names_unknown = names_unknown or isinstance(req, KnownNames)
    return out


def _label(dataset: Dataset) -> str:
    where = dataset.stored_at
    return str(where) if where is not None else f"dataset {dataset.info.name!r}"


def require_data(experiment: Experiment, dataset: Dataset, config: Any) -> None:
    """Raise :class:`~sensorimotor.errors.DataRequirementError` naming every unmet requirement.

    Reads only the dataset's index: nothing is computed, written or loaded.
    """
    problems = experiment.data_problems(dataset, config)
    if problems:
        raise DataRequirementError(experiment.name, _label(dataset), [p.message for p in problems])


@dataclass(frozen=True)
class Readiness:
    """Whether an experiment's default configuration can run on a dataset, and if not why."""

    experiment: str
    problems: tuple[str, ...]

    @property
    def runnable(self) -> bool:
        return not self.problems

    def to_json(self) -> dict[str, Any]:
        return {"runnable": self.runnable, "problems": list(self.problems)}


def experiment_readiness(dataset: Dataset, names: Sequence[str] | None = None) -> tuple[Readiness, ...]:
    """Each registered experiment's (or those ``names``) default configuration's problems on ``dataset``.

    Returns
    -------
    tuple of Readiness
        In name order (or the order of ``names``).
    """
    from sensorimotor import experiments  # registers the built-in experiments
    from sensorimotor.experiments.base import get_experiment

    out = []
    for name in names if names is not None else sorted(experiments.EXPERIMENTS):
        exp = get_experiment(name)
        problems = exp.data_problems(dataset, exp.make_config({}))
        out.append(Readiness(name, tuple(p.message for p in problems)))
    return tuple(out)


def readiness_json(readiness: Iterable[Readiness]) -> dict[str, Any]:
    """``{experiment: {"runnable": bool, "problems": [line, ...]}}`` (``data info --json``)."""
    return {r.experiment: r.to_json() for r in readiness}


def render_readiness(readiness: Sequence[Readiness]) -> str:
    """The ``data info`` lines: which experiments the dataset can run (default configuration), and why not.

    One line per experiment, and under one that cannot run, one line per unmet requirement.
    """
    lines = ["  experiments (default configuration; --set may change what they need):"]
    width = max((len(r.experiment) for r in readiness), default=0)
    for r in readiness:
        lines.append(f"    {r.experiment.ljust(width)}  {'runnable' if r.runnable else 'not runnable:'}")
        lines += [f"      - {p}" for p in r.problems]
    return "\n".join(lines)


__all__ = [
    "Condition",
    "ContextsHold",
    "DistinctValues",
    "EnoughCategories",
    "EnoughObjects",
    "InteractionMetadata",
    "KnownNames",
    "ModalitiesHold",
    "NumericProperties",
    "ObjectsPerCategory",
    "Problem",
    "Readiness",
    "Requirement",
    "SelectedContexts",
    "SessionsPerObject",
    "check_requirements",
    "experiment_readiness",
    "readiness_json",
    "render_readiness",
    "require_data",
]
