// swarmot replay: the time slider and speed control, added to the live page by `swarmot replay`
// (swarmot/live/replay_server.py). It only talks to /replay/*; the page itself keeps drawing
// what the event stream sends (a seek makes the next message a full snapshot).
(function () {
  "use strict";
  const token = (document.querySelector('meta[name="swarmot-token"]') || {}).content || "";
  const bar = document.createElement("div");
  bar.id = "replay-bar";
  // a row under the page's <main> (the body is a flex column), so it covers nothing
  bar.style.cssText = "flex:0 0 auto;display:flex;gap:.6em;align-items:center;padding:.4em .8em;" +
    "background:#1d2733;color:#f2f5f8";
  bar.innerHTML =
    '<button id="replay-play" type="button">play</button>' +
    '<input id="replay-slider" type="range" min="0" max="1" step="0.1" value="0" style="flex:1">' +
    '<span id="replay-time">0.0 s</span>' +
    '<label>speed <select id="replay-speed">' +
    [1, 2, 5, 10, 20].map((x) => `<option value="${x}">${x}x</option>`).join("") +
    "</select></label>";
  document.body.appendChild(bar);
  const brand = document.querySelector("header .brand");
  if (brand) brand.textContent = "swarmot replay";
  const returnAll = document.getElementById("return-all");
  if (returnAll) { returnAll.disabled = true; returnAll.title = "a replay commands no one"; }
  const play = bar.querySelector("#replay-play");
  const slider = bar.querySelector("#replay-slider");
  const label = bar.querySelector("#replay-time");
  const speed = bar.querySelector("#replay-speed");
  let state = null;
  let dragging = false;

  function post(action, body) {
    return fetch(`/replay/${action}`, {
      method: "POST",
      headers: { "Content-Type": "application/json", "X-Swarmot-Token": token },
      body: JSON.stringify(body || {}),
    }).then((r) => r.json()).then(show).catch(() => {});
  }

  function show(s) {
    if (!s || typeof s.t !== "number") return;
    state = s;
    const length = Math.max(s.end - s.start, 0.1);
    slider.max = length.toFixed(1);
    if (!dragging) slider.value = (s.t - s.start).toFixed(1);
    label.textContent = `${(s.t - s.start).toFixed(1)} / ${length.toFixed(1)} s`;
    play.textContent = s.playing ? "pause" : "play";
    play.dataset.playing = s.playing ? "1" : "0";
    if (document.activeElement !== speed) speed.value = String(s.speed);
  }

  play.addEventListener("click", () => post(state && state.playing ? "pause" : "play"));
  slider.addEventListener("input", () => { dragging = true; label.textContent = `${(+slider.value).toFixed(1)} s`; });
  slider.addEventListener("change", () => { dragging = false; post("seek", { s: +slider.value }); });
  speed.addEventListener("change", () => post("speed", { speed: +speed.value }));

  function poll() {
    fetch("/replay/state").then((r) => r.json()).then(show).catch(() => {});
  }
  poll();
  setInterval(poll, 250);
})();
