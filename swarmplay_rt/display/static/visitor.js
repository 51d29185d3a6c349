"use strict";
// The visitor page: the board as the swarm believes it, whose turn it is, what happens now, why
// the drones chose their cell, the arena from above and the tally. Every text comes from the
// message catalogue (messages.js, the language chosen with --lang); none from the loop's cue texts.
(function () {
  const CATALOGUE = window.SwarmplayMessages || { lang: "en", messages: {} };
  const M = CATALOGUE.messages;
  const state = { cuesPlayed: 0, lastSound: null, lastCueSeq: null, bootId: null, seq: null, log: [] };
  window.swarmplayDisplay = state;
  document.documentElement.lang = CATALOGUE.lang;

  const MARKS = { "1": "X", "-1": "O", "0": "" };
  const VALUES = { "1": "drone", "-1": "human", "0": "empty" };
  const HEADING_CUES = { coming: "cue_coming", taking_off: "cue_taking_off", flying: "cue_flying",
    landing: "cue_landing", holding: "cue_holding" };
  const RESULTS = { human: "result_human", drones: "result_drones", draw: "result_draw" };
  const DECIDED = ["game_over", "returning", "clearing", "done"];
  const LOG_MAX = 2000;

  function msg(key, values) {
    const template = M[key] !== undefined ? M[key] : key;
    return template.replace(/\{(\w+)\}/g, function (_, name) {
      return values && values[name] !== undefined && values[name] !== null ? String(values[name]) : "";
    });
  }

  document.title = msg("page_title");
  document.querySelectorAll("[data-msg]").forEach(function (node) {
    node.textContent = msg(node.dataset.msg);
  });
  document.getElementById("board").setAttribute("aria-label", msg("page_title"));
  document.getElementById("arena-view").setAttribute("aria-label", msg("arena_label"));

  const cells = [];
  for (let i = 1; i <= 9; i += 1) {
    cells.push(document.querySelector('[data-cell="' + i + '"]'));
  }

  function text(id, value) {
    const node = document.getElementById(id);
    if (node.textContent !== value) {
      node.textContent = value;
      return true;
    }
    return false;
  }

  // Shrink a text until it fits its own box (never below 30 % of the style sheet's size).
  function fit(node) {
    node.style.fontSize = "";
    const full = parseFloat(getComputedStyle(node).fontSize);
    let size = full;
    while ((node.scrollHeight > node.clientHeight + 1 || node.scrollWidth > node.clientWidth + 1) &&
           size > full * 0.3) {
      size *= 0.92;
      node.style.fontSize = size + "px";
    }
  }

  function fitAll() {
    document.querySelectorAll(".fit").forEach(fit);
  }

  function decided(snap) {
    return snap.outcome !== null && snap.outcome !== undefined && DECIDED.indexOf(snap.phase) >= 0;
  }

  function heading(snap) {
    if (snap.phase === "paused") return msg("turn_fix");
    if (decided(snap)) {
      // the result stands in the cue box first; once the cards are to be cleared it moves up here
      return snap.cue_kind === "clear_board" && RESULTS[snap.outcome] ? msg(RESULTS[snap.outcome]) : msg("turn_over");
    }
    if (snap.phase === "out_of_service") return msg("turn_wait");
    if (snap.turn === "human") return msg("turn_human");
    if (snap.turn === "drones") return msg("turn_drones");
    if (snap.phase === "attract" && snap.first_mover === "drones") return msg("turn_wait");
    return "";
  }

  function cueText(snap) {
    if (snap.phase === "out_of_service" || snap.cue_kind === "out_of_service") return msg("cue_out_of_service");
    if (snap.phase === "paused" || (snap.cue_kind === "fix_board" && snap.turn !== "drones")) {
      return snap.fix_cells && snap.fix_cells.length
        ? msg("cue_fix_cells", { cells: snap.fix_cells.join(", ") }) : msg("cue_fix_board");
    }
    if (decided(snap)) {
      if (snap.cue_kind === "clear_board") return msg("cue_clear_board");
      return RESULTS[snap.outcome] ? msg(RESULTS[snap.outcome]) : msg("result_abandoned");
    }
    if (snap.heading_cell !== null && snap.heading_state) {
      return msg(HEADING_CUES[snap.heading_state], { drone: snap.heading_drone, cell: snap.heading_cell });
    }
    if (snap.turn === "human") return snap.phase === "attract" ? msg("cue_start") : msg("cue_your_turn");
    if (snap.phase === "attract") return snap.first_mover === "drones" ? msg("cue_start_drones") : msg("cue_start");
    return "";
  }

  function reasonText(snap) {
    const r = snap.move_reason;
    if (!r || snap.turn !== "drones") return "";
    if (r.kind === "block") return msg("reason_block", { cell: r.cell, line: msg("line_" + r.line_kind) });
    return msg("reason_" + r.kind, { cell: r.cell });
  }

  function heat(snap) {
    const scores = snap.turn === "drones" ? snap.move_scores : null;
    const free = scores ? scores.filter(function (v) { return v !== null; }) : [];
    const lo = Math.min.apply(null, free);
    const hi = Math.max.apply(null, free);
    cells.forEach(function (cell, i) {
      const v = scores ? scores[i] : null;
      if (v === null || v === undefined) {
        delete cell.dataset.heat;
        cell.style.removeProperty("--heat");
      } else {
        const h = hi > lo ? (v - lo) / (hi - lo) : 1;
        cell.dataset.heat = h.toFixed(2);
        cell.style.setProperty("--heat", h.toFixed(3));
      }
    });
  }

  function winLine(snap) {
    const svg = document.getElementById("win-line");
    const line = decided(snap) ? snap.winning_line : null;
    svg.classList.toggle("shown", !!line);
    svg.dataset.outcome = snap.outcome || "";
    if (line) {
      const a = line[0] - 1;
      const c = line[2] - 1;
      const stroke = document.getElementById("win-line-stroke");
      stroke.setAttribute("x1", String((a % 3) + 0.5));
      stroke.setAttribute("y1", String(Math.floor(a / 3) + 0.5));
      stroke.setAttribute("x2", String((c % 3) + 0.5));
      stroke.setAttribute("y2", String(Math.floor(c / 3) + 0.5));
    }
    cells.forEach(function (cell, i) {
      cell.classList.toggle("win", !!line && line.indexOf(i + 1) >= 0);
    });
  }

  function render(snap, how) {
    const fix = snap.phase === "paused" ? snap.fix_cells || [] : [];
    snap.board.forEach(function (value, i) {
      const cell = cells[i];
      const target = snap.heading_cell === i + 1;
      cell.dataset.value = VALUES[String(value)];
      cell.classList.toggle("heading", target);
      cell.classList.toggle("fix", fix.indexOf(i + 1) >= 0);
      cell.querySelector(".mark").textContent = MARKS[String(value)];
      cell.querySelector(".heading-label").textContent =
        target && snap.heading_drone !== null ? msg("heading_label", { drone: snap.heading_drone }) : "";
    });
    heat(snap);
    winLine(snap);
    const body = document.body;
    body.dataset.turn = snap.turn;
    body.dataset.phase = snap.phase;
    body.dataset.outcome = decided(snap) ? snap.outcome : "";
    body.dataset.headingState = snap.heading_state || "";
    const empty = snap.board.every(function (v) { return v === 0; });
    const attract = snap.seq < 0 || (snap.phase === "attract" && empty && snap.turn !== "drones");
    body.dataset.attract = String(attract);
    const cue = cueText(snap);
    if (text("turn", heading(snap))) fit(document.getElementById("turn"));
    if (text("cue-text", cue)) fit(document.getElementById("cue-text"));
    text("reason", reasonText(snap));
    text("attract-cue", cue);
    const box = document.getElementById("cue");
    box.dataset.kind = snap.cue_kind || "";
    box.dataset.outcome = decided(snap) && snap.cue_kind !== "clear_board" ? snap.outcome : "";
    box.classList.toggle("empty", cue === "");
    const tally = snap.tally || {};
    ["drones", "human", "draw", "games"].forEach(function (key) {
      if (text("tally-" + key, String(tally[key] || 0))) fit(document.getElementById("tally-" + key));
    });
    text("attract-tally", msg("attract_tally", tally));
    window.SwarmplayArena.render(snap);

    // One sound per cue: cue_seq grows once per cue; a page that just opened stays quiet
    // about the cue that was already showing, a page that saw the process restart does not.
    const fresh = how.rebooted || (state.lastCueSeq !== null && snap.cue_seq !== state.lastCueSeq);
    if (!how.first && fresh && snap.cue_kind) {
      state.lastSound = window.SwarmplaySounds.play(snap.cue_kind, snap.outcome);
      state.cuesPlayed += 1;
      body.dataset.cuesPlayed = String(state.cuesPlayed);
    }
    state.lastCueSeq = snap.cue_seq;
    state.bootId = snap.boot_id;
    state.seq = snap.seq;
    if (state.log.length < LOG_MAX) {
      state.log.push({ seq: snap.seq, t_ns: snap.t_ns, turn: heading(snap), cue: cue, cue_kind: snap.cue_kind,
        heading_state: snap.heading_state, heading_cell: snap.heading_cell, outcome: body.dataset.outcome,
        tally: [tally.drones || 0, tally.human || 0, tally.draw || 0, tally.games || 0],
        marks: snap.board.filter(function (v) { return v !== 0; }).length });
    }
  }

  function showStatus(status) {
    const node = document.getElementById("connection");
    node.textContent = msg("reconnecting");
    node.hidden = status !== "reconnecting";
  }

  function showSoundHint() {
    const hint = document.getElementById("sound-hint");
    hint.textContent = msg("tap_for_sound");
    hint.hidden = !window.SwarmplaySounds.blocked();
    document.body.dataset.sound = hint.hidden ? "on" : "blocked";
  }
  window.SwarmplaySounds.onStateChange(showSoundHint);
  setTimeout(showSoundHint, 300); // the context reports "running" a moment after it is made

  window.addEventListener("resize", fitAll);
  fitAll();
  document.body.dataset.cuesPlayed = "0";
  window.SwarmplayLive.connect(render, showStatus);
})();
