"use strict";
// The survey page: waits for the kiosk to open a survey after a game, shows the paper's seven
// questions (their wording comes from the server, the one place it is written), posts the answers
// once with the survey's one-time token, thanks, and goes back to waiting.
(function () {
  const POLL_MS = 2000;
  const THANKS_MS = 8000;
  let token = null; // the token of the survey on screen
  let done = null; // the token last answered here: never shown again
  let built = false;
  const picked = {}; // question key -> 1..5
  const extra = { experience: null, age_band: null };

  function byId(id) {
    return document.getElementById(id);
  }

  function show(view) {
    document.body.dataset.view = view;
  }

  function choiceButton(text, value, group, onPick) {
    const button = document.createElement("button");
    button.type = "button";
    button.textContent = text;
    button.dataset.value = String(value);
    button.setAttribute("aria-pressed", "false");
    button.addEventListener("click", function () {
      const again = button.getAttribute("aria-pressed") === "true"; // a second tap clears it
      group.querySelectorAll("button").forEach(function (b) {
        b.setAttribute("aria-pressed", "false");
      });
      if (!again) button.setAttribute("aria-pressed", "true");
      onPick(again ? null : value);
    });
    return button;
  }

  let ui = {}; // the page's texts in the kiosk's language

  function build(info) {
    ui = info.ui || {};
    document.documentElement.lang = info.language || "en";
    if (ui.title) document.title = ui.title;
    document.querySelectorAll("[data-text]").forEach(function (node) {
      const text = ui[node.dataset.text];
      if (text) node.textContent = text;
    });
    const holder = byId("questions");
    info.questions.forEach(function (q) {
      const box = document.createElement("fieldset");
      box.className = "question";
      box.dataset.key = q.key;
      const legend = document.createElement("legend");
      const label = document.createElement("b");
      label.textContent = q.label;
      legend.appendChild(label);
      legend.appendChild(document.createTextNode(q.text));
      box.appendChild(legend);
      const choices = document.createElement("div");
      choices.className = "choices";
      for (let v = 1; v <= 5; v += 1) {
        choices.appendChild(
          choiceButton(String(v), v, choices, function (value) {
            if (value === null) delete picked[q.key];
            else picked[q.key] = value;
          })
        );
      }
      box.appendChild(choices);
      const anchors = document.createElement("div");
      anchors.className = "anchors";
      [q.low, q.high].forEach(function (text, i) {
        const span = document.createElement("span");
        span.textContent = (i === 0 ? "1: " : "5: ") + text;
        anchors.appendChild(span);
      });
      box.appendChild(anchors);
      holder.appendChild(box);
    });
    const experience = byId("experience-choices");
    info.experience.forEach(function (e) {
      experience.appendChild(
        choiceButton(e.label, e.key, experience, function (value) {
          extra.experience = value;
        })
      );
    });
    const age = byId("age-choices");
    info.age_bands.forEach(function (band) {
      age.appendChild(
        choiceButton(band.label, band.key, age, function (value) {
          extra.age_band = value;
        })
      );
    });
    built = true;
  }

  function reset() {
    Object.keys(picked).forEach(function (k) {
      delete picked[k];
    });
    extra.experience = null;
    extra.age_band = null;
    document.querySelectorAll(".choices button").forEach(function (b) {
      b.setAttribute("aria-pressed", "false");
    });
    byId("error").hidden = true;
    byId("submit").disabled = false;
  }

  function poll() {
    if (document.body.dataset.view === "thanks") return;
    fetch("/api/survey", { cache: "no-store" })
      .then(function (r) {
        return r.ok ? r.json() : null;
      })
      .then(function (info) {
        if (!info) return;
        if (!built) build(info);
        if (info.open && info.token !== done) {
          if (info.token !== token) {
            token = info.token;
            reset();
            window.scrollTo(0, 0);
          }
          show("form");
        } else if (document.body.dataset.view === "form") {
          token = null;
          show("waiting"); // the survey closed (the next player's game ended first)
        }
      })
      .catch(function () {});
  }

  function fail(text) {
    const error = byId("error");
    error.textContent = text;
    error.hidden = false;
    byId("submit").disabled = false;
  }

  byId("form").addEventListener("submit", function (event) {
    event.preventDefault();
    if (Object.keys(picked).length === 0) {
      fail(ui.none_answered || "Please answer at least one question.");
      return;
    }
    byId("submit").disabled = true;
    const body = { token: token, answers: picked, experience: extra.experience, age_band: extra.age_band };
    fetch("/api/survey", {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify(body),
    })
      .then(function (r) {
        if (r.ok) {
          done = token;
          token = null;
          show("thanks");
          window.setTimeout(function () {
            show("waiting");
            poll();
          }, THANKS_MS);
        } else if (r.status === 409) {
          done = token;
          fail(ui.sent_already || "These answers were sent already, thank you.");
          window.setTimeout(function () { show("waiting"); }, THANKS_MS);
        } else {
          fail(ui.send_failed || "The answers could not be sent; please try again.");
        }
      })
      .catch(function () {
        fail(ui.send_failed || "The answers could not be sent; please try again.");
      });
  });

  poll();
  window.setInterval(poll, POLL_MS);
})();
