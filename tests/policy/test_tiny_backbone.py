import pytest
import torch

from lerobot_scvla.policy.backbones.tiny import TinyBackbone
from lerobot_scvla.policy.text import prompts
from tests.policy.conftest import IMAGE_SIZE, small_config


@pytest.fixture(scope="module")
def backbone() -> TinyBackbone:
    torch.manual_seed(0)
    model = TinyBackbone(small_config(tiny={"vision_pretrained": False})).eval()
    assert model.change_projector is not None
    torch.nn.init.normal_(model.change_projector[-1].weight, std=0.5)  # as after training: not zero
    return model


def _images(seed: int) -> torch.Tensor:
    return torch.rand(3, IMAGE_SIZE, IMAGE_SIZE, generator=torch.Generator().manual_seed(seed))


@torch.no_grad()
def test_change_features_start_at_zero():
    model = TinyBackbone(small_config(tiny={"vision_pretrained": False})).eval()
    imgs, roles = [_images(0), _images(1)], [prompts.FRONT_IMAGE, prompts.END_STATE_IMAGE]
    torch.testing.assert_close(model.encode_images(imgs, roles, [(0, 1)]), model.encode_images(imgs, roles))


@torch.no_grad()
def test_end_state_tokens_carry_the_change_from_the_front_image(backbone):
    roles = [prompts.FRONT_IMAGE, prompts.END_STATE_IMAGE]
    end = _images(1)
    a = backbone.encode_images([_images(0), end], roles, [(0, 1)])
    b = backbone.encode_images([_images(2), end], roles, [(0, 1)])
    plain = backbone.encode_images([_images(0), end], roles)
    torch.testing.assert_close(a[0], plain[0])  # the front image's own tokens are untouched
    assert not torch.allclose(a[1], plain[1])  # the end state's tokens see the change ...
    assert not torch.allclose(a[1], b[1])  # ... which depends on the front image


@torch.no_grad()
def test_prompts_with_both_images_pair_them_within_the_sample(backbone):
    """Two detection prompts in one batch: each end state is compared with its own front image."""
    tok = backbone.tokenizer
    ids = tok.encode("did it work")
    detect = lambda f, e: [(prompts.FRONT_IMAGE, _images(f)), (prompts.END_STATE_IMAGE, _images(e))]  # noqa: E731
    fast = [(prompts.FRONT_IMAGE, _images(5))]
    batched = backbone.prefix_embeddings([fast, detect(0, 1), detect(2, 3)], [ids, ids, ids])
    alone = [backbone.prefix_embeddings([sample], [ids])[0] for sample in (fast, detect(0, 1), detect(2, 3))]
    for x, y in zip(batched, alone, strict=True):
        torch.testing.assert_close(x, y, atol=1e-5, rtol=1e-5)


def test_change_projector_trains_with_the_projector(backbone):
    projector = {id(p) for p in backbone.parameter_groups()["projector"]}
    assert all(id(p) in projector for p in backbone.change_projector.parameters())
