"use strict";
// The live snapshot feed shared by both pages: server-sent events first, polling as a fallback,
// and recovery across a restart of the kiosk process (a new boot_id resets the sequence check).
window.SwarmplayLive = (function () {
  const POLL_MS = 1000;
  const STALE_MS = 5000;
  const STREAM_RETRY_MS = 10000;

  function connect(onSnapshot, onStatus) {
    let bootId = null;
    let lastSeq = -Infinity;
    let stream = null;
    let streamOpen = false;
    let pollTimer = null;
    let lastHeard = 0;
    let status = "";

    function setStatus(next) {
      if (next !== status) {
        status = next;
        document.body.dataset.connection = next;
        onStatus(next);
      }
    }

    function accept(snap) {
      lastHeard = Date.now();
      const first = bootId === null;
      const rebooted = !first && snap.boot_id !== bootId;
      if (!first && !rebooted && snap.seq <= lastSeq) {
        return; // an older or repeated snapshot (polling and the stream can overlap)
      }
      bootId = snap.boot_id;
      lastSeq = snap.seq;
      document.body.dataset.boot = String(bootId);
      document.body.dataset.seq = String(snap.seq);
      onSnapshot(snap, { first: first, rebooted: rebooted });
      refreshStatus();
    }

    function refreshStatus() {
      if (Date.now() - lastHeard > STALE_MS) {
        setStatus("reconnecting");
      } else {
        setStatus(streamOpen ? "live" : "polling");
      }
    }

    async function pollOnce() {
      try {
        const response = await fetch("/api/snapshot", { cache: "no-store" });
        if (response.ok) {
          accept(await response.json());
        }
      } catch (err) {
        // the server is away (restarting); the staleness check shows it
      }
    }

    function startPolling() {
      if (pollTimer === null) {
        pollTimer = setInterval(pollOnce, POLL_MS);
        pollOnce();
      }
    }

    function stopPolling() {
      if (pollTimer !== null) {
        clearInterval(pollTimer);
        pollTimer = null;
      }
    }

    function openStream() {
      if (!window.EventSource) {
        startPolling();
        return;
      }
      stream = new EventSource("/api/events");
      stream.addEventListener("open", function () {
        streamOpen = true;
        stopPolling();
        refreshStatus();
      });
      stream.addEventListener("snapshot", function (event) {
        accept(JSON.parse(event.data));
      });
      stream.addEventListener("ping", function () {
        lastHeard = Date.now();
      });
      stream.addEventListener("error", function () {
        streamOpen = false;
        startPolling();
        if (stream.readyState === EventSource.CLOSED) {
          // refused (e.g. too many streams): poll, and try the stream again later
          stream.close();
          stream = null;
          setTimeout(openStream, STREAM_RETRY_MS);
        }
        refreshStatus();
      });
    }

    setInterval(refreshStatus, 1000);
    openStream();
    if (stream === null || !window.EventSource) {
      startPolling();
    }
    pollOnce(); // show something at once, before the stream opens
  }

  return { connect: connect };
})();
