"use strict";
// The operator page: the rig's health at a glance. It only reads: there is nothing to click.
(function () {
  // Crazyflie 2.x single-cell LiPo: about 4.2 V full, 3.7 V nominal; under 3.3 V it must land.
  const BATTERY_LOW_V = 3.3;
  const BATTERY_WARN_V = 3.6;
  const LINK_BAD = 0.5;
  const LINK_WARN = 0.8;
  const MOCAP_STALE_MS = 100; // the loop holds, then lands, a drone whose pose is older
  const MOCAP_WARN_MS = 20;
  const TICK_MS = 10;
  // The camera is read only while the game waits on the board (never while a drone flies), so a
  // frame a few seconds old during a drone's move is expected; in a board watch it is not.
  const WATCH_PHASES = ["attract", "human_turn", "paused", "game_over", "clearing"];
  const FRAME_STALE_MS = 1000;
  const MATCH_WORDS = {
    starting: "starting up",
    attract: "waiting for the first move",
    human_turn: "visitor's turn: watching the board",
    drone_turn: "drones' turn: a drone flies its move",
    paused: "paused: the board needs fixing",
    game_over: "game over: waiting for hands off the board",
    returning: "drones flying home to their pads",
    clearing: "waiting for the O cards to be cleared",
    done: "game finished",
    stopping: "stopping: landing every drone",
    out_of_service: "OUT OF SERVICE",
  };
  const DRONE_WORDS = {
    on_pad: "on its pad",
    waiting: "cleared to fly, about to take off",
    taking_off: "taking off",
    transit: "flying",
    descending: "descending onto its cell",
    landed: "on its cell",
    returning: "flying home",
    holding: "holding in the air",
    landing_in_place: "landing where it is",
    down: "down away from pad and cells",
    fault: "FAULT: motors off",
  };

  function words(table, name) {
    return table[name] !== undefined ? table[name] : String(name).replace(/_/g, " ");
  }

  function byId(id) {
    return document.getElementById(id);
  }

  function setText(id, value) {
    byId(id).textContent = value;
  }

  function num(value, digits, unit) {
    return value === null || value === undefined ? "?" : value.toFixed(digits) + (unit || "");
  }

  function level(node, name) {
    node.dataset.level = name;
    return node;
  }

  function cell(row, value, levelName) {
    const td = document.createElement("td");
    td.textContent = value;
    if (levelName) {
      level(td, levelName);
    }
    row.appendChild(td);
  }

  function batteryLevel(v) {
    if (v === null) return "unknown";
    if (v < BATTERY_LOW_V) return "bad";
    return v < BATTERY_WARN_V ? "warn" : "ok";
  }

  function linkLevel(ok, quality) {
    if (!ok || quality === null || quality < LINK_BAD) return "bad";
    return quality < LINK_WARN ? "warn" : "ok";
  }

  function mocapLevel(age) {
    if (age === null || age > MOCAP_STALE_MS) return "bad";
    return age > MOCAP_WARN_MS ? "warn" : "ok";
  }

  function renderDrones(drones) {
    const body = byId("op-drones");
    const rows = drones.map(function (d) {
      const row = document.createElement("tr");
      row.dataset.drone = String(d.number);
      cell(row, String(d.number));
      cell(row, words(DRONE_WORDS, d.phase), d.phase === "fault" || d.phase === "down" ? "bad" :
        d.phase === "holding" ? "warn" : "");
      cell(row, num(d.battery_v, 2, " V"), batteryLevel(d.battery_v));
      cell(row, d.link_ok ? "ok" : "lost", d.link_ok ? "ok" : "bad");
      cell(row, d.link_quality === null ? "?" : Math.round(d.link_quality * 100) + " %",
        linkLevel(d.link_ok, d.link_quality));
      cell(row, num(d.mocap_age_ms, 0, " ms"), mocapLevel(d.mocap_age_ms));
      cell(row, d.position_m === null ? "-" : d.position_m.map(function (v) { return num(v, 2); }).join(", "));
      return row;
    });
    body.replaceChildren.apply(body, rows);
  }

  function renderLog(id, items, format) {
    const list = byId(id);
    const rows = items.slice().reverse().map(function (item) {
      const li = document.createElement("li");
      li.textContent = format(item);
      return li;
    });
    if (rows.length === 0) {
      const li = document.createElement("li");
      li.className = "none";
      li.textContent = "none";
      rows.push(li);
    }
    list.replaceChildren.apply(list, rows);
  }

  function renderCamera(camera, phase) {
    const hand = byId("op-hand");
    hand.dataset.hand = String(camera.hand_over_board);
    hand.textContent = camera.hand_over_board ? "HAND OVER THE BOARD" : "no hand";
    const grid = byId("op-camera-cells");
    const cells = (camera.cells || new Array(9).fill("unknown")).map(function (value, i) {
      const div = document.createElement("div");
      div.dataset.value = value;
      div.textContent = (i + 1) + " " + value;
      return div;
    });
    grid.replaceChildren.apply(grid, cells);
    const age = byId("op-camera-age");
    if (camera.cells === null) {
      age.textContent = "no reading yet";
      level(age, "unknown");
    } else {
      const watching = WATCH_PHASES.indexOf(phase) >= 0;
      const ms = camera.frame_age_ms;
      const shown = ms === null ? "?" : ms >= 1000 ? (ms / 1000).toFixed(1) + " s" : ms.toFixed(0) + " ms";
      age.textContent = shown + (watching ? " (watching the board)" : " (not read while drones fly)");
      level(age, watching && (ms === null || ms > FRAME_STALE_MS) ? "bad" : "ok");
    }
  }

  function formatRecord(record) {
    return Object.keys(record).map(function (key) {
      const value = record[key];
      return key + " " + (value !== null && typeof value === "object" ? JSON.stringify(value) : String(value));
    }).join(" \u00b7 ");
  }

  function render(snap) {
    setText("op-phase", words(MATCH_WORDS, snap.phase));
    setText("op-turn", snap.turn === "human" ? "visitor" : snap.turn === "drones" ? "drones" : "nobody");
    setText("op-seq", String(snap.seq));
    setText("op-time", (snap.t_ns / 1e9).toFixed(2));
    setText("op-cue", snap.cue_text ? snap.cue_kind + ": " + snap.cue_text : "-");
    setText("op-heading", snap.heading_cell === null ? "-" :
      "drone " + snap.heading_drone + " to cell " + snap.heading_cell +
      (snap.heading_state ? " (" + snap.heading_state.replace("_", " ") + ")" : ""));
    setText("op-first", snap.first_mover || "-");
    setText("op-strategy", snap.strategy || "-");
    const t = snap.tally || {};
    setText("op-tally", "drones " + (t.drones || 0) + ", human " + (t.human || 0) +
      ", draw " + (t.draw || 0) + " of " + (t.games || 0));
    const loop = snap.loop;
    level(byId("op-loop-p50"), loop.p50_ms !== null && loop.p50_ms > TICK_MS / 2 ? "warn" : "ok");
    level(byId("op-loop-p99"), loop.p99_ms !== null && loop.p99_ms > TICK_MS ? "warn" : "ok");
    level(byId("op-loop-max"), loop.max_ms !== null && loop.max_ms > TICK_MS ? "warn" : "ok");
    level(byId("op-loop-overruns"), loop.overruns > 0 ? "warn" : "ok");
    setText("op-loop-p50", num(loop.p50_ms, 2, " ms"));
    setText("op-loop-p99", num(loop.p99_ms, 2, " ms"));
    setText("op-loop-max", num(loop.max_ms, 2, " ms"));
    setText("op-loop-overruns", String(loop.overruns));
    setText("op-loop-ticks", String(loop.ticks));
    renderDrones(snap.drones);
    renderCamera(snap.camera, snap.phase);
    renderLog("op-faults", snap.faults, function (f) { return f; });
    renderLog("op-records", snap.last_records, formatRecord);
  }

  function showStatus(status) {
    const pill = byId("op-connection");
    pill.textContent = status;
    level(pill, status === "live" ? "ok" : status === "polling" ? "warn" : "bad");
  }

  window.SwarmplayLive.connect(render, showStatus);
})();
