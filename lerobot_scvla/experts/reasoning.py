"""The reasoning expert (GPT-4V's role): a VLM picks, among numbered candidate points, the ones that work.

The position expert's candidates are drawn and numbered on the image (:mod:`lerobot_scvla.experts.drawing`)
and the paper's question is asked, the verb taken from the task::

    Which of the contact points shown in the image can open the object? Please select 2 points.

followed by one line asking for the numbers only. The question goes to any OpenAI-compatible
chat-completions endpoint (:mod:`lerobot_scvla.experts.chat`); the answer's numbers that name a drawn point
are the selection, in the order given (:func:`parse_selection`). If fewer than ``n`` are valid, the rest
come from the offline rule.

**Offline rule** — used with no endpoint, when the request fails (timeout, connection, HTTP error) or when
the answer names no drawn point: rank the candidates by ``score x (1 - flat_weight + flat_weight x
flatness)``, where ``score`` is the position expert's heat-map value and ``flatness`` the rotation expert's
plane-fit quality in the box around the point (planarity x support, in [0, 1]). The default
``flat_weight = 0`` keeps the position expert's own order: on the procedural test scenes every flatness
weighting measured lowered the top-1 hit rate (``docs/experts.md``), so the rule trusts the heat map unless
asked otherwise. The caller is always told who answered (:attr:`Selection.answered_by`:
``endpoint:<model>`` or ``offline_rule: <reason>``).
"""

from __future__ import annotations

import logging
import re
import time
from dataclasses import dataclass, field

from lerobot_scvla.experts.chat import ChatClient, ChatEndpointConfig, EndpointError
from lerobot_scvla.experts.drawing import draw_numbered_points, png_bytes
from lerobot_scvla.experts.position import ContactPoints
from lerobot_scvla.experts.rotation import RotationExpert
from lerobot_scvla.experts.views import RGBDView

logger = logging.getLogger(__name__)

REASONING_QUESTION = (
    "Which of the contact points shown in the image can {verb} the object? Please select {n} {points}."
)
"""The paper's question (Section 3.2.2); ``verb`` is the task's verb, ``points`` is "point" for one."""
ANSWER_FORMAT = "Answer with the numbers of the points only, separated by commas."
OFFLINE = "offline_rule"
MAX_ANSWER_CHARS = 500


def task_verb(task: str) -> str:
    """The task's verb (``open the drawer`` -> ``open``; ``open`` when the task has none)."""
    words = re.findall(r"[A-Za-z]+", task)
    return words[0].lower() if words else "open"


def reasoning_question(task: str, n: int) -> str:
    """The question asked about ``n`` points, with the answer-format line."""
    question = REASONING_QUESTION.format(verb=task_verb(task), n=n, points="point" if n == 1 else "points")
    return f"{question} {ANSWER_FORMAT}"


def parse_selection(text: str, num_points: int) -> list[int]:
    """0-based indices of the drawn points an answer names, in its order, without repeats.

    Numbers that name no drawn point (0, or above ``num_points``) are ignored, so ``"Points 2 and 5."``
    gives ``[1, 4]`` with 5 or more points drawn.
    """
    out: list[int] = []
    for token in re.findall(r"\d+", text):
        k = int(token)
        if 1 <= k <= num_points and k - 1 not in out:
            out.append(k - 1)
    return out


@dataclass
class ReasoningExpertConfig:
    """The reasoning expert.

    Attributes:
        endpoint: the chat-completions endpoint (no ``base_url`` = always the offline rule).
        image_size: width of the image the points are drawn on.
        flat_weight: the offline rule's weight of the patch flatness (0 = the position expert's order).
    """

    endpoint: ChatEndpointConfig = field(default_factory=ChatEndpointConfig)
    image_size: int = 448
    flat_weight: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.flat_weight <= 1.0:
            raise ValueError(f"flat_weight must be in [0, 1], got {self.flat_weight}.")


@dataclass(frozen=True)
class Selection:
    """What the reasoning expert chose.

    Attributes:
        indices: 0-based indices into the candidates, best first.
        answered_by: ``endpoint:<model>`` or ``offline_rule: <reason>``.
        question: the question (asked or not).
        answer: the endpoint's answer (truncated), empty when it gave none.
        seconds: wall time.
    """

    indices: list[int]
    answered_by: str
    question: str
    answer: str = ""
    seconds: float = 0.0

    @property
    def by_endpoint(self) -> bool:
        """Whether the endpoint answered (at least the first pick)."""
        return self.answered_by.startswith("endpoint:")


class ReasoningExpert:
    """Selects candidate points with a VLM, or with the offline rule (see the module docstring).

    Args:
        config: the expert's settings.
        rotation: the rotation expert whose plane fit gives the offline rule's flatness.
    """

    def __init__(self, config: ReasoningExpertConfig | None = None, rotation: RotationExpert | None = None):
        self.config = config or ReasoningExpertConfig()
        self.rotation = rotation or RotationExpert()
        self.client = ChatClient(self.config.endpoint)

    def offline_ranking(self, view: RGBDView, points: ContactPoints) -> list[int]:
        """Candidate indices by the offline rule, best first (ties keep the position expert's order)."""
        w = self.config.flat_weight
        if w == 0.0:
            return sorted(range(len(points)), key=lambda i: -float(points.scores[i]))
        keys = []
        for i, (u, v) in enumerate(points.pixels):
            frame = self.rotation.best(view, int(u), int(v))
            flat = frame.score if frame is not None else 0.0
            keys.append((-(float(points.scores[i]) * (1.0 - w + w * flat)), i))
        return [i for _, i in sorted(keys)]

    def select(self, view: RGBDView, points: ContactPoints, n: int) -> Selection:
        """Up to ``n`` of ``points``, best first, and who chose them."""
        start = time.perf_counter()
        m = len(points)
        n = max(0, min(n, m))
        question = reasoning_question(view.task, n)
        if n == 0:
            return Selection([], f"{OFFLINE}: no candidates", question, seconds=time.perf_counter() - start)
        offline = self.offline_ranking(view, points)
        try:
            image = draw_numbered_points(view.rgb, points.pixels, self.config.image_size)
            answer = self.client.complete(question, png_bytes(image))[:MAX_ANSWER_CHARS]
        except EndpointError as exc:
            logger.info("reasoning expert: offline rule (%s)", exc.reason)
            return Selection(
                offline[:n], f"{OFFLINE}: {exc.reason}", question, seconds=time.perf_counter() - start
            )
        picked = parse_selection(answer, m)[:n]
        if not picked:
            logger.info("reasoning expert: the answer names no drawn point; offline rule")
            return Selection(
                offline[:n],
                f"{OFFLINE}: unparsable answer",
                question,
                answer,
                time.perf_counter() - start,
            )
        by = f"endpoint:{self.config.endpoint.model}"
        if len(picked) < n:
            by += f" ({len(picked)} of {n}; rest {OFFLINE})"
            picked += [i for i in offline if i not in picked][: n - len(picked)]
        return Selection(picked, by, question, answer, time.perf_counter() - start)
