"use strict";
// The operator page's study panel: participants per group and surveys answered, from /api/study.
// Shown only when the kiosk runs a study (--study); read-only like the rest of the page.
(function () {
  const POLL_MS = 3000;

  function row(table, name, value) {
    const tr = document.createElement("tr");
    const th = document.createElement("th");
    const td = document.createElement("td");
    th.textContent = name;
    td.textContent = value;
    tr.appendChild(th);
    tr.appendChild(td);
    table.appendChild(tr);
  }

  function show(info) {
    const panel = document.getElementById("panel-study");
    if (!info || !info.study) {
      panel.hidden = true;
      return;
    }
    const table = document.getElementById("op-study");
    table.textContent = "";
    Object.keys(info.study.groups).forEach(function (group) {
      row(table, "Group " + group.toUpperCase(), String(info.study.groups[group]) + " participant(s)");
    });
    row(table, "Participant now", info.study.participant === null ? "-" : String(info.study.participant));
    row(table, "Games each", String(info.study.matches));
    row(table, "Surveys answered", String(info.surveys_submitted));
    panel.hidden = false;
  }

  function poll() {
    fetch("/api/study", { cache: "no-store" })
      .then(function (r) {
        return r.ok ? r.json() : null;
      })
      .then(show)
      .catch(function () {});
  }

  poll();
  window.setInterval(poll, POLL_MS);
})();
