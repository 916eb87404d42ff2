"""Free-form English instructions from a varied grammar.

The direction of an instruction comes from the true kinematics (see
:func:`direction_tag`), so that words such as "down", "clockwise" or "to the
left" always agree with the motion. Many instructions leave the direction out,
as people do; then the part, the object and the purpose have to carry it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robobarista_core.synth.geometry import F


@dataclass(frozen=True)
class ManualStyle:
    """How manual writers phrase a step: one place for the language model's knobs.

    Calibrated to the real manuals' aggregate figures
    (:mod:`robobarista_core.synth.calibration`): ~220 distinct content words, 8.3
    content words per instruction, and 20 % of instructions with exactly the bag of
    words of an instruction of another fold, since manuals reuse stock phrasings
    across appliances ("Push the button to turn the machine on.").
    """

    #: Share of steps written in the stock phrasing of their (motion, part, purpose):
    #: the first verb of the motion, the part with its position, the purpose.
    stock: float = 0.55
    #: Share of free-form steps that name the object ("... of the espresso machine").
    object_mention: float = 0.9
    #: Share of free-form steps that leave the direction out.
    drop_direction: float = 0.1


#: The style the generator writes manuals in (the calibrated default).
MANUAL_STYLE = ManualStyle()

#: Direction tags: how the operated part moves, seen by a person facing the object.
TAGS = (
    "down", "up", "left", "right", "toward", "away", "clockwise", "counterclockwise",
    "press_in", "press_down",
)  # fmt: skip

OPPOSITE = {
    "down": "up", "up": "down", "left": "right", "right": "left", "toward": "away",
    "away": "toward", "clockwise": "counterclockwise", "counterclockwise": "clockwise",
    "press_in": "press_in", "press_down": "press_down",
}  # fmt: skip


def direction_tag(
    describe: str, displacement: F, rotation_vector: F, axis: F, press_axis: F
) -> str:
    """The tag of a motion, in the object frame (x viewer's right, y away, z up).

    ``displacement`` is the contact's motion, ``rotation_vector`` the part's rotation
    (axis × signed angle), ``axis`` the joint axis, ``press_axis`` the press direction.
    """
    if describe == "press":
        return "press_down" if press_axis[2] < -0.7 else "press_in"
    if describe == "rotate":
        if abs(axis[2]) > 0.7:  # seen from above: clockwise is a rotation about −z
            return "clockwise" if rotation_vector[2] < 0 else "counterclockwise"
        # seen from the front (looking along +y): clockwise is a rotation about +y
        return "clockwise" if rotation_vector[1] > 0 else "counterclockwise"
    d = displacement
    k = int(np.argmax(np.abs(d)))
    if k == 0:
        return "right" if d[0] > 0 else "left"
    if k == 2:
        return "up" if d[2] > 0 else "down"
    return "away" if d[1] > 0 else "toward"


# (verb, particle) pairs by tag and grasp; "" = no particle.
_VERBS: dict[tuple[str, str], list[tuple[str, str]]] = {
    ("down", "hold"): [("pull", "down"), ("lower", ""), ("bring", "down"), ("pull", "downward"),
                       ("push", "down")],
    ("down", "push"): [("push", "down"), ("press", "down"), ("push", "downward"),
                       ("press", "down")],
    ("up", "hold"): [("lift", ""), ("raise", ""), ("pull", "up"), ("lift", "up"), ("flip", "up")],
    ("up", "push"): [("push", "up"), ("flip", "up"), ("raise", ""), ("push", "upward")],
    ("toward", "hold"): [("pull", ""), ("pull", "toward you"), ("draw", "towards you"),
                         ("yank", ""), ("pull", "out"), ("open", "")],
    ("toward", "push"): [("pull", "toward you"), ("flip", "toward you")],
    ("away", "hold"): [("push", "back"), ("push", "away from you"), ("close", ""), ("shut", "")],
    ("away", "push"): [("push", "back"), ("push", "away from you"), ("press", "back"),
                       ("push", "")],
    ("left", "hold"): [("swing", "to the left"), ("pull", "to the left"),
                       ("rotate", "to the left"), ("turn", "to the left"), ("move", "leftward")],
    ("left", "push"): [("push", "to the left"), ("nudge", "to the left"),
                       ("move", "to the left"), ("slide", "leftward")],
    ("right", "hold"): [("swing", "to the right"), ("pull", "to the right"),
                        ("rotate", "to the right"), ("turn", "to the right"),
                        ("move", "rightward")],
    ("right", "push"): [("push", "to the right"), ("nudge", "to the right"),
                        ("move", "to the right"), ("slide", "rightward")],
    ("clockwise", "hold"): [("turn", "clockwise"), ("rotate", "clockwise"),
                            ("twist", "clockwise"), ("turn", "")],
    ("counterclockwise", "hold"): [("turn", "counterclockwise"), ("rotate", "anticlockwise"),
                                   ("twist", "counterclockwise"), ("turn", "")],
    ("press_in", "push"): [("press", ""), ("push", ""), ("depress", ""), ("push", "in"),
                           ("hit", ""), ("tap", ""), ("press", "in")],
    ("press_down", "push"): [("press", "down"), ("push", "down"), ("depress", ""),
                             ("press", ""), ("pump", "")],
}  # fmt: skip

_PREFIX = ["", "", "", "Please ", "Now ", "Carefully ", "Gently ", "Just "]
_ADVERB = ["", "", " gently", " firmly", " slowly", " all the way", " until it stops",
           " a little", " with one hand", " until it clicks", " as far as it goes",
           " with your fingers"]  # fmt: skip
_SEQUENCE_FIRST = ["First, ", "To begin, ", ""]
_SEQUENCE_NEXT = ["Then ", "Next, ", "After that, ", ""]
_SEQUENCE_LAST = ["Finally, ", "Lastly, ", "Then ", ""]


def verbs_for(tag: str, grasp: str) -> list[tuple[str, str]]:
    return _VERBS.get((tag, grasp)) or _VERBS[(tag, "push" if grasp == "hold" else "hold")]


def part_description(
    rng: np.random.Generator, noun: str, colour: str | None, position: str | None
) -> str:
    """``noun`` with an optional colour and a position ("the red button on the left")."""
    words = f"{colour} {noun}" if colour is not None and rng.uniform() < 0.5 else noun
    return with_position(words, position)


def with_position(words: str, position: str | None) -> str:
    """A part's words with the position that tells it from others of its class."""
    if position in ("leftmost", "rightmost"):
        return f"{position} {words}"
    if position is not None:
        return f"{words} {position}"
    return words


def stock_instruction(
    *, tag: str, grasp: str, noun: str, position: str | None, object_name: str, purpose: str
) -> str:
    """The stock phrasing of a step, the same wherever the motion, the part's usual noun,
    its position, the appliance's usual name and the purpose are: "Push the button on
    the left of the coffee dispenser to start brewing a new pot." """
    verb, particle = verbs_for(tag, grasp)[0]
    desc = f"{with_position(noun, position)} of the {object_name}"
    core = f"{verb} the {desc} {particle}" if particle else f"{verb} the {desc}"
    text = f"{core} {_STOCK_EXTENT[tag]} to {purpose}."
    return text[0].upper() + text[1:]


#: How far a stock phrasing says to go, by direction tag.
_STOCK_EXTENT = {
    "down": "all the way", "up": "all the way", "left": "as far as it goes",
    "right": "as far as it goes", "toward": "all the way", "away": "all the way",
    "clockwise": "as far as it goes", "counterclockwise": "as far as it goes",
    "press_in": "until it clicks", "press_down": "until it clicks",
}  # fmt: skip


def instruction(
    rng: np.random.Generator,
    *,
    tag: str,
    grasp: str,
    noun: str,
    colour: str | None,
    position: str | None,
    object_name: str,
    purpose: str,
    step: int,
    steps: int,
    usual_noun: str | None = None,
    usual_object_name: str | None = None,
    style: ManualStyle | None = None,
) -> str:
    """One manual step in free-form English, or (``style.stock`` of the time, where the
    step has a purpose) in its stock phrasing, which names the part and the appliance by
    their usual words (``usual_noun``, ``usual_object_name``; else ``noun``,
    ``object_name``)."""
    style = style or MANUAL_STYLE
    if purpose and rng.uniform() < style.stock:
        return stock_instruction(
            tag=tag,
            grasp=grasp,
            noun=usual_noun or noun,
            position=position,
            object_name=usual_object_name or object_name,
            purpose=purpose,
        )
    verb, particle = verbs_for(tag, grasp)[int(rng.integers(len(verbs_for(tag, grasp))))]
    if particle and rng.uniform() < style.drop_direction and tag not in ("press_in", "press_down"):
        particle = ""  # people often leave the direction out
    desc = part_description(rng, noun, colour, position)
    article = "the"
    if rng.uniform() < style.object_mention:
        desc = (
            f"{desc} of the {object_name}"
            if rng.uniform() < 0.5
            else f"{desc} on the {object_name}"
        )
    if particle in ("down", "up", "in", "out", "back") and rng.uniform() < 0.5:
        core = f"{verb} {particle} {article} {desc}"
    elif particle:
        core = f"{verb} {article} {desc} {particle}"
    else:
        core = f"{verb} {article} {desc}"
    if tag == "press_down" and particle == "down" and rng.uniform() < 0.5:
        core = f"{verb} down on {article} {desc}"
    adverb = _ADVERB[int(rng.integers(len(_ADVERB)))]
    manner = ("Carefully ", "Gently ")
    if steps > 1:
        if step == 0:
            lead = _SEQUENCE_FIRST[int(rng.integers(len(_SEQUENCE_FIRST)))]
        elif step == steps - 1:
            lead = _SEQUENCE_LAST[int(rng.integers(len(_SEQUENCE_LAST)))]
        else:
            lead = _SEQUENCE_NEXT[int(rng.integers(len(_SEQUENCE_NEXT)))]
    else:
        lead = ""
    prefix = _PREFIX[int(rng.integers(len(_PREFIX)))] if not lead else ""
    if prefix in manner and adverb in (" gently", " firmly", " slowly"):
        adverb = ""  # one manner adverb is enough
    form = rng.uniform()
    if purpose and form < 0.35:
        text = f"{lead}{prefix}{core}{adverb} to {purpose}."
    elif purpose and form < 0.55:
        text = f"To {purpose}, {(prefix.lower() + core) if prefix else core}{adverb}."
    elif purpose and form < 0.65:
        text = f"{lead}{prefix}{core}{adverb} in order to {purpose}."
    elif purpose and form < 0.75:
        text = f"{lead}{prefix}{core}{adverb}. This will {purpose}."
    else:
        text = f"{lead}{prefix}{core}{adverb}."
    text = " ".join(text.split())
    return text[0].upper() + text[1:]
