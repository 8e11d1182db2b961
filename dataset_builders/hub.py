"""The dataset card and the upload to the Hugging Face Hub, with errors that say how to retry.

:func:`write_dataset_card` writes ``README.md`` into a dataset folder with LeRobot's card template
(``create_lerobot_dataset_card``): the fields, the split, the categories, the generation parameters, the
feedback source and the citation. :func:`push_dataset` mirrors ``LeRobotDataset.push_to_hub`` (create the
repo, upload the folder without ``images/``, tag the codebase version) with an injectable ``HfApi``; any
failure becomes a :class:`HubPushError` that leaves the local dataset as it was and names the retry command.
"""

from __future__ import annotations

import contextlib
import json
import logging
import shlex
from pathlib import Path
from typing import Any

logger = logging.getLogger(__name__)

LICENSE = "apache-2.0"
PAPER = (
    "A Self-Correcting Vision-Language-Action Model for Fast and Slow System Manipulation "
    "(Li, Liu, Wang et al.)"
)
CITATION = """@misc{li_scvla,
  title  = {A Self-Correcting Vision-Language-Action Model for Fast and Slow System Manipulation},
  author = {Li, Chenxuan and Liu, Jiaming and Wang, Guanqun and Li, Xiaoqi and Chen, Sixiang and Heng, Liang
            and Xiong, Chuyan and Ge, Jiaxin and Zhang, Renrui and Zhou, Kaichen and Zhang, Shanghang},
  note   = {Peking University}
}"""
DEFAULT_TAGS = ("scvla", "sapien", "articulated-objects", "manipulation", "self-correction")

FIELD_DOCS = {
    "observation.images.front": "RGB before the attempt",
    "observation.images.end_state": "RGB after the attempt",
    "observation.images.depth": "depth along the camera z axis, metres (load with depth_output_unit='m')",
    "observation.camera.intrinsics": "3×3 pinhole matrix",
    "observation.camera.extrinsics": "3×4 world→camera [R|t], OpenCV",
    "observation.attempt.pose": "the executed pose [px,py,pz, ux,uy,uz, fx,fy,fz], camera frame",
    "observation.attempt.success": "1 if the pull opened the part by more than 0.1",
    "observation.attempt.cause": "0 none, 1 position, 2 rotation, 3 both, 4 other",
    "observation.expert.candidates": "expert candidate poses, padded (see mask)",
    "observation.expert.scores": "their scores, best first",
    "observation.expert.mask": "1 for real candidate rows",
    "observation.expert.source": "0 none, 1 privileged labels + noise, 2 learned experts",
    "action": "a verified successful pose (for a failure: the verified correction for candidate k)",
    "failure_id": "global id shared by the frames of one failure (-1 for successes)",
    "candidate_index": "k: which candidate this correction frame is for (-1 for successes)",
    "scene.index": "scene index (the env's reset seed)",
    "scene.category": "index into lerobot_scvla.categories.ALL_CATEGORIES",
    "scene.split": "index into (train, test, test_b)",
    "attempt.displacement": "joint displacement of the attempt in the opening direction",
}


class HubPushError(RuntimeError):
    """The upload failed; the local dataset is intact.

    Attributes:
        root: the local dataset.
        retry: the command that retries the upload.
    """

    def __init__(self, message: str, root: Path, retry: str) -> None:
        super().__init__(message)
        self.root = root
        self.retry = retry


def _description(info: dict[str, Any], features: dict[str, Any]) -> str:
    params = info.get("params", {})
    stats = info.get("stats", {})
    rows = [
        f"| `{k}` | {ft['dtype']} | {tuple(ft['shape'])} | {FIELD_DOCS.get(k, '')} |"
        for k, ft in features.items()
        if k in FIELD_DOCS
    ]
    causes = ", ".join(
        f"{c}: {stats.get(f'cause_{c}', 0)}" for c in ("none", "position", "rotation", "both", "other")
    )
    rate = info.get("executed_candidate_success_rate")
    rate_text = f"{rate:.2f}" if isinstance(rate, float) else "n/a"
    if info.get("candidate_source") == "learned":
        feedback = (
            f"- **Feedback source:** `learned` — expert candidates from the `{info.get('experts')}` experts "
            f"(relabelled with `scvla-relabel-dataset`; counters: {info.get('relabel_stats')})."
        )
    else:
        feedback = (
            f"- **Feedback source:** `{info.get('candidate_source')}` — expert candidates from the "
            "simulator's privileged labels plus calibrated noise (position: region contacts + Gaussian "
            "noise; rotation: −normal + angular noise), until the learned experts relabel them "
            f"(`scvla-relabel-dataset`). Executed candidates that succeeded: {rate_text}."
        )
    return "\n".join(
        [
            "Success, failure and correction samples of articulated-object manipulation (pull a part open "
            "with a suction gripper) in SAPIEN 3, for SC-VLA as a LeRobot plugin "
            "(`lerobot_scvla`). One frame per episode (image features, no videos); facts are numeric and "
            "prompts are rendered by the policy's processor.",
            "",
            f"- **Split:** `{params.get('split')}` (scene seed {params.get('seed')}, assets "
            f"`{params.get('assets')}`)",
            f"- **Categories:** {', '.join(params.get('categories', []))}",
            f"- **Samples:** {params.get('num_success')} successes, {params.get('num_failure')} failures × "
            f"{params.get('corrections_per_failure')} correction frames; causes (samples) — {causes}",
            feedback,
            "- **Actions:** every `action` was verified by executing it in the simulator.",
            "",
            "| key | dtype | shape | meaning |",
            "|---|---|---|---|",
            *rows,
            "",
            "Generation parameters (`meta/scvla_build.json`):",
            "",
            "```json",
            json.dumps(params, indent=2),
            "```",
        ]
    )


