"""The ``rosbag2`` export: every stream as a topic of a message type the rosbag2 importer reads.

Part of :mod:`sensorimotor.data.export` (which re-exports :func:`export_rosbag2`,
:func:`rosbag2_plan` and :class:`TopicPlan`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from sensorimotor.data._export_common import (
    AUDIO_RATE_HZ,
    ExportReport,
    _check_out,
    _check_unique_keys,
    _export_directory,
    _interactions,
    _modalities_by_kind,
    _skip,
    _write_marker,
    _write_text,
    csv_text,
    objects_csv_text,
)
from sensorimotor.data.dataset import Dataset
from sensorimotor.data.importers.user_csv import MANIFEST_FILE, OBJECTS_FILE
from sensorimotor.data.records import Interaction, Signal
from sensorimotor.data.store import open_dataset
from sensorimotor.errors import SensorimotorError

#: The bag's first message, epoch ns: any fixed time; 0 would read as an unset stamp.
BAG_START_NS = 1_700_000_000 * 1_000_000_000
#: Silence between two interactions' windows in the bag, ns.
BAG_GAP_NS = 1_000_000_000
#: Audio frames per AudioData message (what a driver publishes at a time).
AUDIO_CHUNK_FRAMES = 4096
#: Topic of the marker messages (std_msgs/String, the interaction's key) at each window's end.
MARKER_TOPIC = "/sensorimotor/interaction"
BAG_DIR = "bag"
MODALITIES_FILE = "modalities.csv"

_NS = 1_000_000_000


@dataclass(frozen=True)
class TopicPlan:
    """How one or two stream modalities travel in the bag.

    Attributes
    ----------
    topic : str
        The topic (``.`` in a modality key becomes ``/``: ROS names have no dots).
    msgtype : str
        The message type.
    fields : mapping of str to str
        Message field -> the dataset's modality it carries (``position``/``effort`` of a
        JointState, ``wrench`` of a WrenchStamped, ``data`` of AudioData).
    imported : mapping of str to str
        The dataset's modality -> the modality the rosbag2 importer gives it back as.
    sample_format : str
        For audio: ``S16LE`` (int16 samples) or ``F32LE`` (float32 samples).
    """

    topic: str
    msgtype: str
    fields: Mapping[str, str]
    imported: Mapping[str, str]
    sample_format: str = ""


def _topic_of(key: str) -> str:
    return "/" + key.replace(".", "/")


def _first_signals(dataset: Dataset, modalities: Sequence[str]) -> dict[str, Signal]:
    """One stream per modality (from the first interaction that has it), to plan the topics."""
    first: dict[str, Signal] = {}
    for r in dataset.records:
        wanted = [m for m in r.signal_modalities if m in modalities and m not in first]
        if wanted:
            it = dataset.interaction(r.id)
            first.update({m: it.signals[m] for m in wanted})
        if len(first) == len(modalities):
            break
    return first


def _plan_one(modality: str, s: Signal, imp: Any) -> TopicPlan:
    """The topic of a modality on its own (see :func:`rosbag2_plan`)."""
    whole = s.rate == round(s.rate)
    if s.rate >= AUDIO_RATE_HZ and whole and s.samples.dtype in (np.int16, np.float32):
        fmt = "S16LE" if s.samples.dtype == np.int16 else "F32LE"
        return TopicPlan(_topic_of(modality), imp.AUDIO_DATA, {"data": modality}, {modality: modality}, fmt)
    if s.channels == imp.WRENCH_CHANNELS and s.units == imp.WRENCH_UNITS:
        return TopicPlan(_topic_of(modality), imp.WRENCH_STAMPED, {"wrench": modality}, {modality: modality})
    base, _, suffix = modality.rpartition(".")
    unit = {"position": "rad", "effort": "N*m"}.get(suffix)
    if base and unit is not None and set(s.units) == {unit}:
        return TopicPlan(_topic_of(base), imp.JOINT_STATE, {suffix: modality}, {modality: modality})
    # Any other stream: JointState positions (the generic field), or efforts for torques.
    suffix = "effort" if set(s.units) == {"N*m"} else "position"
    return TopicPlan(_topic_of(modality), imp.JOINT_STATE, {suffix: modality}, {modality: f"{modality}.{suffix}"})


def rosbag2_plan(dataset: Dataset) -> list[TopicPlan]:
    """How each stream modality of ``dataset`` is written to a bag, and its name back.

    - **Audio** (>= 4 kHz, a whole number of Hz, int16 or float32 samples): AudioData with an
      AudioInfo companion (``S16LE`` or ``F32LE``), back as the same modality with channels
      ``ch0``... and unit ``1`` (int16 divided by 32768).
    - **Wrench** (channels ``force.x`` .. ``torque.z`` in N and N*m): WrenchStamped, back as
      itself.
    - ``<key>.position`` in rad and ``<key>.effort`` in N*m: a JointState on ``<key>``
      (both fields in one message when both exist), back as themselves.
    - **Any other stream**: a JointState on the modality's topic, ``effort`` when every unit
      is N*m, else ``position``; back as ``<modality>.effort`` or ``<modality>.position``
      with units N*m or rad, channel names as joint names.

    Raises
    ------
    SensorimotorError
        Two modalities that would share a topic or come back under one name, or a modality
        whose topic would come back under another name (an empty part: ``a..b``, ``x.``).
    """
    from sensorimotor.data.importers import rosbag2 as imp

    stream_mods, _ = _modalities_by_kind(dataset)
    first = _first_signals(dataset, stream_mods)
    plans: dict[str, TopicPlan] = {}
    for m in stream_mods:
        p = _plan_one(m, first[m], imp)
        key = imp.modality_key(p.topic)
        if _topic_of(key) != p.topic:  # "0." is /0/, back as "0"; "-x" is /-x, back as "x"
            raise SensorimotorError(
                f"modality {m!r}: its ROS topic {p.topic!r} would come back from the bag as {key!r}; "
                "rename it (letters, digits, '_' and '-', parts joined by single dots, starting with a letter or digit)"
            )
        have = plans.get(p.topic)
        if have is None:
            plans[p.topic] = p
            continue
        # Only <key>.position and <key>.effort, which come back as themselves, share a JointState.
        exact = set(have.imported.values()) == set(have.fields.values()) and p.imported[m] == m
        paired = exact and have.msgtype == p.msgtype == imp.JOINT_STATE
        a, b = first[next(iter(have.fields.values()))], first[m]
        if paired and not set(have.fields) & set(p.fields) and a.channels == b.channels and a.rate == b.rate:
            plans[p.topic] = TopicPlan(p.topic, p.msgtype, {**have.fields, **p.fields}, {**have.imported, **p.imported})
            continue
        raise SensorimotorError(
            f"modalities {', '.join(map(repr, have.fields.values()))} and {m!r} would share the ROS topic {p.topic!r}; "
            "rename one (a position/effort pair needs the same joints and rate)"
        )
    back = [v for p in plans.values() for v in p.imported.values()]
    if len(set(back)) != len(back):
        dup = next(v for v in back if back.count(v) > 1)
        raise SensorimotorError(f"two modalities would both come back from the bag as {dup!r}; rename one")
    return list(plans.values())


class _BagWriter:
    """Writes interactions one after another into a bag, each in its own window."""

    def __init__(self, writer: Any, store: Any, plans: Sequence[TopicPlan], imp: Any) -> None:
        self.writer, self.store, self.plans, self.imp = writer, store, plans, imp
        self.types = store.types
        self.conns = {p.topic: writer.add_connection(p.topic, p.msgtype, typestore=store) for p in plans}
        self.info_conns = {
            p.topic: writer.add_connection(f"{p.topic}_info", imp.AUDIO_INFO, typestore=store)
            for p in plans
            if p.msgtype == imp.AUDIO_DATA
        }
        self.marker = writer.add_connection(MARKER_TOPIC, "std_msgs/msg/String", typestore=store)
        self.audio = {p.fields["data"] for p in plans if p.msgtype == imp.AUDIO_DATA}
        self.t = BAG_START_NS

    def _header(self, ns: int) -> Any:
        stamp = self.types["builtin_interfaces/msg/Time"](sec=ns // _NS, nanosec=ns % _NS)
        return self.types["std_msgs/msg/Header"](stamp=stamp, frame_id="")

    def _window(self, it: Interaction) -> int:
        """The window's length in ns: its longest stream's; every stream must fill it."""
        lengths = {m: s.n_timepoints * _NS / s.rate for m, s in it.signals.items()}
        span = math.ceil(max(lengths.values()))
        for m, s in it.signals.items():
            short = span - lengths[m]
            # The importer's bounds: a stamped stream's last sample within 1.5 periods of the
            # window's end; audio's length within 5 % (plus a chunk) of the window's.
            if m in self.audio:
                slack = 0.05 * span + min(s.n_timepoints, AUDIO_CHUNK_FRAMES) * _NS / s.rate
            else:  # less 2 ns: stamps and the importer's median period are whole ns
                slack = 0.5 * _NS / s.rate - 2
            if short > slack:
                raise SensorimotorError(
                    f"interaction {it.id!r}: rosbag2 cuts every stream to one window, but {m!r} lasts "
                    f"{lengths[m] / _NS:.6g} s of the window's {span / _NS:.6g} s"
                )
        return span

    def _messages(self, plan: TopicPlan, it: Interaction, w0: int) -> list[tuple[int, Any, bytes]]:
        conn = self.conns[plan.topic]
        if plan.msgtype == self.imp.AUDIO_DATA:
            return self._audio(plan, it.signals[plan.fields["data"]], w0, it.id)
        signals = {f: it.signals[m] for f, m in plan.fields.items()}
        s = next(iter(signals.values()))
        if len({x.n_timepoints for x in signals.values()}) != 1:
            raise SensorimotorError(
                f"interaction {it.id!r}: {', '.join(plan.fields.values())} share a JointState and need as many samples"
            )
        stamps = w0 + np.round(np.arange(s.n_timepoints) * (_NS / s.rate)).astype(np.int64)
        values = {f: np.asarray(x.samples, dtype=np.float64) for f, x in signals.items()}
        out: list[tuple[int, Any, bytes]] = []
        empty = np.zeros(0)
        for k, t in enumerate(stamps.tolist()):
            if plan.msgtype == self.imp.WRENCH_STAMPED:
                v = values["wrench"][k]
                vec = self.types["geometry_msgs/msg/Vector3"]
                wrench = self.types["geometry_msgs/msg/Wrench"](force=vec(*v[:3]), torque=vec(*v[3:]))
                msg = self.types[plan.msgtype](header=self._header(t), wrench=wrench)
            else:
                msg = self.types[plan.msgtype](
                    header=self._header(t),
                    name=list(s.channels),
                    position=values["position"][k] if "position" in values else empty,
                    velocity=empty,
                    effort=values["effort"][k] if "effort" in values else empty,
                )
            out.append((t, conn, self.store.serialize_cdr(msg, plan.msgtype)))
        return out

    def _audio(self, plan: TopicPlan, s: Signal, w0: int, ident: str) -> list[tuple[int, Any, bytes]]:
        dtype = "<i2" if plan.sample_format == "S16LE" else "<f4"
        samples = np.asarray(s.samples)
        pcm = samples.astype(dtype)
        if not np.array_equal(pcm, samples):
            raise SensorimotorError(
                f"interaction {ident!r}, modality {plan.fields['data']!r}: samples that {plan.sample_format} "
                "does not hold exactly (the modality's first stream set the format)"
            )
        out: list[tuple[int, Any, bytes]] = []
        # AudioInfo in every window, as a driver repeats it: a reader may start anywhere.
        info = self.types[self.imp.AUDIO_INFO](
            channels=s.n_channels,
            sample_rate=round(s.rate),
            sample_format=plan.sample_format,
            bitrate=0,
            coding_format="wave",
        )
        out.append((w0, self.info_conns[plan.topic], self.store.serialize_cdr(info, self.imp.AUDIO_INFO)))
        for start in range(0, s.n_timepoints, AUDIO_CHUNK_FRAMES):
            data = np.ascontiguousarray(pcm[start : start + AUDIO_CHUNK_FRAMES]).view(np.uint8).reshape(-1)
            t = w0 + round(start * _NS / s.rate)
            msg = self.types[self.imp.AUDIO_DATA](data=data)
            out.append((t, self.conns[plan.topic], self.store.serialize_cdr(msg, self.imp.AUDIO_DATA)))
        return out

    def add(self, it: Interaction) -> tuple[int, int]:
        """Write one interaction; return its window (start, end) in ns from the bag's start."""
        w0 = self.t
        span = self._window(it)
        messages: list[tuple[int, Any, bytes]] = []
        for plan in self.plans:
            messages.extend(self._messages(plan, it, w0))
        key = self.types["std_msgs/msg/String"](data=f"{it.object}/{it.behavior}/{it.trial}")
        # At the window's end: the bag then reaches the last window's end, as the importer needs.
        messages.append((w0 + span, self.marker, self.store.serialize_cdr(key, "std_msgs/msg/String")))
        messages.sort(key=lambda m: m[0])
        for t, conn, raw in messages:
            self.writer.write(conn, t, raw)
        self.t = w0 + span + BAG_GAP_NS
        return w0 - BAG_START_NS, w0 + span - BAG_START_NS


