"""``scvla_tokenize_prompts``: the pre-processor step that tokenizes every rendered prompt family.

It runs after :class:`~lerobot_scvla.policy.processor_steps.PromptStep` (which renders the text) and adds,
per frame and family, the prompt's ids and, where the frame has an answer, the answer's ids in its grammar's
pieces (:meth:`~lerobot_scvla.policy.decoding.CompiledGrammar.answer_ids`) with which of them decoding
generates. SmolVLA's ``tokenizer_processor`` is the model: the step holds its own tokenizer, the same one the
policy's backbone holds:

* the tiny backbone: the word vocabulary (:class:`~lerobot_scvla.policy.tokenizer.WordTokenizer`), saved in
  the step's state file (``policy_preprocessor_step_*_scvla_tokenize_prompts.safetensors``), so a saved
  pre-processor tokenizes exactly as its checkpoint's ``scvla_tokenizer.json`` does;
* a Hugging Face backbone: the model's own tokenizer, loaded by name from the step's config (as SmolVLA
  loads ``tokenizer_name``), with the end token of the backbone's prompt format.

The step writes the tokenizer's fingerprint into the batch (:data:`TOKENIZER_FINGERPRINT`); the policy refuses
ids from another vocabulary. The slow system's prompts are rendered later, at decision time, from the env's
feedback; the policy tokenizes those with the same tokenizer. A pipeline saved before this step existed has
no ids in its batches, and the policy then tokenizes the rendered text itself, to the same ids.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, override

import torch
from lerobot.lerobot_types import EnvTransition, TransitionKey
from lerobot.processor import ProcessorStepRegistry

from lerobot_scvla.policy.decoding import CompiledGrammar, TextTokenizer
from lerobot_scvla.policy.processor_steps import PROMPTS, SameFeaturesStep
from lerobot_scvla.policy.text import prompts

TOKENIZER_FINGERPRINT = "scvla.tokenizer_fingerprint"
"""Complementary-data key: the fingerprint of the vocabulary the batch's ids come from."""
PROMPT_IDS = "prompt_ids"
ANSWER_IDS = "answer_ids"
ANSWER_GENERATED = "answer_generated"
"""Keys the step adds to each rendered family (``batch["scvla.prompts"][i][family]``)."""
_VOCABULARY_STATE = "vocabulary_utf8"


def load_text_tokenizer(
    backbone: str, chat_template: str = "", trust_remote_code: bool = False, revision: str = ""
) -> TextTokenizer:
    """The tokenizer a fresh backbone named ``backbone`` has (without loading the model's weights).

    Args:
        backbone: ``--policy.backbone``: a registered name (``tiny``) or a Hugging Face model id or folder.
        chat_template: ``--policy.hf.chat_template`` (empty: the model's own).
        trust_remote_code: ``--policy.hf.trust_remote_code``.
        revision: ``--policy.hf.revision``.
    """
    from lerobot_scvla.policy.backbones import is_hf_backbone

    if not is_hf_backbone(backbone):
        from lerobot_scvla.policy.tokenizer import WordTokenizer

        return WordTokenizer.default()
    from lerobot_scvla.policy.backbones.hf_loading import load_hf_processor, resolve_model_name
    from lerobot_scvla.policy.backbones.hf_tokens import choose_prompt_format, make_hf_tokenizer

    name = resolve_model_name(backbone)
    processor = load_hf_processor(name, trust_remote_code, revision or None)
    template = chat_template or None
    return make_hf_tokenizer(processor, template, choose_prompt_format(processor, template, name))


