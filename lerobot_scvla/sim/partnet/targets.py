"""Which movable links are targets: their joint type and ``semantics.txt`` label against the category's task.

A link on a revolute or prismatic joint is a target when its label (``rotation_door`` -> ``door``: the
``rotation_`` / ``translation_`` / ``slider_`` / ``hinge_`` prefixes are dropped) names a part the category's
task opens (:data:`CATEGORY_NOUNS`, or any of :data:`OPEN_NOUNS`), or it has no label (then it is a ``door``
if revolute, a ``drawer`` if prismatic). It is not a target, with the reason, when it is:

* a push button or key (a suction pull cannot press it),
* a knob, wheel or rotor, or on a continuous joint (it turns about its own axis),
* the object's body or frame,
* another part the category's task does not open (e.g. a Microwave's ``tray``).

The task verb: ``open`` for :data:`OPEN_NOUNS` (``lift`` for a lid, cap or cover on a slider), else ``lift``
(a vertical slider), ``pull`` (a slider) or ``rotate`` (a hinge).
"""

from __future__ import annotations

from dataclasses import dataclass

OPEN_NOUNS = ("door", "drawer", "lid", "cover", "cap", "flap", "window", "hatch", "screen", "seat", "board")
"""Part nouns whose task verb is ``open``; a target in any category."""
LIFT_NOUNS = ("lid", "cap", "cover")
"""Nouns that a slider lifts off (``lift the lid``); their range may be extended (:mod:`.loader`)."""
CATEGORY_NOUNS: dict[str, tuple[str, ...]] = {
    "Display": ("screen", "base"),
    "Laptop": ("screen", "lid"),
    "Pliers": ("leg", "pliers"),
    "Scissors": ("blade", "leg", "scissors"),
    "Stapler": ("lid", "body", "stapler"),
    "Suitcase": ("handle", "lid"),
    "Toaster": ("tray", "slider", "lever"),
    "Lamp": ("head", "lamp head", "bar", "rotation bar"),
    "FoldingChair": ("seat", "leg"),
    "Faucet": ("switch", "lever", "spout"),
    "Switch": ("lever", "switch", "toggle"),
    "USB": ("cap", "rotation", "cover"),
    "Phone": ("handset", "flip", "lid", "phone"),
    "Dispenser": ("lid", "cover", "nozzle"),
    "Kettle": ("lid",),
    "Oven": ("door", "tray"),
}
"""Per category, the nouns its task opens besides :data:`OPEN_NOUNS` (the procedural generators' nouns and
PartNet's labels for them)."""
_PUSH = ("button", "key", "keyboard")
_TURN = ("knob", "wheel", "rotor", "caster", "dial", "fan")
_BODY = ("body", "frame", "base", "stand", "support")


@dataclass(frozen=True)
class Target:
    """A movable link that is a target: its task noun and verb."""

    noun: str
    verb: str


def label_noun(label: str) -> str:
    """A label as a task noun (``rotation_door`` -> ``door``, ``lamp_head`` -> ``lamp head``)."""
    for prefix in ("rotation_", "slider_", "translation_", "hinge_"):
        if label.startswith(prefix):
            label = label[len(prefix) :]
    return label.replace("_", " ").strip()


def classify(category: str, label: str, kind: str, vertical: bool) -> Target | str:
    """The link's :class:`Target`, or the reason it is not one (see the module).

    Args:
        category: the benchmark category.
        label: its ``semantics.txt`` label (may be empty).
        kind: its joint's kind (``revolute``, ``prismatic``, ``continuous``, ...).
        vertical: a prismatic joint's axis is (nearly) vertical.
    """
    noun = label_noun(label)
    words = noun.split()
    sem = f"semantics.txt calls it {label!r}" if label else "no semantics.txt label"
    if kind == "continuous":
        return "a continuous joint: it turns about its own axis (a knob, wheel or rotor)"
    if any(w in _PUSH for w in words):
        return f"a push button ({sem}): a suction pull cannot press it"
    if any(w in _TURN for w in words):
        return f"a {noun} ({sem}): it turns about its own axis"
    if words and words[-1] in _BODY and noun not in CATEGORY_NOUNS.get(category, ()):
        return f"the object's body or frame ({sem})"
    if kind not in ("revolute", "prismatic"):
        return f"a {kind} joint"
    if not noun:
        noun = "door" if kind == "revolute" else "drawer"
    allowed = (*OPEN_NOUNS, *CATEGORY_NOUNS.get(category, ()))
    if noun not in allowed and not any(w in allowed for w in words):
        return f"a {noun} is not a part the {category} task opens ({sem}; it opens: {', '.join(allowed)})"
    if noun in OPEN_NOUNS or any(w in OPEN_NOUNS for w in words):
        lift = kind == "prismatic" and any(w in LIFT_NOUNS for w in words)
        verb = "lift" if lift else "open"
    elif kind == "prismatic":
        verb = "lift" if vertical else "pull"
    else:
        verb = "rotate"
    return Target(noun, verb)


__all__ = ["CATEGORY_NOUNS", "LIFT_NOUNS", "OPEN_NOUNS", "Target", "classify", "label_noun"]
