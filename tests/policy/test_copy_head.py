import pytest
import torch

from lerobot_scvla.policy.backbones.copy_head import PromptCopyHead
from lerobot_scvla.policy.backbones.tiny import TinyBackbone
from lerobot_scvla.policy.text import pose_text, prompts
from tests.policy.conftest import IMAGE_SIZE, small_config

WIDTH, VOCAB = 16, 12
COPYABLE = (3, 4, 5)


def _head(gate_bias: float | None = None) -> PromptCopyHead:
    torch.manual_seed(0)
    head = PromptCopyHead(WIDTH, VOCAB, COPYABLE)
    if gate_bias is not None:
        torch.nn.init.constant_(head.gate.bias, gate_bias)
    return head


def _inputs(prompt: list[list[int]], length: int = 3):
    torch.manual_seed(1)
    rows = len(prompt)
    span = max(len(p) for p in prompt)
    ids = torch.full((rows, span), -1, dtype=torch.long)
    for i, p in enumerate(prompt):
        ids[i, : len(p)] = torch.as_tensor(p)
    logits = torch.randn(rows, length, VOCAB)
    return logits, torch.randn(rows, length, WIDTH), torch.randn(rows, span, WIDTH), ids


@torch.no_grad()
def test_a_prompt_without_copyable_tokens_gets_the_plain_distribution():
    logits, hidden, prompt_hidden, ids = _inputs([[0, 1, 2], [3, 1, 7]])
    out = _head()(logits, hidden, prompt_hidden, ids)
    torch.testing.assert_close(out[0], torch.log_softmax(logits[0], -1))
    assert not torch.allclose(out[1], torch.log_softmax(logits[1], -1))  # row 1 has the copyable token 3


@torch.no_grad()
def test_a_closed_gate_puts_all_mass_on_the_prompts_copyable_tokens():
    logits, hidden, prompt_hidden, ids = _inputs([[0, 4, 1, 5, 4, -1]])
    probs = _head(gate_bias=-40.0)(logits, hidden, prompt_hidden, ids).exp()
    torch.testing.assert_close(probs.sum(-1), torch.ones(1, 3))
    assert float(probs[..., [4, 5]].sum(-1).min()) > 1 - 1e-6  # padding (-1) and token 3 (absent) get none


@torch.no_grad()
def test_an_open_gate_is_the_plain_distribution():
    logits, hidden, prompt_hidden, ids = _inputs([[0, 4, 1, 5]])
    out = _head(gate_bias=40.0)(logits, hidden, prompt_hidden, ids)
    torch.testing.assert_close(out, torch.log_softmax(logits, -1), atol=1e-5, rtol=1e-5)


def test_the_head_learns_to_point_at_the_token_its_query_matches():
    """Trained on random prompts, the pointer picks the bin after a marker token it was never told about."""
    torch.manual_seed(0)
    head = PromptCopyHead(WIDTH, VOCAB, COPYABLE)
    marker = torch.randn(WIDTH)
    optim = torch.optim.Adam(head.parameters(), lr=0.05)

    def batch(n: int = 32):
        ids = torch.randint(3, 6, (n, 4))
        prompt_hidden = torch.randn(n, 4, WIDTH)
        pick = torch.randint(0, 4, (n,))
        prompt_hidden[torch.arange(n), pick] += 3 * marker
        target = ids[torch.arange(n), pick]
        query = marker.expand(n, 1, WIDTH)
        return torch.zeros(n, 1, VOCAB), query, prompt_hidden, ids, target

    for _ in range(200):
        logits, query, prompt_hidden, ids, target = batch()
        loss = torch.nn.functional.nll_loss(head(logits, query, prompt_hidden, ids)[:, 0], target)
        optim.zero_grad()
        loss.backward()
        optim.step()
    with torch.no_grad():
        logits, query, prompt_hidden, ids, target = batch(256)
        accuracy = (head(logits, query, prompt_hidden, ids)[:, 0].argmax(-1) == target).float().mean()
    assert accuracy > 0.9


@pytest.fixture(scope="module")
def backbone() -> TinyBackbone:
    torch.manual_seed(0)
    model = TinyBackbone(small_config(tiny={"vision_pretrained": False, "copy_head": True})).eval()
    torch.nn.init.normal_(model.copy_head.gate.weight, std=0.5)  # as after training: the gate varies
    return model


@torch.no_grad()
def test_teacher_forced_and_incremental_logits_agree_with_the_copy_head(backbone):
    """Training's teacher-forced log-probabilities equal the decoder's, token by token."""
    tok = backbone.tokenizer
    image = [
        (
            prompts.FRONT_IMAGE,
            torch.rand(3, IMAGE_SIZE, IMAGE_SIZE, generator=torch.Generator().manual_seed(0)),
        )
    ]
    failed, candidate = [1, -2, 30, 0, 0, -49, 49, 0, 0], [12, -7, 5, 0, 0, -49, 49, 0, 0]
    prompt = tok.encode(prompts.render_correct_prompt("open the drawer", failed, "position", candidate))
    fast = tok.encode(prompts.render_fast_prompt("open the drawer"))
    answer = tok.encode(pose_text.render_pose_answer(candidate)) + [tok.eos_id]
    teacher = backbone.answer_logits([image, image], [prompt, fast], [answer, answer])
    for row, ids in ((0, prompt), (1, fast)):
        session = backbone.start_session(image, ids)
        steps = [session.logits]
        for token in answer[:-1]:
            steps.append(session.feed([token]))
        torch.testing.assert_close(teacher[row, : len(answer)], torch.stack(steps), atol=1e-4, rtol=1e-4)
    # The fast prompt has no bins to copy: its distribution is the plain one, normalized.
    torch.testing.assert_close(teacher[1].exp().sum(-1), torch.ones(teacher.shape[1]), atol=1e-5, rtol=1e-5)


def test_the_copy_head_trains_with_the_language_model(backbone):
    language_model = {id(p) for p in backbone.parameter_groups()["language_model"]}
    assert all(id(p) in language_model for p in backbone.copy_head.parameters())
