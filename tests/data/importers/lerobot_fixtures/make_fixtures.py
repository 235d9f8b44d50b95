"""Write the tiny LeRobot datasets of ``tests/data/importers/test_lerobot.py`` with lerobot itself.

Run it with a Python that has the ``lerobot`` package (which is not in this project's test
lock: it pins an older torch), once per format version::

    <venv with lerobot 0.3.3>/bin/python make_fixtures.py v2.1   # writes ./v2.1
    <venv with lerobot 0.4.4>/bin/python make_fixtures.py v3.0   # writes ./v3.0

Each dataset holds :data:`EPISODES` at :data:`FPS`: joint positions (names as a list),
efforts (names as LeRobot's dict-of-lists form), a wrist wrench without names, a gripper
current of shape (1,), an integer button, the action, an 8 x 8 RGB image (an ``image``
feature, embedded in the Parquet files) and a 64 x 64 camera of flat grey frames (a ``video``
feature, encoded by lerobot to AV1 MP4 files; flat, so that the files stay small). Values are
seeded, so a rerun writes the same numbers.

The importer's tests also call :func:`write_dataset` directly, when ``lerobot`` is importable.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np

#: Frames per second of the datasets.
FPS = 10
#: (task, number of frames) per episode, in episode order.
EPISODES: tuple[tuple[str, int], ...] = (
    ("squeeze the red sponge", 12),
    ("shake the blue cup", 10),
    ("squeeze the red sponge", 11),
    ("shake the red sponge", 9),
)
JOINTS = ("shoulder", "elbow", "gripper")

FEATURES: dict[str, dict] = {
    "observation.state": {"dtype": "float32", "shape": (3,), "names": list(JOINTS)},
    "observation.effort": {"dtype": "float32", "shape": (3,), "names": {"motors": list(JOINTS)}},
    "observation.wrench": {"dtype": "float32", "shape": (6,), "names": None},
    "observation.current": {"dtype": "float32", "shape": (1,), "names": ["gripper"]},
    "observation.button": {"dtype": "int64", "shape": (1,), "names": None},
    "observation.images.wrist": {
        "dtype": "image",
        "shape": (8, 8, 3),
        "names": ["height", "width", "channels"],
    },
    "observation.images.front": {
        "dtype": "video",
        "shape": (64, 64, 3),
        "names": ["height", "width", "channels"],
    },
    "action": {"dtype": "float32", "shape": (3,), "names": list(JOINTS)},
}


def episode_frames(episode: int, n_frames: int) -> list[dict[str, np.ndarray]]:
    """The seeded frames of one episode (without ``task``)."""
    rng = np.random.default_rng(1000 + episode)
    frames = []
    for k in range(n_frames):
        frames.append(
            {
                "observation.state": rng.normal(size=3).astype(np.float32),
                "observation.effort": rng.normal(size=3).astype(np.float32),
                "observation.wrench": rng.normal(size=6).astype(np.float32),
                "observation.current": rng.normal(size=1).astype(np.float32),
                "observation.button": rng.integers(0, 2, size=1).astype(np.int64),
                "observation.images.wrist": rng.integers(0, 256, size=(8, 8, 3)).astype(np.uint8),
                "observation.images.front": np.full((64, 64, 3), (20 * k) % 256, dtype=np.uint8),
                "action": rng.normal(size=3).astype(np.float32),
            }
        )
    return frames


def write_dataset(root: Path, episodes: tuple[tuple[str, int], ...] = EPISODES) -> Path:
    """Write a dataset at ``root`` (which must not exist) with the installed lerobot."""
    from lerobot.datasets.lerobot_dataset import CODEBASE_VERSION, LeRobotDataset

    dataset = LeRobotDataset.create(
        repo_id="sensorimotor/lerobot-fixture",
        fps=FPS,
        features=FEATURES,
        root=root,
        robot_type="so100",
        use_videos=True,
    )
    for index, (task, n_frames) in enumerate(episodes):
        for frame in episode_frames(index, n_frames):
            if CODEBASE_VERSION == "v2.1":  # lerobot 0.3: the task is an argument
                dataset.add_frame(frame, task=task)
            else:  # lerobot 0.4: the task is a key of the frame
                dataset.add_frame({**frame, "task": task})
        dataset.save_episode()
    if hasattr(dataset, "finalize"):  # v3.0 buffers episode metadata until finalize
        dataset.finalize()
    return root


def main(argv: list[str]) -> int:
    from lerobot.datasets.lerobot_dataset import CODEBASE_VERSION

    if len(argv) != 1 or argv[0] != CODEBASE_VERSION:
        print(f"usage: make_fixtures.py {CODEBASE_VERSION} (the version this lerobot writes)")
        return 2
    root = Path(__file__).resolve().parent / CODEBASE_VERSION
    if root.exists():
        shutil.rmtree(root)
    write_dataset(root)
    # The image files lerobot writes while recording are embedded in the Parquet files
    # by then; whatever it leaves besides is not part of the format.
    shutil.rmtree(root / "images", ignore_errors=True)
    print(f"wrote {root}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
