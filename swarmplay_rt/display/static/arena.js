"use strict";
// The top-down view of the arena: the board and its cells, the pads, each drone with its number
// and state, and the planned path of a drone in flight. World frame, metres: +x right, +y up.
window.SwarmplayArena = (function () {
  const NS = "http://www.w3.org/2000/svg";
  let svg = null;
  let built = false;
  const drones = [];

  function el(name, attrs, parent) {
    const node = document.createElementNS(NS, name);
    Object.keys(attrs).forEach(function (key) { node.setAttribute(key, attrs[key]); });
    if (parent) {
      parent.appendChild(node);
    }
    return node;
  }

  function build(arena, count) {
    svg = document.getElementById("arena-view");
    // The view frames the board and the pads (not the whole geofence): drones stay big.
    const xs = [];
    const ys = [];
    const half = [arena.board_size_m[0] / 2, arena.board_size_m[1] / 2];
    xs.push(arena.board_center_m[0] - half[0], arena.board_center_m[0] + half[0]);
    ys.push(arena.board_center_m[1] - half[1], arena.board_center_m[1] + half[1]);
    arena.pads_m.forEach(function (p) {
      xs.push(p[0] - arena.pad_radius_m, p[0] + arena.pad_radius_m);
      ys.push(p[1] - arena.pad_radius_m, p[1] + arena.pad_radius_m);
    });
    const m = 0.08;
    const x0 = Math.min.apply(null, xs) - m;
    const y1 = Math.max.apply(null, ys) + m;
    svg.setAttribute("viewBox", [x0, -y1, Math.max.apply(null, xs) + m - x0,
      y1 - (Math.min.apply(null, ys) - m)].join(" "));
    svg.setAttribute("preserveAspectRatio", "xMidYMid meet");
    svg.replaceChildren();
    const c = arena.board_center_m;
    const s = arena.board_size_m;
    el("rect", { x: c[0] - s[0] / 2, y: -(c[1] + s[1] / 2), width: s[0], height: s[1], class: "a-board" }, svg);
    arena.cells_m.forEach(function (xy, i) {
      el("rect", { x: xy[0] - 0.15, y: -xy[1] - 0.18, width: 0.3, height: 0.36, class: "a-cell",
        "data-cell": i + 1 }, svg);
      const t = el("text", { x: xy[0] - 0.13, y: -xy[1] - 0.1, class: "a-cellnum" }, svg);
      t.textContent = String(i + 1);
    });
    arena.pads_m.forEach(function (xy) {
      el("circle", { cx: xy[0], cy: -xy[1], r: arena.pad_radius_m, class: "a-pad" }, svg);
    });
    drones.length = 0;
    for (let i = 0; i < count; i += 1) {
      const path = el("polyline", { class: "a-path", points: "" }, svg);
      const g = el("g", { class: "a-drone", "data-drone": i + 1 }, svg);
      el("circle", { cx: 0, cy: 0, r: 0.07 }, g);
      const t = el("text", { x: 0, y: 0.035 }, g);
      t.textContent = String(i + 1);
      drones.push({ g: g, path: path });
    }
    built = true;
  }

  function render(snap) {
    if (!snap.arena) {
      return;
    }
    if (!built || drones.length !== snap.drones.length) {
      build(snap.arena, snap.drones.length);
    }
    snap.drones.forEach(function (d, i) {
      const item = drones[i];
      if (d.position_m && d.position_m[0] !== null) {
        // seen from above, a drone higher up looks bigger: up to 1.6 times at the cruise altitude
        const z = Math.max(0, Math.min(1, (d.position_m[2] || 0) / snap.arena.cruise_altitude_m));
        item.g.style.transform = "translate(" + d.position_m[0] + "px, " + (-d.position_m[1]) + "px) scale(" +
          (1 + 0.6 * z).toFixed(3) + ")";
      }
      item.g.dataset.phase = d.phase;
      item.g.classList.toggle("heading", snap.heading_drone === d.number);
      const points = (d.path_m || []).map(function (p) { return p[0] + "," + (-p[1]); }).join(" ");
      item.path.setAttribute("points", points);
      item.path.classList.toggle("heading", snap.heading_drone === d.number);
    });
    const cells = svg.querySelectorAll(".a-cell");
    cells.forEach(function (cell, i) {
      cell.dataset.value = snap.board[i] === 1 ? "drone" : snap.board[i] === -1 ? "human" : "empty";
      cell.classList.toggle("target", snap.heading_cell === i + 1);
    });
  }

  return { render: render };
})();