def _seconds(ns: int) -> str:
    """Integer ns as exact decimal seconds (the importer reads them to the nanosecond)."""
    return f"{ns // _NS}.{ns % _NS:09d}"


def _check_bag_modalities(dataset: Dataset, modalities: Sequence[str]) -> None:
    for r in dataset.records:
        missing = [m for m in modalities if m not in r.signal_modalities]
        if missing:
            raise SensorimotorError(
                f"interaction {r.id!r} lacks the stream {missing[0]!r}: every rosbag2 window holds every "
                "stream of the bag (select the interactions that have it)"
            )


def export_rosbag2(
    dataset: Dataset | str | PathLike[str],
    out: str | PathLike[str],
    *,
    overwrite: bool = False,
    progress: bool = False,
) -> ExportReport:
    """Write a dataset's streams as a ROS 2 bag with its manifest and object table.

    Parameters
    ----------
    dataset : Dataset or path
        A dataset, or the directory of a stored one.
    out : path
        The directory to write: ``bag/`` (sqlite3 storage), ``manifest.csv``
        (``start,end,object,behavior,trial``, seconds from the bag's first message, exact to
        the nanosecond), ``objects.csv``, ``modalities.csv`` (each modality, its topic, type,
        field and the name it comes back as) and ``export.json``. Interactions follow one
        another on the bag's clock, one window each, 1 s apart; every sample is stamped
        ``window start + round(k / rate)`` ns.
    overwrite, progress : bool
        As for :func:`export_features_csv`.

    Returns
    -------
    ExportReport

    Raises
    ------
    SensorimotorError
        No streams; an interaction that lacks a stream modality, or whose streams last
        different times; two modalities on one topic (see :func:`rosbag2_plan`); audio the
        modality's sample format does not hold; an object table the format cannot hold.
    MissingExtraError
        When ``rosbags`` (the ``ros`` extra) is not installed.
    """
    from sensorimotor.data.importers import rosbag2 as imp

    rosbag2 = imp._rosbags("rosbags.rosbag2")
    ds = dataset if isinstance(dataset, Dataset) else open_dataset(dataset)
    _check_out(Path(out), ds.stored_at, overwrite=overwrite)
    stream_mods, feature_mods = _modalities_by_kind(ds)
    if not stream_mods:
        raise SensorimotorError(f"dataset {ds.info.name!r} has no streams for rosbag2 (export it as features-csv)")
    _check_bag_modalities(ds, stream_mods)
    _check_unique_keys(ds.records)
    skipped: list[str] = []
    if feature_mods:
        _skip(skipped, f"rosbag2 carries streams: feature vectors of {', '.join(feature_mods)} not exported")
    plans = rosbag2_plan(ds)
    objects_text = objects_csv_text(ds)
    rows: list[list[str]] = [["start", "end", "object", "behavior", "trial"]]
    with _export_directory(out, overwrite=overwrite) as tmp:
        with rosbag2.Writer(tmp / BAG_DIR, version=9) as w:
            bag = _BagWriter(w, imp._typestore(), plans, imp)
            view = ds.select(modality=stream_mods)  # the streams only: features are not read
            for it in _interactions(view, view.records, "exporting rosbag2", progress):
                start, end = bag.add(it)
                rows.append([_seconds(start), _seconds(end), it.object, it.behavior, str(it.trial)])
        _write_text(tmp / MANIFEST_FILE, csv_text(rows))
        _write_text(tmp / OBJECTS_FILE, objects_text)
        mapping = [["modality", "topic", "type", "field", "imported_as"]]
        mapping += [[m, p.topic, p.msgtype, f, p.imported[m]] for p in plans for f, m in p.fields.items()]
        _write_text(tmp / MODALITIES_FILE, csv_text(mapping))
        o = Path(out)
        report = ExportReport(
            o,
            "rosbag2",
            len(rows) - 1,
            len(list((tmp / BAG_DIR).iterdir())) + 4,
            tuple(skipped),
            {m: n for p in plans for m, n in p.imported.items()},
            f"sensorimotor data import rosbag2 {o / BAG_DIR} DEST --manifest {o / MANIFEST_FILE} "
            f"--objects {o / OBJECTS_FILE}",
        )
        _write_marker(tmp, ds, "rosbag2", report)
    return report

