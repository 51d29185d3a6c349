"""The questionnaire of the paper's user study: seven metrics on a 5-point Likert scale.

Wording and anchors are those of the paper's "Procedure" section (the list of post-game questions),
word for word; 1 is the first anchor, 5 the second. The order is the paper's.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Question:
    key: str  # the key in a survey record's "answers"
    label: str  # the metric's name in the paper
    text: str  # the question, as the paper asks it
    low: str  # the anchor of answer 1
    high: str  # the anchor of answer 5


QUESTIONS: tuple[Question, ...] = (
    Question(
        "excitement",
        "Excitement",
        "How did you enjoy playing the game? Would you play it again?",
        "Never again",
        "Definitely",
    ),
    Question(
        "engagement",
        "Engagement",
        "To what extent did the game hold your attention?",
        "Couldn't concentrate",
        "Enjoyed the game",
    ),
    Question(
        "latency",
        "Latency",
        "How appropriate did you find the responding time of the drones?",
        "Unbearable",
        "Unnoticeable delay",
    ),
    Question(
        "challenge",
        "Challenge",
        "To what extent did you find the game challenging?",
        "Too easy",
        "Really challenging",
    ),
    Question(
        "tiredness",
        "Tiredness",
        "Did you feel tired after playing one game?",
        "Not tired",
        "Exhausted",
    ),
    Question(
        "stress",
        "Stress factor",
        "Did you feel confident playing in the same space with drones?",
        "Relaxed",
        "Really stressful",
    ),
    Question(
        "turing",
        "Turing test",
        "Did you consider your opponent being a person?",
        "Completely artificial",
        "It feels like playing with a human",
    ),
)

METRICS: tuple[str, ...] = tuple(q.key for q in QUESTIONS)
LABELS: dict[str, str] = {q.key: q.label for q in QUESTIONS}
SCALE = (1, 2, 3, 4, 5)

EXPERIENCE = ("never", "several", "regular")
"""Experience with drones, as the paper groups its participants: never, several times, regularly."""
EXPERIENCE_LABELS = {"never": "Never", "several": "Several times", "regular": "Regularly"}

AGE_BANDS = ("under 18", "18-24", "25-34", "35-44", "45-54", "55-64", "65+")
"""Optional on the page. Not part of the survey record format, so it is asked but never stored."""


def page_text(language: str = "en") -> dict[str, object]:
    """The page's questions and labels in one language (the display speaks English today)."""
    return {
        "language": language,
        "questions": [
            {"key": q.key, "label": q.label, "text": q.text, "low": q.low, "high": q.high} for q in QUESTIONS
        ],
        "experience": [{"key": k, "label": EXPERIENCE_LABELS[k]} for k in EXPERIENCE],
    }
