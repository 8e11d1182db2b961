import pytest
import torch

from lerobot_scvla.policy.decoding import CompiledGrammar, constrained_decode, free_decode
from lerobot_scvla.policy.text import pose_text, prompts
from lerobot_scvla.policy.text.grammar import AnswerGrammar, Literal, Slot
from lerobot_scvla.policy.tokenizer import WordTokenizer
from tests.policy.conftest import raw_batch


class CharTokenizer:
    """One token per character (ids = code points < 256); 0 is the end token."""

    eos_id = 0

    def encode(self, text):
        return [ord(c) for c in text]

    def decode(self, ids, skip_special=True):
        return "".join(chr(i) for i in ids if i)


class RandomSession:
    def __init__(self, vocab: int, seed: int):
        self.gen = torch.Generator().manual_seed(seed)
        self.vocab = vocab
        self.calls = 0
        self.logits = torch.randn(vocab, generator=self.gen)

    def feed(self, ids):
        self.calls += 1
        self.logits = torch.randn(self.vocab, generator=self.gen) * 5
        return self.logits


def test_slots_whose_options_prefix_each_other_always_parse():
    grammar = AnswerGrammar(
        (Literal("["), Slot.integers("a", -12, 12), Literal("], ["), Slot.integers("b", 1, 30), Literal("]"))
    )
    compiled = CompiledGrammar.compile(grammar, CharTokenizer())
    seen = set()
    for seed in range(200):
        result = constrained_decode(RandomSession(256, seed), compiled)
        assert grammar.parse(result.text) == result.values
        seen.add(result.values[1])
    assert len(seen) > 10  # both short ("3") and long ("23") options come out


def test_pose_grammar_forces_literals_and_generates_nine_tokens():
    tok = WordTokenizer.default()
    compiled = CompiledGrammar.compile(prompts.POSE_GRAMMAR, tok)
    for seed in range(20):
        session = RandomSession(tok.vocab_size, seed)
        result = constrained_decode(session, compiled)
        bins = pose_text.parse_pose_answer(result.text)
        assert len(bins) == 9 and result.generated_tokens == 9
        assert session.calls == 9  # one forward pass per number (with the literal after it), none per word
    ids, gen = compiled.answer_ids(prompts.pose_answer(bins))
    assert sum(gen) == 9 and ids[-1] == tok.eos_id
    assert tok.decode(ids) == pose_text.render_pose_answer(bins)


def test_sampling_stays_in_the_grammar_and_varies():
    tok = WordTokenizer.default()
    compiled = CompiledGrammar.compile(prompts.POSE_GRAMMAR, tok)
    gen = torch.Generator().manual_seed(0)
    greedy = {constrained_decode(RandomSession(tok.vocab_size, 7), compiled).text for _ in range(3)}
    sampled = {
        constrained_decode(RandomSession(tok.vocab_size, 7), compiled, temperature=2.0, generator=gen).text
        for _ in range(5)
    }
    assert len(greedy) == 1 and len(sampled) > 1
    assert all(len(pose_text.parse_pose_answer(t)) == 9 for t in sampled)


def test_choice_grammars_compile_to_one_token():
    tok = WordTokenizer.default()
    for family, n in ((prompts.DETECT, 2), (prompts.CAUSE, 3)):
        compiled = CompiledGrammar.compile(prompts.FAMILY_GRAMMARS[family], tok)
        assert len(compiled.pieces[0].option_ids) == n
        result = constrained_decode(RandomSession(tok.vocab_size, 1), compiled)
        assert result.generated_tokens == 1 and result.forward_passes == 0


def test_free_decoding_reports_unparsable_text():
    result = free_decode(RandomSession(256, 3), CharTokenizer(), prompts.POSE_GRAMMAR, max_new_tokens=20)
    assert not result.parsed and result.generated_tokens <= 20


def test_untrained_model_always_parses(small_policy, dataset):
    policy, pre, _ = small_policy
    batch = pre(raw_batch(dataset, list(range(6))))
    for i in range(6):
        frame = batch["scvla.prompts"][i]
        for family in (prompts.FAST, prompts.DETECT, prompts.CAUSE):
            images = policy.family_images(batch, family, i)
            result = policy.ask(family, frame[family]["text"], images)
            assert result.parsed, result.text
            prompts.FAMILY_GRAMMARS[family].parse(result.text)
            assert result.generated_tokens == (9 if family == prompts.FAST else 1)


def test_free_generation_of_the_same_model_runs(dataset):
    from tests.policy.conftest import make_small_policy

    policy, pre, _ = make_small_policy(
        dataset, ablations={"constrained_decoding": False, "max_new_tokens": 12}
    )
    batch = pre(raw_batch(dataset, [0]))
    result = policy.ask(
        prompts.FAST,
        batch["scvla.prompts"][0][prompts.FAST]["text"],
        policy.family_images(batch, prompts.FAST, 0),
    )
    assert result.generated_tokens <= 12


class ConstTokenizer:
    """Encodes everything but ``z`` to the same id; ``z`` to nothing."""

    eos_id = 0

    def encode(self, text):
        return [] if text == "z" else [1]

    def decode(self, ids, skip_special=True):
        return ""


def test_compile_rejects_options_sharing_ids():
    with pytest.raises(ValueError, match="share ids"):
        CompiledGrammar.compile(AnswerGrammar((Slot("x", ("1", "2")),)), ConstTokenizer())


def test_compile_rejects_options_without_tokens():
    with pytest.raises(ValueError, match="no tokens"):
        CompiledGrammar.compile(AnswerGrammar((Slot("x", ("a", "z")),)), ConstTokenizer())
