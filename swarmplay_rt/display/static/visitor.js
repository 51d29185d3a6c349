"use strict";
// The visitor page: the board as the swarm believes it, whose turn it is, the cue, the tally.
(function () {
  const state = { cuesPlayed: 0, lastSound: null, lastCueSeq: null, bootId: null, seq: null };
  window.swarmplayDisplay = state;

  const MARKS = { "1": "X", "-1": "O", "0": "" };
  const VALUES = { "1": "drone", "-1": "human", "0": "empty" };
  const TURNS = { human: "Your turn", drones: "Drones' turn", none: "" };

  const cells = [];
  for (let i = 1; i <= 9; i += 1) {
    cells.push(document.querySelector('[data-cell="' + i + '"]'));
  }

  function text(id, value) {
    const node = document.getElementById(id);
    if (node.textContent !== value) {
      node.textContent = value;
    }
  }

  function render(snap, how) {
    snap.board.forEach(function (value, i) {
      const cell = cells[i];
      const heading = snap.heading_cell === i + 1;
      cell.dataset.value = VALUES[String(value)];
      cell.classList.toggle("heading", heading);
      cell.querySelector(".mark").textContent = MARKS[String(value)];
      cell.querySelector(".heading-label").textContent =
        heading && snap.heading_drone !== null ? "Drone " + snap.heading_drone : "";
    });
    text("turn", TURNS[snap.turn] !== undefined ? TURNS[snap.turn] : "");
    document.body.dataset.turn = snap.turn;
    document.body.dataset.phase = snap.phase;
    text("cue-text", snap.cue_text || "");
    document.getElementById("cue").dataset.kind = snap.cue_kind || "";
    const tally = snap.tally || {};
    text("tally-drones", String(tally.drones || 0));
    text("tally-human", String(tally.human || 0));
    text("tally-draw", String(tally.draw || 0));
    text("tally-games", String(tally.games || 0));

    // One sound per cue: cue_seq grows once per cue; a page that just opened stays quiet
    // about the cue that was already showing, a page that saw the process restart does not.
    const fresh = how.rebooted || (state.lastCueSeq !== null && snap.cue_seq !== state.lastCueSeq);
    if (!how.first && fresh && snap.cue_kind) {
      state.lastSound = window.SwarmplaySounds.play(snap.cue_kind, snap.cue_text);
      state.cuesPlayed += 1;
      document.body.dataset.cuesPlayed = String(state.cuesPlayed);
    }
    state.lastCueSeq = snap.cue_seq;
    state.bootId = snap.boot_id;
    state.seq = snap.seq;
  }

  function showStatus(status) {
    document.getElementById("connection").hidden = status !== "reconnecting";
  }

  document.body.dataset.cuesPlayed = "0";
  window.SwarmplayLive.connect(render, showStatus);
})();
