"""SC-VLA's text: every prompt and answer the model reads or writes, and how answers parse.

* :mod:`.grammar`: an answer as literal pieces and slots (:class:`~.grammar.AnswerGrammar`); decoding forces
  the literals and the backbones tokenize answers piece by piece;
* :mod:`.pose_text`: a pose as 9 bins of its normalized values, and the paper's pose sentence;
* :mod:`.prompts`: the four prompt families (fast, detect, cause, correct), rendered from numeric facts, and
  their answer grammars.

Datasets store facts (poses, labels, candidates); the pre-processor's
:class:`~lerobot_scvla.policy.processor_steps.PromptStep` (training) and the slow system (inference) render
them here, nowhere else.
"""

from lerobot_scvla.policy.text import grammar, pose_text, prompts

__all__ = ["grammar", "pose_text", "prompts"]
