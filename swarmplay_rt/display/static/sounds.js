"use strict";
// Short cue sounds made in the page with the Web Audio API (no audio files).
// Each cue has its own little pattern, so visitors learn them: rising = start / your turn,
// three quick beeps = a drone is about to take off, a fanfare = the result, falling = clear the board.
// Browsers may keep audio suspended until a first touch: `blocked()` says so (the page shows a hint).
window.SwarmplaySounds = (function () {
  const PATTERNS = {
    start: [[523, 0.12], [659, 0.12], [784, 0.2]],
    your_turn: [[784, 0.12], [1047, 0.22]],
    drone_coming: [[880, 0.08, "square"], [0, 0.06], [880, 0.08, "square"], [0, 0.06], [880, 0.12, "square"]],
    coming_withdrawn: [], // the warning taken back: the page shows the turn again, nothing sounds
    result_win: [[523, 0.12], [659, 0.12], [784, 0.12], [1047, 0.35]],
    result_lose: [[784, 0.15], [659, 0.15], [523, 0.35]],
    result_draw: [[659, 0.15], [659, 0.3]],
    clear_board: [[659, 0.14], [523, 0.24]],
    fix_board: [[220, 0.18, "sawtooth"], [0, 0.08], [220, 0.18, "sawtooth"]],
    out_of_service: [[196, 0.6, "sawtooth"]],
    other: [[660, 0.15]],
  };
  let context = null;
  let master = null;
  let analyser = null;
  const listeners = [];

  function audio() {
    if (context === null) {
      const Ctor = window.AudioContext || window.webkitAudioContext;
      if (!Ctor) {
        return null;
      }
      context = new Ctor();
      master = context.createGain();
      analyser = context.createAnalyser();
      analyser.fftSize = 2048;
      master.connect(analyser);
      analyser.connect(context.destination);
      context.addEventListener("statechange", function () {
        listeners.forEach(function (fn) { fn(context.state); });
      });
    }
    if (context.state === "suspended") {
      context.resume().catch(function () {});
    }
    return context;
  }

  ["click", "keydown", "touchstart", "pointerdown"].forEach(function (name) {
    window.addEventListener(name, function () { audio(); }, { passive: true });
  });

  function patternFor(kind, outcome) {
    if (kind === "result") {
      if (outcome === "human") {
        return "result_win";
      }
      return outcome === "draw" ? "result_draw" : "result_lose";
    }
    return Object.prototype.hasOwnProperty.call(PATTERNS, kind) ? kind : "other";
  }

  function play(kind, outcome) {
    const name = patternFor(kind, outcome);
    const ctx = audio();
    if (ctx !== null && ctx.state === "running") {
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
          osc.connect(gain).connect(master);
          osc.start(t);
          osc.stop(t + duration + 0.02);
        }
        t += duration;
      });
    }
    return name;
  }

  // The loudest sample now going out (0..1): what a test listens to, with the context running.
  function level() {
    if (analyser === null) {
      return 0;
    }
    const samples = new Float32Array(analyser.fftSize);
    analyser.getFloatTimeDomainData(samples);
    let peak = 0;
    for (let i = 0; i < samples.length; i += 1) {
      peak = Math.max(peak, Math.abs(samples[i]));
    }
    return peak;
  }

  function blocked() {
    const ctx = audio();
    return ctx === null || ctx.state !== "running";
  }

  function onStateChange(fn) {
    listeners.push(fn);
  }

  audio();
  return { play: play, patternFor: patternFor, level: level, blocked: blocked, onStateChange: onStateChange,
    state: function () { return context === null ? "none" : context.state; } };
})();
