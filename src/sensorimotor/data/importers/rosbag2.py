"""ROS 2 bags: joint states, wrenches and audio cut into interactions by a manifest.

A bag (a directory with ``metadata.yaml`` and its ``.db3`` or ``.mcap`` files, or a single
such file) holds streams on topics; a manifest CSV says which time windows are which
interaction. Every window becomes one :class:`~sensorimotor.data.records.Interaction`
holding each supported stream cut to it.

Supported message types (topic names are free; the modality key is the sanitised topic
name, see :func:`modality_key`):

- ``sensor_msgs/msg/JointState``: two modalities, ``<key>.position`` (rad) and
  ``<key>.effort`` (N*m), one channel per joint named from the message's ``name`` field;
- ``geometry_msgs/msg/WrenchStamped``: ``<key>`` with channels ``force.x`` .. ``torque.z``
  (N and N*m);
- ``audio_common_msgs/msg/AudioData``: ``<key>``, raw PCM decoded to float32 in [-1, 1],
  with the format from an ``audio_common_msgs/msg/AudioInfo`` companion topic (else
  :data:`DEFAULT_AUDIO_FORMAT`).

Every other topic is ignored and listed in ``info.extra["ignored_topics"]``.

Time axis: the manifest's ``start,end`` are seconds from the bag's first message (its
receive time); ``start_abs,end_abs`` are epoch seconds on the bag's clock. A window takes
the samples with ``start <= t < end``. JointState and WrenchStamped samples are timed by
their header stamp (by the bag's receive time when a topic never fills its stamps); their
rate is the median stamp period over the whole topic, and a window whose stamps stray
from it by more than :data:`MAX_PERIOD_DEVIATION` is an error. An AudioData chunk has no
header: its receive time is taken as the time of its first sample. docs/rosbag2.md has
the details and an example.
"""


from __future__ import annotations

import functools
import importlib
import sqlite3
from collections.abc import Iterable, Mapping
from dataclasses import replace
from os import PathLike
from pathlib import Path
from types import ModuleType
from typing import Any

from sensorimotor.data.dataset import Dataset

# The manifest and the streams live in their own modules; the names tests, the exporter and
# users import from here are re-exported (``X as X``).
from sensorimotor.data.importers._rosbag2_manifest import _place_windows, _read_manifest, read_names_csv
from sensorimotor.data.importers._rosbag2_manifest import _Window as _Window
from sensorimotor.data.importers._rosbag2_streams import (
    _NS,
    AUDIO_DATA,
    AUDIO_INFO,
    AUDIO_MSG_DEFINITIONS,
    DEFAULT_AUDIO_FORMAT,
    JOINT_STATE,
    WRENCH_STAMPED,
    AudioFormat,
    _add_message,
    _audio_info_for,
    _audio_stream,
    _AudioStream,
    _Collector,
    _stamped_streams,
    _Stream,
    decode_pcm,
    modality_key,
)
from sensorimotor.data.importers._rosbag2_streams import AUDIO_LENGTH_TOLERANCE as AUDIO_LENGTH_TOLERANCE
from sensorimotor.data.importers._rosbag2_streams import MAX_CLOCK_OFFSET_S as MAX_CLOCK_OFFSET_S
from sensorimotor.data.importers._rosbag2_streams import RATE_SNAP_TOLERANCE as RATE_SNAP_TOLERANCE
from sensorimotor.data.importers._rosbag2_streams import WRENCH_CHANNELS as WRENCH_CHANNELS
from sensorimotor.data.importers._rosbag2_streams import WRENCH_UNITS as WRENCH_UNITS
from sensorimotor.data.importers._text import MAX_PERIOD_DEVIATION as MAX_PERIOD_DEVIATION
from sensorimotor.data.importers._text import MISSING, file_problem
from sensorimotor.data.importers.user_csv import read_objects_csv
from sensorimotor.data.records import DatasetInfo, Interaction, ModalitySpec, ObjectInfo, Signal
from sensorimotor.errors import DataFormatError, SensorimotorError, one_line
from sensorimotor.optional import missing_extra


