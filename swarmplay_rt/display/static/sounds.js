"use strict";
// Short cue sounds made in the page with the Web Audio API (no audio files).
// Each cue kind has its own little pattern, so visitors learn them: rising = start / your turn,
// three quick beeps = a drone is about to take off, a fanfare = the result, falling = clear the board.
window.SwarmplaySounds = (function () {
  const PATTERNS = {
    start: [[523, 0.12], [659, 0.12], [784, 0.2]],
    your_turn: [[784, 0.12], [1047, 0.22]],
    drone_coming: [[880, 0.08, "square"], [0, 0.06], [880, 0.08, "square"], [0, 0.06], [880, 0.12, "square"]],
    result_win: [[523, 0.12], [659, 0.12], [784, 0.12], [1047, 0.35]],
    result_lose: [[784, 0.15], [659, 0.15], [523, 0.35]],
    result_draw: [[659, 0.15], [659, 0.3]],
    clear_board: [[659, 0.14], [523, 0.24]],
    fix_board: [[220, 0.18, "sawtooth"], [0, 0.08], [220, 0.18, "sawtooth"]],
    out_of_service: [[196, 0.6, "sawtooth"]],
    other: [[660, 0.15]],
  };
  let context = null;
  const counts = { notesScheduled: 0 };

  function audio() {
    if (context === null) {
      const Ctor = window.AudioContext || window.webkitAudioContext;
      if (!Ctor) {
        return null;
      }
      context = new Ctor();
    }
    if (context.state === "suspended") {
      context.resume().catch(function () {});
    }
    return context;
  }

  // Browsers may start audio suspended until a first gesture; any key or touch unlocks it.
  ["click", "keydown", "touchstart"].forEach(function (name) {
    window.addEventListener(name, function () { audio(); }, { passive: true });
  });

  function patternFor(kind, text) {
    if (kind === "result") {
      const words = (text || "").toLowerCase();
      if (words.indexOf("you win") >= 0) {
        return "result_win";
      }
      if (words.indexOf("draw") >= 0) {
        return "result_draw";
      }
      return "result_lose";
    }
    return Object.prototype.hasOwnProperty.call(PATTERNS, kind) ? kind : "other";
  }

  function play(kind, text) {
    const name = patternFor(kind, text);
    const ctx = audio();
    if (ctx !== null) {
      let t = ctx.currentTime + 0.02;
      PATTERNS[name].forEach(function (note) {
        const freq = note[0];
        const duration = note[1];
        if (freq > 0) {
          const osc = ctx.createOscillator();
          const gain = ctx.createGain();
          osc.type = note[2] || "sine";
          osc.frequency.value = freq;
          // short attack and release: no clicks
          gain.gain.setValueAtTime(0.0001, t);
          gain.gain.exponentialRampToValueAtTime(0.3, t + 0.01);
          gain.gain.exponentialRampToValueAtTime(0.0001, t + duration);
          osc.connect(gain).connect(ctx.destination);
          osc.start(t);
          osc.stop(t + duration + 0.02);
          counts.notesScheduled += 1;
        }
        t += duration;
      });
    }
    return name;
  }

  return { play: play, patternFor: patternFor, counts: counts };
})();
