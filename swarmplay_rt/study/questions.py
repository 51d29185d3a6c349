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


UI_TEXT: dict[str, dict[str, str]] = {
    "en": {
        "title": "SwarmPlay: how was your game?",
        "waiting_title": "SwarmPlay",
        "waiting": "After your game, seven short questions appear here.",
        "form_title": "How was your game?",
        "form_lead": "Tap one answer per question, 1 to 5. Every question may be skipped.",
        "experience_label": "Drones",
        "experience_question": "How often have you been around drones before?",
        "age_label": "Age",
        "age_question": "Your age band",
        "optional": "(optional)",
        "not_stored": "(optional, not stored)",
        "send": "Send my answers",
        "thanks_title": "Thank you!",
        "thanks": "Your answers are stored. Enjoy the exhibition.",
        "none_answered": "Please answer at least one question.",
        "sent_already": "These answers were sent already, thank you.",
        "send_failed": "The answers could not be sent; please try again.",
    },
    "de": {
        "title": "SwarmPlay: wie war dein Spiel?",
        "waiting_title": "SwarmPlay",
        "waiting": "Nach deinem Spiel erscheinen hier sieben kurze Fragen.",
        "form_title": "Wie war dein Spiel?",
        "form_lead": "Tippe je Frage eine Antwort, 1 bis 5. Jede Frage darf leer bleiben.",
        "experience_label": "Drohnen",
        "experience_question": "Wie oft warst du schon in der N\u00e4he von Drohnen?",
        "age_label": "Alter",
        "age_question": "Deine Altersgruppe",
        "optional": "(freiwillig)",
        "not_stored": "(freiwillig, wird nicht gespeichert)",
        "send": "Antworten senden",
        "thanks_title": "Danke!",
        "thanks": "Deine Antworten sind gespeichert. Viel Spa\u00df in der Ausstellung.",
        "none_answered": "Bitte beantworte mindestens eine Frage.",
        "sent_already": "Diese Antworten wurden schon gesendet, danke.",
        "send_failed": "Die Antworten konnten nicht gesendet werden; bitte noch einmal versuchen.",
    },
}
"""The page's own texts in each language the display speaks (`display.messages`)."""

TRANSLATIONS: dict[str, dict[str, tuple[str, str, str, str]]] = {
    # Our German rendering of the paper's English questions (label, question, anchor 1, anchor 5);
    # the paper's wording is the English one above.
    "de": {
        "excitement": (
            "Begeisterung",
            "Wie hat dir das Spiel gefallen? W\u00fcrdest du es wieder spielen?",
            "Nie wieder",
            "Auf jeden Fall",
        ),
        "engagement": (
            "Aufmerksamkeit",
            "Wie sehr hat das Spiel deine Aufmerksamkeit gefesselt?",
            "Konnte mich nicht konzentrieren",
            "Habe das Spiel genossen",
        ),
        "latency": (
            "Reaktionszeit",
            "Wie angemessen fandest du die Reaktionszeit der Drohnen?",
            "Unertr\u00e4glich",
            "Keine Verz\u00f6gerung bemerkt",
        ),
        "challenge": (
            "Herausforderung",
            "Wie herausfordernd fandest du das Spiel?",
            "Zu leicht",
            "Wirklich herausfordernd",
        ),
        "tiredness": (
            "M\u00fcdigkeit",
            "Warst du nach einem Spiel m\u00fcde?",
            "Nicht m\u00fcde",
            "Ersch\u00f6pft",
        ),
        "stress": (
            "Stressfaktor",
            "Hast du dich sicher gef\u00fchlt, im selben Raum mit Drohnen zu spielen?",
            "Entspannt",
            "Sehr stressig",
        ),
        "turing": (
            "Turing-Test",
            "Hattest du den Eindruck, gegen eine Person zu spielen?",
            "V\u00f6llig k\u00fcnstlich",
            "Wie gegen einen Menschen",
        ),
    },
}

EXPERIENCE_TRANSLATIONS = {
    "de": {"never": "Nie", "several": "Einige Male", "regular": "Regelm\u00e4\u00dfig"}
}
AGE_TRANSLATIONS = {"de": {"under 18": "unter 18"}}
LANGUAGES: tuple[str, ...] = tuple(UI_TEXT)


def page_text(language: str = "en") -> dict[str, object]:
    """Everything the survey page shows, in one language: the questions (the paper's English, or
    a translation), the experience and age choices, and the page's own texts. Unknown: English."""
    lang = language if language in UI_TEXT else "en"
    translated = TRANSLATIONS.get(lang, {})
    questions = []
    for q in QUESTIONS:
        label, text, low, high = translated.get(q.key, (q.label, q.text, q.low, q.high))
        questions.append({"key": q.key, "label": label, "text": text, "low": low, "high": high})
    experience = EXPERIENCE_TRANSLATIONS.get(lang, EXPERIENCE_LABELS)
    ages = AGE_TRANSLATIONS.get(lang, {})
    return {
        "language": lang,
        "questions": questions,
        "experience": [{"key": k, "label": experience[k]} for k in EXPERIENCE],
        "age_bands": [{"key": a, "label": ages.get(a, a)} for a in AGE_BANDS],
        "ui": UI_TEXT[lang],
    }