def _rosbags(module: str) -> ModuleType:
    """A module of the optional ``rosbags`` package; every import of it goes through here,
    so that its absence is the one-line error naming the ``ros`` extra wherever it shows."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise missing_extra("ros", exc) from None


@functools.cache
def _typestore() -> Any:
    # Cached: the store generates (de)serialisers per type on first use, which costs more
    # than reading a small bag. It is not changed after the audio types are registered.
    typesys = _rosbags("rosbags.typesys")
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in AUDIO_MSG_DEFINITIONS.items():
        types.update(typesys.get_types_from_msg(text, name))
    store.register(types)
    return store


def _open_reader(bag: Path) -> Any:
    reader_cls = _rosbags("rosbags.rosbag2").Reader
    expected = "expected a ROS 2 bag: a directory with metadata.yaml and its .db3 or .mcap files"
    if bag.is_dir():
        # A link loop or a directory in a bag's place gets a misleading message from rosbags
        # ("metadata file ... does not exist", "disk I/O error"): name the entry instead.
        for entry in [bag / "metadata.yaml", *sorted(bag.glob("*.db3")), *sorted(bag.glob("*.mcap"))]:
            problem = file_problem(entry)
            if problem is not None and problem != MISSING:
                raise DataFormatError(entry, None, problem)
    try:
        reader = reader_cls(bag)
        reader.open()
    except Exception as exc:  # rosbags raises many kinds (OSError, YAML, sqlite) on a non-bag
        # one_line: a YAML error is several lines, and the CLI prints one.
        raise DataFormatError(bag, None, f"{expected} ({one_line(exc)})") from None
    return reader


_SUPPORTED_TYPES = (JOINT_STATE, WRENCH_STAMPED, AUDIO_DATA, AUDIO_INFO)


def _collectors_for(
    bag: Path, connections: Iterable[Any]
) -> tuple[dict[str, _Collector], dict[str, str]]:
    """One collector per topic of a supported type, and the other topics with their types.

    Raises
    ------
    DataFormatError
        When one topic is recorded under two message types.
    """
    collectors: dict[str, _Collector] = {}
    ignored: dict[str, str] = {}
    for conn in connections:
        if conn.msgtype not in _SUPPORTED_TYPES:
            ignored[conn.topic] = conn.msgtype
            continue
        have = collectors.get(conn.topic)
        if have is not None and have.msgtype != conn.msgtype:
            raise DataFormatError(
                bag,
                f"topic {conn.topic!r}",
                f"expected one message type, got {have.msgtype} and {conn.msgtype}",
            )
        collectors[conn.topic] = _Collector(conn.topic, conn.msgtype)
    return collectors, ignored


def _collect_messages(
    bag: Path, reader: Any, store: Any, collectors: Mapping[str, _Collector]
) -> None:
    """Deserialise every message of the collected topics into its collector, in bag order."""
    wanted = [conn for conn in reader.connections if conn.topic in collectors]
    counts: dict[str, int] = dict.fromkeys(collectors, 0)
    # An empty connection list would mean every topic to rosbags.
    for conn, received, raw in reader.messages(connections=wanted) if wanted else ():
        c = collectors[conn.topic]
        index = counts[conn.topic]
        counts[conn.topic] += 1
        try:
            msg = store.deserialize_cdr(raw, conn.msgtype)
        except Exception as exc:  # generated deserialisers fail in many ways on bad bytes
            raise DataFormatError(
                bag,
                f"topic {conn.topic!r}, message index {index}",
                f"expected a valid {conn.msgtype} ({exc})",
            ) from None
        _add_message(c, msg, int(received), index, bag)


def _read_collectors(bag: Path) -> tuple[dict[str, _Collector], dict[str, str], int, int]:
    """Open the bag and gather its supported topics in one pass.

    Returns
    -------
    collectors : dict
        By topic, the values of every message of a supported type.
    ignored : dict
        By topic, the message type of each unsupported topic.
    start_ns, last_ns : int
        First and last message time of the bag.
    """
    reader_error = _rosbags("rosbags.rosbag2").ReaderError
    store = _typestore()
    reader = _open_reader(bag)
    try:
        if reader.message_count == 0:
            raise DataFormatError(bag, None, "expected a bag with messages, got an empty one")
        start_ns, last_ns = int(reader.start_time), int(reader.end_time) - 1
        collectors, ignored = _collectors_for(bag, reader.connections)
        _collect_messages(bag, reader, store, collectors)
    except (reader_error, sqlite3.Error, OSError) as exc:
        raise DataFormatError(bag, None, f"expected a readable ROS 2 bag ({one_line(exc)})") from None
    finally:
        reader.close()
    return collectors, ignored, start_ns, last_ns


def _build_streams(
    bag: Path, collectors: Mapping[str, _Collector]
) -> tuple[list[_Stream | _AudioStream], dict[str, Any], set[str]]:
    """The streams of every collected topic with messages.

    Returns
    -------
    streams : list
        Stamped and audio streams, in topic order.
    topics : dict
        By topic, its timing metadata.
    used_infos : set of str
        The AudioInfo topics that gave an audio stream its format.
    """
    infos = {t: c for t, c in collectors.items() if c.msgtype == AUDIO_INFO}
    streams: list[_Stream | _AudioStream] = []
    topics: dict[str, Any] = {}
    used_infos: set[str] = set()
    for topic, c in collectors.items():
        if c.msgtype == AUDIO_INFO or not c.received:
            continue
        key = modality_key(topic)
        if not key:
            raise DataFormatError(
                bag, f"topic {topic!r}", "expected a topic name with a letter or digit"
            )
        if c.msgtype == AUDIO_DATA:
            info = _audio_info_for(topic, infos)
            if info is not None and info.info is not None:
                used_infos.add(info.topic)
            audio, meta = _audio_stream(c, key, info, bag)
            streams.append(audio)
        else:
            stamped, meta = _stamped_streams(c, key, bag)
            streams.extend(stamped)
        topics[topic] = meta
    return streams, topics, used_infos


def _check_distinct_modalities(bag: Path, streams: Iterable[_Stream | _AudioStream]) -> None:
    """Refuse two topics whose names give the same modality key."""
    owners: dict[str, str] = {}
    for s in streams:
        if s.modality in owners:
            raise DataFormatError(
                bag,
                f"topic {s.topic!r}",
                f"expected distinct modality keys, {s.modality!r} is also that of "
                f"{owners[s.modality]!r}",
            )
        owners[s.modality] = s.topic


def _read_bag(bag: Path) -> tuple[list[_Stream | _AudioStream], dict[str, Any], int, int]:
    """Every supported stream of the bag, its topic metadata, first and last message time."""
    collectors, ignored, start_ns, last_ns = _read_collectors(bag)
    streams, topics, used_infos = _build_streams(bag, collectors)
    # Reported as ignored: AudioInfo topics no audio stream used, and topics without messages.
    for topic, c in collectors.items():
        if c.msgtype == AUDIO_INFO and topic not in used_infos:
            ignored[topic] = c.msgtype
        elif not c.received:
            ignored.setdefault(topic, c.msgtype)
    _check_distinct_modalities(bag, streams)
    if not streams:
        raise DataFormatError(
            bag,
            None,
            "expected a JointState, WrenchStamped or AudioData topic with messages, "
            f"got topics {sorted(ignored)}",
        )
    extra = {
        "topics": topics,
        "ignored_topics": sorted(ignored),
        "ignored_topic_types": dict(sorted(ignored.items())),
    }
    return streams, extra, start_ns, last_ns


def load_rosbag2(
    src: str | PathLike[str],
    *,
    manifest: str | PathLike[str] | None = None,
    objects: str | PathLike[str] | None = None,
    names: str | PathLike[str] | None = None,
) -> Dataset:
    """Cut a ROS 2 bag into interactions, one per manifest row.

    Parameters
    ----------
    src : path-like
        A ROS 2 bag: a directory with ``metadata.yaml`` (sqlite3 or mcap storage), or a
        single ``.db3``/``.mcap`` file.
    manifest : path-like
        Required (``None`` is an error saying so; the CLI leaves out an option not given).
        CSV with columns ``start,end,object,behavior,trial`` (seconds from the bag's first
        message), or ``start_abs,end_abs,...`` (epoch seconds on the bag's clock). Other
        columns are ignored.
    objects : path-like, optional
        ``objects.csv`` with ``name,category`` and numeric ``property[unit]`` columns.
        Without it, each manifest object is its own category.
    names : path-like, optional
        CSV with columns ``imported_as,modality`` renaming imported streams (the
        ``modalities.csv`` of a rosbag2 export gives each stream its original name back).

    Returns
    -------
    Dataset
        One interaction per row, id ``object/behavior/trial``, ``start``/``end`` in seconds
        from the bag's first message; each supported stream cut to ``start <= t < end`` as
        a signal of shape (n_timepoints, n_channels). ``info.extra`` holds per-topic timing
        (``topics``) and ``ignored_topics``; each interaction's ``metadata["timing"]`` gives,
        by modality, the first sample's offset from ``start`` and the window's period std.

    Raises
    ------
    DataFormatError
        A path that is not a bag, a malformed manifest or objects.csv, an empty,
        ill-ordered or out-of-span window, a trial outside 0..1e9, a stream with no or
        irregular samples in a window, NaN or inf in a window (named by bag, topic and
        message index), a JointState name list that changes, an unknown or duplicate object.
    MissingExtraError
        When ``rosbags`` (the ``ros`` extra) is not installed.
    """
    bag = Path(src)
    if manifest is None:
        raise SensorimotorError(
            "the rosbag2 importer needs a manifest: --manifest M.csv (docs/rosbag2.md)"
        )
    manifest_path = Path(manifest)
    if not bag.exists():
        raise DataFormatError(
            bag, None, "expected a ROS 2 bag directory, found nothing at this path"
        )
    # Text files first: their mistakes are found without reading a large bag.
    windows = _read_manifest(manifest_path)
    if objects is not None:
        object_list, properties = read_objects_csv(Path(objects))
        known = {o.name for o in object_list}
        for w in windows:
            if w.object not in known:
                raise DataFormatError(
                    manifest_path,
                    f"line {w.line}, column 'object'",
                    f"expected an object listed in {objects}, got {w.object!r}",
                )
    else:
        object_list = [ObjectInfo(name, name) for name in dict.fromkeys(w.object for w in windows)]
        properties = {}
    streams, extra, start_ns, last_ns = _read_bag(bag)
    if names is not None:
        renames = read_names_csv(Path(names), [s.modality for s in streams])
        streams = [replace(s, modality=renames.get(s.modality, s.modality)) for s in streams]
    windows = _place_windows(windows, manifest_path, start_ns, last_ns)

    interactions: list[Interaction] = []
    for w in windows:
        signals: dict[str, Signal] = {}
        timing: dict[str, dict[str, float]] = {}
        for s in streams:
            signals[s.modality], timing[s.modality] = s.cut(w, manifest_path, str(bag))
        interactions.append(
            Interaction(
                id=f"{w.object}/{w.behavior}/{w.trial}",
                object=w.object,
                behavior=w.behavior,
                trial=w.trial,
                signals=signals,
                start=(w.start_ns - start_ns) / _NS,
                end=(w.end_ns - start_ns) / _NS,
                metadata={"manifest_line": w.line, "timing": timing},
            )
        )

    modalities = {
        s.modality: ModalitySpec(
            s.modality,
            rate=s.rate,
            channels=s.channels,
            units=s.units,
            description=s.description,
        )
        for s in streams
    }
    info = DatasetInfo(
        name=(bag.stem if bag.is_file() else bag.name) or "rosbag2",
        description=(
            f"{len(interactions)} interactions cut from the ROS 2 bag {bag.name} by "
            f"{manifest_path.name}; "
            f"modalities {', '.join(modalities)}"
        ),
        provenance=f"sensorimotor rosbag2 import of {bag} with manifest {manifest_path}"
        + (f" and objects {objects}" if objects is not None else ""),
        extra={"bag_start_ns": start_ns, "bag_duration_s": (last_ns - start_ns) / _NS, **extra},
    )
    return Dataset.from_interactions(
        interactions, object_list, info=info, modalities=modalities, properties=properties
    )


__all__ = [
    "AUDIO_MSG_DEFINITIONS",
    "DEFAULT_AUDIO_FORMAT",
    "AudioFormat",
    "decode_pcm",
    "load_rosbag2",
    "modality_key",
    "read_names_csv",
]
