import pytest

from lerobot_scvla.policy.text.grammar import (
    END,
    AnswerGrammar,
    AnswerParseError,
    Literal,
    Slot,
    choice_grammar,
)


def test_choice_grammar_yes_no():
    g = choice_grammar("detection", ["yes", "no"])
    assert g.parse("yes") == ["yes"]
    assert g.allowed_next_chars("") == {"y", "n"}
    assert g.allowed_next_chars("ye") == {"s"}
    assert g.allowed_next_chars("no") == {END}
    with pytest.raises(AnswerParseError, match="detection"):
        g.parse("maybe")


def test_options_that_prefix_each_other():
    g = choice_grammar("w", ["pos", "position"])
    assert g.allowed_next_chars("pos") == {END, "i"}
    assert g.parse("position") == ["position"]
    assert g.is_complete("pos") and not g.is_complete("posi")


def test_ambiguous_grammars_are_refused():
    with pytest.raises(ValueError, match="separated"):
        AnswerGrammar((Slot.integers("a", 0, 9), Slot.integers("b", 0, 9)))
    with pytest.raises(ValueError, match="starts with a character"):
        AnswerGrammar((Slot.integers("a", 0, 20), Literal("1x")))


def test_render_checks_values():
    g = AnswerGrammar((Literal("["), Slot.integers("a", -2, 2), Literal("]")))
    assert g.render(["-2"]) == "[-2]"
    with pytest.raises(ValueError, match="not a valid value"):
        g.render(["3"])
    with pytest.raises(ValueError, match="expected 1 values"):
        g.render([])
