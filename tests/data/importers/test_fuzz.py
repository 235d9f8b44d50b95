"""Every importer over mutated copies of a tiny valid source, through the CLI.

The corpus is generated, not random: each :class:`Case` names a format, a file of its
tiny valid source and a mutation (truncation, junk bytes, non-UTF-8, NaN/inf, a huge cell,
a symlink loop, a directory for a file, and a few format-specific ones). Each case runs
three ways: DEST absent, DEST an existing valid dataset, and that again with
``--overwrite``. Every run must end with a non-zero status and exactly one stderr line,
``error: ...``, that names the mutated file, is not the CLI's generic fallback for
unanticipated exceptions, and leaves DEST as it was (absent, or byte-for-byte unchanged)
with nothing left beside it. (With DEST there and no ``--overwrite``, the line may name DEST
instead: ``import_dataset`` refuses an existing DEST before it reads the source.)

A few mutations cannot be told from valid data (junk in a column the importer ignores,
junk inside PCM samples): those cases carry ``may_import`` saying why, and must import
cleanly into a dataset that validates.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import pickle
import shutil
import struct
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.cli import main
from sensorimotor.data.examples import example_path

JUNK_LINE = b"\x01@junk!~|;\t%"
#: Longer than the csv module's default field limit (131,072 characters).
HUGE_CELL = "1" * 140_000
HUGE_TRIAL = "1e20"


# -- tiny valid sources ------------------------------------------------------------------
def _write_cy101_txt(root: Path) -> None:
    from sensorimotor.data.importers.cy101 import CY101_BEHAVIORS

    d = root / "data" / "cy101"
    (d / "sensorimotor_features").mkdir(parents=True)
    objects = ("ball_base", "cone_2")
    (d / "objects.txt").write_text("\n".join(objects) + "\n")
    rows = [f"{n}\t{1.5 + i}\t{2.5 + i}" for i, n in enumerate(objects)]
    (d / "objects_weight_height.txt").write_text("\n".join(["object\t\tweight\theight", *rows]) + "\n")
    (d / "cy101_labels.csv").write_text("object,words\n" + "".join(f'{n},"hard, small"\n' for n in objects))
    dims = {"audio": 100, "haptics": 70, "surf": 128, "vibro": 100, "flow": 10}
    files = [(b, m, n) for b in CY101_BEHAVIORS for m, n in dims.items()]
    files += [("grasp", "fingers", 6), ("look", "color", 512), ("look", "surf", 128)]
    rng = np.random.default_rng(1)
    for b, m, n in files:
        lines = [",".join([f"{o}_t{t}", *(f"{v:.4f}" for v in rng.normal(size=n))]) for o in objects for t in (1, 2)]
        (d / "sensorimotor_features" / f"{b}_{m}.txt").write_text("\n".join(lines) + "\n")


def _write_cy101_bins(root: Path) -> None:
    from sensorimotor.data.importers.cy101 import BIN_PATH_TEMPLATE, CY101_BEHAVIORS, CY101_OBJECTS

    objects = np.repeat(np.arange(1, len(CY101_OBJECTS) + 1), 5).astype(np.int32)
    categories = ((objects - 1) // 5 + 1).astype(np.int32)
    rng = np.random.default_rng(2)
    layout = (("audio_10x10_datasets", "audio", 100), ("proprioception_10x10_datasets",
              "proprioception_10bin_features", 70), ("surf_128_datasets", "surf", 128),
              ("vibro_5x20_datasets", "vibro", 100))  # fmt: skip
    for b in CY101_BEHAVIORS:
        for folder, suffix, n in layout:
            path = root / BIN_PATH_TEMPLATE.format(folder=folder, behavior=b, suffix=suffix)
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open("wb") as f:
                for obj in (rng.normal(size=(500, n)).astype(np.float32), categories, objects):
                    pickle.dump(obj, f, protocol=3)


def _grasp_text(seed: int, n: int) -> str:
    rng = np.random.default_rng(seed)
    lines = ["-10000"]
    for _ in range(n):
        lines.append(" ".join(f"{v:.3f}" for v in rng.uniform(0, 90, 9)))
        lines.append(" ".join(f"{v:.1f}" for v in rng.uniform(0, 100, 5)))
        lines += [" ".join(f"{v:.1f}" for v in rng.uniform(150, 255, 12)) for _ in range(5)]
    return "\r\n".join(lines) + "\r\n"


def _write_icub(root: Path) -> None:
    inner = root / "iCubGraspDataset"
    inner.mkdir(parents=True)
    for i, name in enumerate(("blue_bear_1.txt", "blue_bear_2.txt", "book_1.txt")):
        (inner / name).write_text(_grasp_text(i, 3), newline="")


def _write_ijcai2016(root: Path) -> None:
    from sensorimotor.data.importers.ijcai2016 import IJCAI2016_BEHAVIORS

    d = root / "data" / "ijcai2016"
    feats = d / "sensorimotor_features"
    feats.mkdir(parents=True)
    names = ("red_can", "blue_ball", "green_cup")
    (d / "object_list.csv").write_text("".join(f"{n},{i}\n" for i, n in enumerate(names, start=1)))
    (d / "labels.csv").write_text("predicate,1,2,3\nheavy,1.0,-1.0,0.0\nround,-1.0,1.0,0.0\n")
    (d / "action_costs.txt").write_text("look,0.8,0.8\ngrasp,4.3,22.0\n")
    dims = {"audio": 100, "effort": 60, "position": 60}
    files = [(b, m, n) for b in IJCAI2016_BEHAVIORS for m, n in dims.items()]
    files += [("grasp", "fingers", 20), ("grasp", "endfingers", 2), ("look", "color", 64), ("look", "shape", 308)]
    rng = np.random.default_rng(3)
    keys = [(o, t) for o in (1, 2, 3) for t in range(1, 6)]
    for b, m, n in files:
        lines = [",".join([str(o), str(t), *(f"{v:.4f}" for v in rng.normal(size=n))]) for o, t in keys]
        (feats / f"{b}_{m}.txt").write_text("\n".join(lines) + "\n")
    vgg = [",".join([f"pics/{names[o - 1]}_{t}.JPG", *(f"{v:.3f}" for v in rng.normal(size=4096))]) for o, t in keys]
    (feats / "look_vgg.txt").write_text("\n".join(vgg) + "\n")
    (feats / "look_vgg_ids.txt").write_text("".join(f"{o},{t}\n" for o, t in keys))


def _write_bag(path: Path, *, nan_at: int | None = None) -> None:
    from rosbags.rosbag2 import Writer

    from sensorimotor.data.importers.rosbag2 import _typestore

    store = _typestore()
    ts = store.types
    t0 = 1_700_000_000 * 10**9

    def header(ns: int) -> object:
        return ts["std_msgs/msg/Header"](
            stamp=ts["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id="base"
        )

    with Writer(path, version=9) as w:
        js = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        ft = w.add_connection("/wrist_ft", "geometry_msgs/msg/WrenchStamped", typestore=store)
        for i in range(100):
            t = t0 + i * 10**7
            pos = np.array([0.1 * i, 0.2, np.nan if i == nan_at else -0.3])
            msg = ts["sensor_msgs/msg/JointState"](
                header=header(t), name=["a", "b", "c"], position=pos, velocity=np.zeros(0), effort=np.ones(3)
            )
            w.write(js, t + 10**6, store.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
            vec = ts["geometry_msgs/msg/Vector3"]
            msg = ts["geometry_msgs/msg/WrenchStamped"](
                header=header(t), wrench=ts["geometry_msgs/msg/Wrench"](force=vec(i, 0, 1), torque=vec(0, i, 2))
            )
            w.write(ft, t + 2 * 10**6, store.serialize_cdr(msg, "geometry_msgs/msg/WrenchStamped"))


def _write_rosbag2(root: Path) -> None:
    pytest.importorskip("rosbags")
    root.mkdir(parents=True)
    _write_bag(root / "bag")
    _write_bag(root / "bag_nan", nan_at=40)  # message 40 (0.4 s) lies in the first window
    (root / "manifest.csv").write_text(
        "start,end,object,behavior,trial,note\n0.2,0.6,cup,lift,1,first\n0.5,0.9,ball,lift,1,second\n"
    )
    (root / "objects.csv").write_text("name,category,weight[g]\ncup,container,120\nball,toy,45\n")


def _copy_example(name: str) -> Callable[[Path], None]:
    def write(root: Path) -> None:
        shutil.copytree(example_path(name), root)  # type: ignore[arg-type]

    return write


def _copy_lerobot(root: Path) -> None:
    shutil.copytree(Path(__file__).parent / "lerobot_fixtures" / "v3.0", root)


BUILDERS: dict[str, Callable[[Path], None]] = {
    "features-csv": _copy_example("features-csv"),
    "csv-wav": _copy_example("csv-wav"),
    "cy101-txt": _write_cy101_txt,
    "cy101-bins": _write_cy101_bins,
    "icub-grasp": _write_icub,
    "ijcai2016": _write_ijcai2016,
    "rosbag2": _write_rosbag2,
    "lerobot": _copy_lerobot,
}


def source_argv(fmt: str, src: Path) -> list[str]:
    """SRC and the format's options for a source folder built by :data:`BUILDERS`."""
    if fmt == "rosbag2":
        return [str(src / "bag"), "--manifest", str(src / "manifest.csv"), "--objects", str(src / "objects.csv")]
    if fmt == "lerobot":
        return [str(src), "--task-pattern", r"(?P<behavior>\w+) the (?P<object>.+)"]
    return [str(src)]