@ProcessorStepRegistry.register(name="scvla_tokenize_prompts")
@dataclass
class TokenizePromptsStep(SameFeaturesStep):
    """Adds prompt ids, answer ids and the generated mask to every rendered prompt family.

    Attributes:
        backbone: the backbone whose tokenizer this is (``tiny`` or a Hugging Face model id or folder).
        chat_template: a Hugging Face backbone's ``--policy.hf.chat_template``.
        trust_remote_code: a Hugging Face backbone's ``--policy.hf.trust_remote_code``.
        revision: a Hugging Face backbone's ``--policy.hf.revision``.
        tokenizer: a tokenizer object to use instead of loading one (e.g. a policy's own); not saved.
    """

    backbone: str = "tiny"
    chat_template: str = ""
    trust_remote_code: bool = False
    revision: str = ""
    tokenizer: Any = None
    _grammars: dict[tuple[str, int], list[CompiledGrammar]] = field(
        default_factory=dict, init=False, repr=False
    )
    _fingerprint: str = field(default="", init=False, repr=False)

    def __post_init__(self) -> None:
        if self.tokenizer is None:
            self.tokenizer = load_text_tokenizer(
                self.backbone, self.chat_template, self.trust_remote_code, self.revision
            )
        self._compile()

    def _compile(self) -> None:
        """Both answer layouts (with and without the gripper word), keyed by family and slot count.

        The layout is read from each answer, as the pose packing reads it from the action: a 9-float
        checkpoint's pre-processor fine-tuned on a 7-DoF dataset (``--policy.path``) tokenizes its answers.
        """
        self._grammars = {}
        for with_gripper in (False, True):
            for family, grammar in prompts.family_grammars(with_gripper).items():
                compiled = self._grammars.setdefault((family, len(grammar.slots)), [])
                if all(c.grammar != grammar for c in compiled):
                    compiled.append(CompiledGrammar.compile(grammar, self.tokenizer))
        self._fingerprint = str(self.tokenizer.fingerprint)

    def answer_ids(self, family: str, values: list[str]) -> tuple[list[int], list[bool]]:
        """An answer's ids in its grammar's pieces and, per id, whether decoding generates it.

        Raises:
            ValueError: if no answer grammar of ``family`` has ``len(values)`` slots.
        """
        grammars = self._grammars.get((family, len(values)))
        if grammars is None:
            sizes = sorted(n for f, n in self._grammars if f == family)
            raise ValueError(
                f"A {family!r} answer has {len(values)} values; its grammars take {sizes} "
                "(the action's width decides: 9 floats, or 10 with the gripper)."
            )
        # the first grammar whose slots take the values (the keyframe cause adds "gripper")
        for compiled in grammars:
            if all(v in slot.options for v, slot in zip(values, compiled.grammar.slots, strict=True)):
                return compiled.answer_ids(values)
        return grammars[0].answer_ids(values)  # raises, naming the value the grammar does not take

    @property
    def fingerprint(self) -> str:
        """The tokenizer's fingerprint (what the policy checks)."""
        return self._fingerprint

    @override
    def __call__(self, transition: EnvTransition) -> EnvTransition:
        comp = dict(transition.get(TransitionKey.COMPLEMENTARY_DATA) or {})
        rendered = comp.get(PROMPTS)
        if rendered is None:
            return transition
        tokenized = []
        for frame in rendered:
            families = {}
            for family, entry in frame.items():
                entry = dict(entry)
                entry[PROMPT_IDS] = self.tokenizer.encode(entry["text"])
                if entry.get("answer") is not None:
                    ids, generated = self.answer_ids(family, list(entry["answer"]))
                    entry[ANSWER_IDS], entry[ANSWER_GENERATED] = ids, generated
                families[family] = entry
            tokenized.append(families)
        comp[PROMPTS] = tokenized
        comp[TOKENIZER_FINGERPRINT] = self._fingerprint
        new = transition.copy()
        new[TransitionKey.COMPLEMENTARY_DATA] = comp
        return new

    @override
    def get_config(self) -> dict[str, Any]:
        return {
            "backbone": self.backbone,
            "chat_template": self.chat_template,
            "trust_remote_code": self.trust_remote_code,
            "revision": self.revision,
        }

    @override
    def state_dict(self) -> dict[str, torch.Tensor]:
        """The tiny backbone's vocabulary (a Hugging Face tokenizer reloads by name)."""
        tokens = getattr(self.tokenizer, "tokens", None)
        if tokens is None:
            return {}
        data = json.dumps(list(tokens), ensure_ascii=True).encode("utf-8")
        return {_VOCABULARY_STATE: torch.tensor(list(data), dtype=torch.uint8)}

    @override
    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        if _VOCABULARY_STATE not in state:
            return
        from lerobot_scvla.policy.tokenizer import WordTokenizer

        tokens = json.loads(bytes(state[_VOCABULARY_STATE].tolist()).decode("utf-8"))
        self.tokenizer = WordTokenizer(tokens)
        self._compile()


__all__ = [
    "ANSWER_GENERATED",
    "ANSWER_IDS",
    "PROMPT_IDS",
    "TOKENIZER_FINGERPRINT",
    "TokenizePromptsStep",
    "load_text_tokenizer",
]