def make_dataset_card(root: Path | str, repo_id: str, info: dict[str, Any] | None = None, tags=None) -> Any:
    """The ``DatasetCard`` of the dataset at ``root`` (LeRobot's template, SC-VLA's description)."""
    from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
    from lerobot.datasets.utils import create_lerobot_dataset_card

    root = Path(root)
    if info is None:
        from lerobot_scvla.build_info import read_build_info

        info = read_build_info(root) or {}
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    all_tags = list(dict.fromkeys([*DEFAULT_TAGS, *(tags or [])]))
    return create_lerobot_dataset_card(
        tags=all_tags,
        dataset_info=meta.info,
        license=LICENSE,
        repo_id=repo_id,
        dataset_description=_description(info, meta.features),
        paper=PAPER,
        citation_bibtex=CITATION,
    )


def write_dataset_card(root: Path | str, repo_id: str, info: dict[str, Any] | None = None, tags=None) -> Path:
    """Writes ``README.md`` (the dataset card) into ``root``."""
    card = make_dataset_card(root, repo_id, info, tags)
    path = Path(root) / "README.md"
    path.write_text(str(card))
    return path


def retry_command(root: Path | str, repo_id: str, private: bool, tags: list[str] | None) -> str:
    """The command that retries an upload."""
    parts = ["scvla-push-dataset", f"--repo_id={repo_id}", f"--root={root}"]
    if private:
        parts.append("--private=true")
    if tags:
        parts.append(f"--tags=[{','.join(tags)}]")
    return " ".join(shlex.quote(p) for p in parts)


def push_dataset(
    root: Path | str,
    repo_id: str,
    private: bool = False,
    tags: list[str] | None = None,
    branch: str | None = None,
    api: Any = None,
) -> str:
    """Uploads the finished dataset at ``root`` to the Hub as ``repo_id`` (with its card) and returns its URL.

    Args:
        root: the local dataset (left as it is whatever happens).
        repo_id: the Hub dataset repository.
        private: create the repository as private.
        tags: extra card tags.
        branch: upload to this branch (created from main).
        api: a ``huggingface_hub.HfApi`` (default: a new one, honouring ``HF_ENDPOINT`` and ``HF_TOKEN``).

    Raises:
        HubPushError: the upload failed; the message says why and how to retry.
        FileNotFoundError: ``root`` is not a dataset.
    """
    from lerobot.datasets.dataset_metadata import CODEBASE_VERSION

    root = Path(root)
    if not (root / "meta" / "info.json").is_file():
        raise FileNotFoundError(f"{root} is not a LeRobot dataset (no meta/info.json).")
    retry = retry_command(root, repo_id, private, tags)
    try:
        if api is None:
            from huggingface_hub import HfApi

            api = HfApi()
        card = make_dataset_card(root, repo_id, tags=tags)
        api.create_repo(repo_id=repo_id, private=private, repo_type="dataset", exist_ok=True)
        if branch:
            api.create_branch(repo_id=repo_id, branch=branch, repo_type="dataset", exist_ok=True)
        api.upload_folder(
            repo_id=repo_id,
            folder_path=str(root),
            repo_type="dataset",
            revision=branch,
            ignore_patterns=["images/", "images/**"],
            commit_message=f"Upload {repo_id} (scvla-build-dataset)",
        )
        api.upload_file(
            path_or_fileobj=str(card).encode(),
            path_in_repo="README.md",
            repo_id=repo_id,
            repo_type="dataset",
            revision=branch,
        )
        with contextlib.suppress(Exception):
            api.delete_tag(repo_id, tag=CODEBASE_VERSION, repo_type="dataset")
        api.create_tag(repo_id, tag=CODEBASE_VERSION, revision=branch, repo_type="dataset")
    except Exception as exc:  # noqa: BLE001 - every failure gets the same retry advice
        raise HubPushError(
            f"Uploading {root} to the Hub as {repo_id} failed: {type(exc).__name__}: {exc}\n"
            f"The local dataset is complete and unchanged at {root}. Check the network and your token "
            f"(`hf auth login` or HF_TOKEN), then retry the upload alone with:\n  {retry}",
            root,
            retry,
        ) from exc
    endpoint = getattr(api, "endpoint", "https://huggingface.co")
    url = f"{endpoint}/datasets/{repo_id}"
    logger.info("Uploaded %s to %s", root, url)
    return url
