"""The config of ``scvla-build-keyframe-demos`` (draccus)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from lerobot_scvla.camera import DEFAULT_IMAGE_SIZE
from lerobot_scvla.sim.keyframe_tasks.codec import check_frame
from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES

DEFAULT_REPO_ID = "local/scvla_keyframe_demos"


@dataclass
class KeyframeTaskShardsConfig:
    """What every keyframe-task builder reads: which tasks and seeds, the images, the output and its shards.

    Attributes:
        task: ``all`` or comma-separated task names (``close_box,take_usb_out``).
        episodes_per_task: demonstrations per task (the env's ``train`` split, episode seeds
            ``first_episode`` ..).
        first_episode: the first episode seed (task seed = the split's base + this).
        split: ``train`` (default) or ``test`` (held-out scenes: to evaluate on, never to train on).
        image_size: the front image's square size (the policy's ``image_size``).
        pose_frame: ``camera`` (the env's default) or ``world``: the frame of the action and the state.
        episodes_per_shard: demonstrations per shard (the unit a killed build loses).
        repo_id: the dataset's repo id.
        root: its local folder (default: LeRobot's cache folder of ``repo_id``).
        work_dir: the shards' folder (default: ``<root>.build``; removed after the merge).
        overwrite: replace an existing dataset with other parameters.
    """

    task: str = "all"
    episodes_per_task: int = 100
    first_episode: int = 0
    split: str = "train"
    image_size: int = DEFAULT_IMAGE_SIZE
    pose_frame: str = "camera"
    episodes_per_shard: int = 25
    repo_id: str = DEFAULT_REPO_ID
    root: str | None = None
    work_dir: str | None = None
    overwrite: bool = False

    def __post_init__(self) -> None:
        self.tasks  # noqa: B018  (validates --task)
        if self.episodes_per_task < 1:
            raise ValueError(f"--episodes_per_task must be >= 1, got {self.episodes_per_task}.")
        if self.first_episode < 0:
            raise ValueError(f"--first_episode must be >= 0, got {self.first_episode}.")
        if self.episodes_per_shard < 1:
            raise ValueError(f"--episodes_per_shard must be >= 1, got {self.episodes_per_shard}.")
        if self.split not in ("train", "test"):
            raise ValueError(f"--split must be 'train' or 'test', got {self.split!r}.")
        if self.image_size < 32:
            raise ValueError(f"--image_size must be >= 32, got {self.image_size}.")
        check_frame(self.pose_frame)

    @property
    def tasks(self) -> list[str]:
        """The task names ``--task`` selects, in :data:`TASK_NAMES` order.

        Raises:
            ValueError: for an unknown task name.
        """
        if self.task == "all":
            return list(TASK_NAMES)
        names = [t.strip() for t in self.task.split(",") if t.strip()]
        unknown = [t for t in names if t not in TASK_NAMES]
        if unknown or not names:
            raise ValueError(
                f"--task: unknown {unknown or self.task!r}; use all or any of {', '.join(TASK_NAMES)}."
            )
        return [t for t in TASK_NAMES if t in names]

    def output_root(self) -> Path:
        """The dataset's folder."""
        if self.root:
            return Path(self.root).expanduser()
        from lerobot.utils.constants import HF_LEROBOT_HOME

        return HF_LEROBOT_HOME / self.repo_id

    def resolved_work_dir(self) -> Path:
        """The shards' folder."""
        root = self.output_root()
        return Path(self.work_dir).expanduser() if self.work_dir else root.with_name(root.name + ".build")

    def shards(self) -> list[tuple[str, int, int]]:
        """``(task, first episode, episode count)`` of every shard, in dataset order."""
        out = []
        for task in self.tasks:
            end = self.first_episode + self.episodes_per_task
            for start in range(self.first_episode, end, self.episodes_per_shard):
                out.append((task, start, min(self.episodes_per_shard, end - start)))
        return out

    def generation_params(self) -> dict[str, Any]:
        """What the samples depend on (a rerun with other values is another dataset)."""
        data = asdict(self)
        for key in ("root", "work_dir", "overwrite", "repo_id"):
            data.pop(key)
        data["tasks"] = self.tasks
        return data


@dataclass
class BuildKeyframeDemosConfig(KeyframeTaskShardsConfig):
    """``scvla-build-keyframe-demos``: scripted keyframe demonstrations, one frame per keyframe.

    The paper's Appendix F trains on 100 demonstrations per task; so does the default. The flags are
    :class:`KeyframeTaskShardsConfig`'s and:

    Attributes:
        keep_failed: also keep demonstrations that did not succeed (default: dropped, and counted).
    """

    keep_failed: bool = False
