import numpy as np
import pytest

from lerobot_scvla.policy.text import pose_text as T
from lerobot_scvla.policy.text.grammar import END, AnswerParseError


def test_bins_are_100_integers_in_minus50_50():
    xs = np.linspace(-1.5, 1.5, 30001)
    bins = T.quantize(xs)
    assert bins.min() == -49 and bins.max() == 50
    assert len(np.unique(bins)) == 100


def test_every_value_decodes_within_half_a_bin():
    xs = np.concatenate([np.linspace(-1, 1, 200001), np.random.default_rng(0).uniform(-1, 1, 100000)])
    err = np.abs(T.dequantize(T.quantize(xs)) - xs)
    assert err.max() <= T.BIN_WIDTH / 2 + 1e-9


def test_float32_inputs_round_trip_too():
    xs = np.random.default_rng(1).uniform(-1, 1, 50000).astype(np.float32)
    assert np.abs(T.dequantize(T.quantize(xs)) - xs).max() <= T.BIN_WIDTH / 2 + 1e-6


def test_bin_formula_matches_the_contract():
    assert T.quantize(0.0) == 0
    assert T.quantize(0.001) == 1
    assert T.quantize(1.0) == 50
    assert T.quantize(-1.0) == -49
    assert T.dequantize(1) == pytest.approx(0.01)
    assert T.dequantize(-49) == pytest.approx(-0.99)


def test_answer_is_the_papers_sentence():
    text = T.render_pose_answer([12, -3, 40, 0, 1, 50, -49, 7, 8])
    assert text == (
        "The contact point is [12, -3, 40], the gripper up 3D direction is [0, 1, 50], "
        "and the gripper forward 3D direction is [-49, 7, 8]."
    )
    np.testing.assert_array_equal(T.parse_pose_answer(text), [12, -3, 40, 0, 1, 50, -49, 7, 8])


def test_pose_round_trip_through_text():
    rng = np.random.default_rng(2)
    for x in rng.uniform(-1, 1, size=(200, 9)):
        assert np.abs(T.decode_pose(T.encode_pose(x)) - x).max() <= T.BIN_WIDTH / 2 + 1e-9


def test_pieces_concatenate_to_the_answer_and_only_numbers_are_generated():
    bins = [1, 2, 3, 4, 5, 6, 7, 8, 9]
    pieces = T.pose_answer_pieces(bins)
    assert "".join(t for _, t in pieces) == T.render_pose_answer(bins)
    assert [t for gen, t in pieces if gen] == [str(b) for b in bins]
    assert pieces[0] == (False, "The contact point is [")


@pytest.mark.parametrize(
    "bad",
    [
        "The contact point is [1, 2], the gripper up",
        "The contact point is [51, 0, 0], the gripper up 3D direction is [0, 0, 0], "
        "and the gripper forward 3D direction is [0, 0, 0].",
        "contact point [1, 2, 3]",
        "The contact point is [01, 0, 0], the gripper up 3D direction is [0, 0, 0], "
        "and the gripper forward 3D direction is [0, 0, 0].",
    ],
)
def test_unparseable_text_raises_a_clear_error(bad):
    with pytest.raises(AnswerParseError, match="pose answer"):
        T.parse_pose_answer(bad)


def test_out_of_range_bins_are_rejected():
    with pytest.raises(ValueError):
        T.render_pose_answer([0] * 8 + [51])
    with pytest.raises(ValueError):
        T.dequantize([-50])


def random_walk(grammar, rng) -> str:
    text = ""
    for _ in range(1000):
        allowed = sorted(grammar.allowed_next_chars(text))
        choice = allowed[rng.integers(len(allowed))]
        if choice == END:
            return text
        text += choice
    raise AssertionError("walk did not end")


def test_every_string_the_grammar_allows_parses():
    g = T.POSE_ANSWER_GRAMMAR
    rng = np.random.default_rng(3)
    for _ in range(300):
        text = random_walk(g, rng)
        assert g.is_complete(text)
        bins = T.parse_pose_answer(text)
        assert T.render_pose_answer(bins) == text


def test_every_slot_value_is_allowed_and_parses():
    for b in range(T.BIN_MIN, T.BIN_MAX + 1):
        bins = [b] * 9
        text = T.render_pose_answer(bins)
        for i in range(len(text)):
            assert text[i] in T.POSE_ANSWER_GRAMMAR.allowed_next_chars(text[:i])
        assert END in T.POSE_ANSWER_GRAMMAR.allowed_next_chars(text)


def test_grammar_rejects_prefixes_outside_it():
    g = T.POSE_ANSWER_GRAMMAR
    assert g.state("The contact point is [5") is not None
    assert g.state("The contact point is [x") is None
    assert g.state("The contact point is [-0") is None
    assert g.state("The contact point is [50") is not None
    assert g.state("The contact point is [51") is None
    assert g.allowed_next_chars("The contact point is [") >= {"-", "1", "0"}
    with pytest.raises(AnswerParseError):
        g.allowed_next_chars("Hello")


def test_prompt_phrase_uses_the_answer_wording():
    phrase = T.render_pose_phrase([1, 2, 3, 4, 5, 6, 7, 8, 9])
    assert phrase.startswith("contact point is [1, 2, 3]") and not phrase.endswith(".")