# -- mutations -----------------------------------------------------------------------------
def _rewrite(path: Path, data: bytes) -> None:
    # Unlink first: the file may be a link into the shared base source.
    path.unlink()
    path.write_bytes(data)


def _middle(data: bytes) -> tuple[list[bytes], int]:
    lines = data.splitlines(keepends=True)
    return lines, len(lines) // 2


def truncate(path: Path) -> None:
    """Cut two bytes into the middle line: a torn last row, as a crash leaves it."""
    lines, mid = _middle(path.read_bytes())
    _rewrite(path, b"".join(lines[:mid]) + lines[mid][:2])


def truncate_bytes(path: Path) -> None:
    data = path.read_bytes()
    _rewrite(path, data[: len(data) // 2])


def empty(path: Path) -> None:
    _rewrite(path, b"")


def header_only(path: Path) -> None:
    _rewrite(path, path.read_bytes().splitlines(keepends=True)[0])


def junk(path: Path) -> None:
    lines, mid = _middle(path.read_bytes())
    _rewrite(path, b"".join([*lines[:mid], JUNK_LINE + b"\n", *lines[mid:]]))


def junk_header(path: Path) -> None:
    """Seeded random bytes over the first 64 bytes of a binary file (its magic and header)."""
    data = path.read_bytes()
    noise = np.random.default_rng(7).integers(0, 256, 64, dtype=np.uint8).tobytes()
    _rewrite(path, noise + data[64:])


def junk_samples(path: Path) -> None:
    data = path.read_bytes()
    noise = np.random.default_rng(8).integers(0, 256, 64, dtype=np.uint8).tobytes()
    _rewrite(path, data[:100] + noise + data[164:])


def non_utf8(path: Path) -> None:
    lines, mid = _middle(path.read_bytes())
    lines[mid] = lines[mid][:1] + b"\xff\xfe" + lines[mid][1:]
    _rewrite(path, b"".join(lines))


def set_cell(line: int, column: int, value: str, sep: str | None = ",") -> Callable[[Path], None]:
    """A mutation that puts ``value`` in one cell (0-based line and column; ``sep=None``: whitespace)."""

    def mutate(path: Path) -> None:
        lines = path.read_text(encoding="utf-8").splitlines()
        cells = lines[line].split(sep)
        cells[column] = value
        lines[line] = (sep or " ").join(cells)
        _rewrite(path, ("\n".join(lines) + "\n").encode())

    mutate.__name__ = f"cell-{line}-{column}={value[:8]}"
    return mutate


def symlink_loop(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)  # also where an optional file is absent
    path.symlink_to(path.name)


def directory(path: Path) -> None:
    path.unlink(missing_ok=True)
    path.mkdir()


def wav_rate_zero(path: Path) -> None:
    data = bytearray(path.read_bytes())
    i = data.index(b"fmt ") + 8
    struct.pack_into("<I", data, i + 4, 0)  # fmt chunk: format, channels, then the rate
    _rewrite(path, bytes(data))


def absolute_outside(path: Path) -> None:
    """csv-wav: the manifest's first file, copied outside the source, named by absolute path."""
    outside = path.parent.parent / "outside.csv"
    lines = path.read_text().splitlines()
    cells = lines[1].split(",")
    shutil.copyfile(path.parent / cells[5], outside)
    cells[5] = str(outside)
    lines[1] = ",".join(cells)
    _rewrite(path, ("\n".join(lines) + "\n").encode())


def relative_outside(path: Path) -> None:
    """features-csv: a contexts.csv that names ``../press_audio.csv`` (a valid file, outside)."""
    shutil.copyfile(path.parent / "press_audio.csv", path.parent.parent / "press_audio.csv")
    (path.parent / "press_audio.csv").unlink()
    path.write_text("file,behavior,modality\n../press_audio.csv,press,audio\n")


def clear_audio_column(path: Path) -> None:
    """csv-wav: no row names a file of the audio modality its header declares."""
    lines = path.read_text().splitlines()
    _rewrite(path, ("\n".join([lines[0], *(ln.rsplit(",", 1)[0] + "," for ln in lines[1:])]) + "\n").encode())


def huge_trial_file_name(path: Path) -> None:
    path.rename(path.with_name("blue_bear_99999999999999999999.txt"))


def nan_bag(path: Path) -> None:
    shutil.rmtree(path)
    shutil.copytree(path.with_name("bag_nan"), path)


def nan_pickle(path: Path) -> None:
    from sensorimotor.data.safe_pickle import load_pickles

    data, categories, objects = load_pickles(path, count=3)
    data = np.array(data)
    data[3, 4] = np.nan
    buf = io.BytesIO()
    for obj in (data, categories, objects):
        pickle.dump(obj, buf, protocol=3)
    _rewrite(path, buf.getvalue())


# -- the corpus ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """One mutated source: ``target`` (relative to the source root) changed by ``mutate``."""

    fmt: str
    target: str
    mutate: Callable[[Path], None]
    #: Why this mutation may import cleanly ("" where it must be refused).
    may_import: str = ""
    #: The name the error must contain (default: the target's file name).
    names: str = ""

    @property
    def id(self) -> str:
        return f"{self.fmt}:{self.target}:{self.mutate.__name__}"

    @property
    def named(self) -> str:
        return self.names or Path(self.target).name


def _cases(fmt: str, target: str, *mutations: Callable[[Path], None], **kw: str) -> list[Case]:
    return [Case(fmt, target, m, **kw) for m in mutations]


TEXT = (truncate, empty, junk, non_utf8, symlink_loop, directory)
FEATURES_TXT = "data/cy101/sensorimotor_features/crush_audio.txt"
IJCAI = "data/ijcai2016"
FIRST_BIN = "Datasets/audio_10x10_datasets/crush_audio.bin"
DB3 = "bag/bag.db3"

CASES: list[Case] = [
    # features-csv: the bundled example.
    *_cases("features-csv", "objects.csv", *TEXT, header_only, set_cell(1, 2, "nan"), set_cell(1, 3, HUGE_CELL)),
    *_cases("features-csv", "press_audio.csv", *TEXT, header_only, set_cell(1, 2, "nan"), set_cell(2, 9, "inf"),
            set_cell(1, 3, HUGE_CELL), set_cell(1, 1, HUGE_TRIAL)),
    *_cases("features-csv", "contexts.csv", relative_outside, symlink_loop, directory),  # an optional file
    # csv-wav: the bundled example.
    *_cases("csv-wav", "manifest.csv", *TEXT, header_only, set_cell(1, 3, "nan"), set_cell(1, 5, HUGE_CELL),
            set_cell(1, 2, HUGE_TRIAL), absolute_outside, clear_audio_column),
    *_cases("csv-wav", "objects.csv", *TEXT, set_cell(1, 2, "inf"), set_cell(2, 4, HUGE_CELL)),  # optional too
    *_cases("csv-wav", "torque/red_cup_press_1.csv", *TEXT, header_only, set_cell(5, 1, "nan"),
            set_cell(6, 2, "-inf"), set_cell(7, 3, HUGE_CELL)),
    *_cases("csv-wav", "audio/red_cup_press_1.wav", truncate_bytes, empty, junk_header, wav_rate_zero,
            symlink_loop, directory),
    *_cases("csv-wav", "audio/red_cup_press_1.wav", junk_samples,
            may_import="any bytes in the data chunk are valid 16-bit PCM samples"),
    # cy101-txt
    *_cases("cy101-txt", "data/cy101/objects.txt", *TEXT),
    *_cases("cy101-txt", "data/cy101/objects_weight_height.txt", *TEXT, header_only,
            set_cell(1, 1, "nan", "\t"), set_cell(2, 2, HUGE_CELL, "\t")),
    *_cases("cy101-txt", "data/cy101/cy101_labels.csv", *TEXT, header_only, set_cell(1, 1, HUGE_CELL)),
    *_cases("cy101-txt", FEATURES_TXT, *TEXT, set_cell(1, 5, "nan"), set_cell(2, 9, "inf"),
            set_cell(0, 3, HUGE_CELL)),
    # cy101-bins: the first file read, so that a case fails fast.
    *_cases("cy101-bins", FIRST_BIN, truncate_bytes, empty, junk_header, nan_pickle, symlink_loop, directory),
    # icub-grasp
    *_cases("icub-grasp", "iCubGraspDataset/blue_bear_1.txt", *TEXT, set_cell(2, 3, "nan", None),
            set_cell(4, 1, "inf", None), set_cell(3, 0, HUGE_CELL, None)),
    *_cases("icub-grasp", "iCubGraspDataset/blue_bear_2.txt", huge_trial_file_name,
            names="blue_bear_99999999999999999999.txt"),
    *_cases("icub-grasp", "iCubGraspDataset", symlink_loop),
    # ijcai2016
    *_cases("ijcai2016", f"{IJCAI}/object_list.csv", *TEXT, set_cell(1, 1, HUGE_TRIAL), set_cell(0, 0, HUGE_CELL)),
    *_cases("ijcai2016", f"{IJCAI}/labels.csv", *TEXT, header_only, set_cell(1, 2, "nan"),
            set_cell(2, 1, HUGE_CELL)),
    *_cases("ijcai2016", f"{IJCAI}/action_costs.txt", *TEXT, set_cell(1, 1, "inf"), set_cell(0, 2, HUGE_CELL)),
    *_cases("ijcai2016", f"{IJCAI}/sensorimotor_features/drop_audio.txt", *TEXT, set_cell(3, 4, "nan"),
            set_cell(4, 5, "inf"), set_cell(5, 6, HUGE_CELL), set_cell(6, 1, HUGE_TRIAL)),
    *_cases("ijcai2016", f"{IJCAI}/sensorimotor_features/look_vgg_ids.txt", truncate, empty, symlink_loop, directory),
    *_cases("ijcai2016", f"{IJCAI}/sensorimotor_features/look_vgg.txt", truncate, set_cell(2, 7, "nan"),
            symlink_loop, directory),
    # rosbag2: the manifest and objects.csv given as options, the bag's own files.
    *_cases("rosbag2", "manifest.csv", *TEXT, header_only, set_cell(1, 0, "nan"), set_cell(2, 1, "inf"),
            set_cell(1, 3, HUGE_CELL), set_cell(1, 4, HUGE_TRIAL)),
    *_cases("rosbag2", "manifest.csv", set_cell(1, 5, JUNK_LINE.decode()),
            may_import="the manifest's extra columns are documented as ignored"),
    *_cases("rosbag2", "objects.csv", *TEXT, header_only, set_cell(1, 2, "nan"), set_cell(2, 1, HUGE_CELL)),
    *_cases("rosbag2", "bag/metadata.yaml", *TEXT),
    *_cases("rosbag2", DB3, truncate_bytes, empty, junk_header, symlink_loop, directory),
    *_cases("rosbag2", "bag", nan_bag, names="/joint_states"),
    # lerobot (a v3.0 dataset written by lerobot 0.4.4): its metadata and its frames.
    *_cases("lerobot", "meta/info.json", *TEXT),
    *_cases("lerobot", "meta/episodes/chunk-000/file-000.parquet", truncate_bytes, empty, junk_header, symlink_loop),
    *_cases("lerobot", "data/chunk-000/file-000.parquet", truncate_bytes, empty, junk_header, symlink_loop, directory),
]  # fmt: skip


# -- running a case ------------------------------------------------------------------------
def tree_hash(path: Path) -> str:
    """A hash of a directory tree: every entry's relative path, kind and bytes."""
    h = hashlib.sha256()
    for p in sorted(path.rglob("*")):
        rel = p.relative_to(path).as_posix()
        if p.is_symlink():
            h.update(f"L {rel} {os.readlink(p)}\n".encode())
        elif p.is_dir():
            h.update(f"D {rel}\n".encode())
        else:
            h.update(f"F {rel} ".encode() + hashlib.sha256(p.read_bytes()).digest())
    return h.hexdigest()


@dataclass(frozen=True)
class Run:
    """What one CLI run did."""

    way: str  # "new", "existing" or "overwrite"
    rc: int
    stderr: tuple[str, ...]
    escaped: str  # the exception that escaped main(), "" if none
    dest: str  # "absent", "unchanged", "written" or "changed"
    debris: tuple[str, ...]  # entries that appeared beside DEST


def run_cli(argv: list[str]) -> tuple[int, list[str], str]:
    """main(argv) in-process: (status, stderr lines, warnings included, escaped exception)."""
    err = io.StringIO()
    escaped = ""
    with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stderr(err):
        warnings.simplefilter("always")
        with contextlib.redirect_stdout(io.StringIO()):
            try:
                rc = main(argv)
            except SystemExit as exc:  # argparse
                rc = exc.code if isinstance(exc.code, int) else 2
            except BaseException as exc:
                rc, escaped = -1, f"{type(exc).__name__}: {exc}"
    # A warning would be a line of its own on a real stderr.
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
    lines += [f"{w.category.__name__}: {w.message}" for w in caught]
    return rc, lines, escaped


def make_dest(path: Path) -> None:
    """A real dataset of ours at ``path``, which ``--overwrite`` may replace."""
    from sensorimotor.data.store import save_dataset
    from sensorimotor.data.synthetic import make_synthetic_dataset

    save_dataset(make_synthetic_dataset(seed=16), path)


def run_three_ways(case: Case, src: Path, work: Path, dest_base: Path) -> list[Run]:
    args = source_argv(case.fmt, src)
    runs: list[Run] = []
    for way in ("new", "existing", "overwrite"):
        area = work / f"out-{way}"
        area.mkdir()
        dest = area / "dest"
        if way != "new":
            shutil.copytree(dest_base, dest)
        before = tree_hash(dest) if dest.exists() else None
        argv = ["data", "import", case.fmt, args[0], str(dest), *args[1:], "--quiet"]
        if way == "overwrite":
            argv.append("--overwrite")
        rc, lines, escaped = run_cli(argv)
        if not dest.exists():
            state = "absent"
        elif before is None:
            state = "written"
        else:
            state = "unchanged" if tree_hash(dest) == before else "changed"
        debris = tuple(sorted(p.name for p in area.iterdir() if p.name != "dest"))
        runs.append(Run(way, rc, tuple(lines), escaped, state, debris))
    return runs


def classify(case: Case, run: Run) -> str:
    """One run's outcome in the campaign's columns."""
    fallback = run.escaped or any("rerun with --debug" in ln or "Traceback" in ln for ln in run.stderr)
    if fallback:
        return "traceback"
    if run.rc == 0:
        return "imported" if case.may_import else "silent"
    if run.dest == "changed":
        return "damaged"
    if run.dest == "written" or run.debris:
        return "partial"
    one_line = len(run.stderr) == 1 and run.stderr[0].startswith("error: ")
    if not one_line:
        return "not one line"
    # With DEST already there (no --overwrite), refusing DEST itself is also right.
    names = [case.named] + (["dest"] if run.way == "existing" else [])
    if not any(n in run.stderr[0] for n in names):
        return "wrong file"
    return "clean"


@pytest.fixture(scope="module")
def bases(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Callable[[str], Path]]:
    """The tiny valid source of a format, built on first use."""
    built: dict[str, Path] = {}

    def get(fmt: str) -> Path:
        if fmt not in built:
            root = tmp_path_factory.mktemp(fmt) / "src"
            BUILDERS[fmt](root)
            built[fmt] = root
        return built[fmt]

    yield get


@pytest.fixture(scope="module")
def dest_base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("dest") / "dest"
    make_dest(path)
    return path


def prepare(case: Case, base: Path, work: Path) -> Path:
    """A private copy of the base source (files linked; mutations replace, never edit), mutated."""
    src = work / "src"
    shutil.copytree(base, src, symlinks=True, copy_function=os.symlink)
    case.mutate(src / case.target)
    return src


@pytest.mark.parametrize("fmt", sorted(BUILDERS))
def test_the_unmutated_sources_import(fmt: str, bases: Callable[[str], Path], tmp_path: Path) -> None:
    rc, lines, escaped = run_cli(["data", "import", fmt, *source_argv(fmt, bases(fmt)), str(tmp_path / "d"), "--quiet"])
    assert (rc, lines, escaped) == (0, [], "")


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_mutated_source(case: Case, bases: Callable[[str], Path], dest_base: Path, tmp_path: Path) -> None:
    src = prepare(case, bases(case.fmt), tmp_path)
    if case.may_import:
        from sensorimotor.data.integrity import validate_dataset

        dest = tmp_path / "dest"
        rc, lines, escaped = run_cli(["data", "import", case.fmt, *source_argv(case.fmt, src), str(dest), "--quiet"])
        assert (rc, lines, escaped) == (0, [], ""), case.may_import
        assert validate_dataset(dest).ok
        return
    for run in run_three_ways(case, src, tmp_path, dest_base):
        assert classify(case, run) == "clean", run
        assert run.dest == ("absent" if run.way == "new" else "unchanged"), run
