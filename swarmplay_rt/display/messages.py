"""Every text the visitor page shows, in each language it speaks (`--lang` on demo and kiosk).

The page gets one language's catalogue as `/static/messages.js` and builds every sentence from a
key and the snapshot's numbers (`{drone}`, `{cell}`, ...), never from the loop's English cue
texts. A test keeps the catalogues complete: every key in every language, the same placeholders.
"""

from __future__ import annotations

import json

from swarmplay_rt.errors import InputError

DEFAULT_LANGUAGE = "en"

MESSAGES: dict[str, dict[str, str]] = {
    "en": {
        "page_title": "SwarmPlay: the drones play tic-tac-toe",
        "legend_drones": "drones",
        "legend_you": "you",
        "tally_drones": "Drones",
        "tally_human": "You",
        "tally_draw": "Draws",
        "tally_games": "Games",
        "turn_human": "Your turn",
        "turn_drones": "The drones' turn",
        "turn_fix": "Board check",
        "turn_over": "Game over",
        "turn_wait": "Please wait",
        "cue_start": "Place an O card on any cell to start",
        "cue_start_drones": "The drones start this game",
        "cue_your_turn": "Place an O card on a free cell",
        "cue_coming": "Drone {drone} is coming to cell {cell}",
        "cue_taking_off": "Drone {drone} is taking off for cell {cell}",
        "cue_flying": "Drone {drone} is flying to cell {cell}",
        "cue_landing": "Drone {drone} is landing on cell {cell}",
        "cue_holding": "Drone {drone} waits: hands off the board, please",
        "result_human": "You win!",
        "result_drones": "The drones win",
        "result_draw": "Draw",
        "result_abandoned": "Game over: the drones go home",
        "cue_clear_board": "Please take the O cards off the board",
        "cue_fix_board": "Please fix the board",
        "cue_fix_cells": "Please fix the board: check cell {cells}",
        "cue_out_of_service": "Out of service: please ask the staff",
        "reason_win": "Cell {cell} wins",
        "reason_block": "Cell {cell} blocks your {line}",
        "reason_opening": "Cell {cell}: the best opening",
        "reason_best": "Cell {cell}: the strongest move",
        "line_row": "row",
        "line_column": "column",
        "line_diagonal": "diagonal",
        "heading_label": "Drone {drone}",
        "tap_for_sound": "Tap the screen for sound",
        "reconnecting": "Reconnecting\u2026",
        "arena_label": "The arena from above",
        "scores_label": "How the drones rate each free cell",
        "attract_title": "Play tic-tac-toe against a drone swarm",
        "attract_step_1": "Put an O card on a cell",
        "attract_step_2": "A drone flies to its cell",
        "attract_step_3": "Three in a row wins",
        "attract_tally": "So far: drones {drones}, visitors {human}, draws {draw}",
    },
    "de": {
        "page_title": "SwarmPlay: die Drohnen spielen Tic-Tac-Toe",
        "legend_drones": "Drohnen",
        "legend_you": "du",
        "tally_drones": "Drohnen",
        "tally_human": "Du",
        "tally_draw": "Remis",
        "tally_games": "Spiele",
        "turn_human": "Du bist dran",
        "turn_drones": "Die Drohnen sind dran",
        "turn_fix": "Spielfeld pr\u00fcfen",
        "turn_over": "Spiel vorbei",
        "turn_wait": "Bitte warten",
        "cue_start": "Leg eine O-Karte auf ein Feld, um zu beginnen",
        "cue_start_drones": "Die Drohnen beginnen dieses Spiel",
        "cue_your_turn": "Leg eine O-Karte auf ein freies Feld",
        "cue_coming": "Drohne {drone} kommt zu Feld {cell}",
        "cue_taking_off": "Drohne {drone} startet zu Feld {cell}",
        "cue_flying": "Drohne {drone} fliegt zu Feld {cell}",
        "cue_landing": "Drohne {drone} landet auf Feld {cell}",
        "cue_holding": "Drohne {drone} wartet: bitte H\u00e4nde weg vom Spielfeld",
        "result_human": "Du gewinnst!",
        "result_drones": "Die Drohnen gewinnen",
        "result_draw": "Unentschieden",
        "result_abandoned": "Spiel vorbei: die Drohnen fliegen heim",
        "cue_clear_board": "Bitte nimm die O-Karten vom Spielfeld",
        "cue_fix_board": "Bitte das Spielfeld richtigstellen",
        "cue_fix_cells": "Bitte das Spielfeld richtigstellen: Feld {cells} pr\u00fcfen",
        "cue_out_of_service": "Au\u00dfer Betrieb: bitte das Personal fragen",
        "reason_win": "Feld {cell} gewinnt",
        "reason_block": "Feld {cell} blockiert deine {line}",
        "reason_opening": "Feld {cell}: die beste Er\u00f6ffnung",
        "reason_best": "Feld {cell}: der st\u00e4rkste Zug",
        "line_row": "Reihe",
        "line_column": "Spalte",
        "line_diagonal": "Diagonale",
        "heading_label": "Drohne {drone}",
        "tap_for_sound": "Tippe auf den Bildschirm f\u00fcr Ton",
        "reconnecting": "Verbinde neu\u2026",
        "arena_label": "Die Arena von oben",
        "scores_label": "Wie die Drohnen jedes freie Feld bewerten",
        "attract_title": "Spiel Tic-Tac-Toe gegen einen Drohnenschwarm",
        "attract_step_1": "Leg eine O-Karte auf ein Feld",
        "attract_step_2": "Eine Drohne fliegt auf ihr Feld",
        "attract_step_3": "Drei in einer Reihe gewinnen",
        "attract_tally": "Bisher: Drohnen {drones}, Besucher {human}, Remis {draw}",
    },
}

LANGUAGES: tuple[str, ...] = tuple(MESSAGES)


def check_language(lang: str) -> str:
    """`lang` if the page speaks it; InputError naming the choices otherwise."""
    if lang not in MESSAGES:
        raise InputError(f"--lang must be one of {', '.join(LANGUAGES)}, got {lang!r}")
    return lang


def messages_script(lang: str) -> str:
    """The script that gives the page its catalogue: `window.SwarmplayMessages = {...}`."""
    catalogue = {"lang": check_language(lang), "messages": MESSAGES[lang]}
    return "window.SwarmplayMessages = " + json.dumps(catalogue, ensure_ascii=True, sort_keys=True) + ";\n"
