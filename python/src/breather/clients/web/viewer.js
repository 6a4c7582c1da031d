// The page of `breather view`: draws each character the mirror sends, holding every frame
// and event until its time tag (breather/viewer.py says how the clocks are matched).
//
// window.breather, for tests and users:
//   frames[name]    the frame drawn last: counter, time, lung, thorax, abdomen, neck, nostril,
//                   mouth, jaw, viseme and visemeNext (names), visemeBlend, state (a label),
//                   tag (Unix s or null), due and shown (page ms),
//                   offset (the clock's offset when it came, that its tag was mapped with)
//   states[name]    the last state event shown: state, time, tag
//   subtitles[name] the text of the breath group being spoken ("" when none)
//   stats[name]     received, shown, drawn, skipped (shown, then superseded before a refresh),
//                   held (due later than they came), unheld (tag over MAX_HOLD_MS ahead),
//                   maxHoldMs, maxLateMs (shown after their due time)
//   timing          the last events shown: kind, name, tag, due, arrived, shown
//   clock           offset (server ms - page ms), rtt (ms) of the best ping, synced
// Everything that arrives is data: names and texts go into the page as text, never as markup.
"use strict";
(() => {
  const MAX_HOLD_MS = 2000;   // a tag further ahead is a clock fault: shown at once
  const MAX_QUEUE = 5000;     // held messages; past that the oldest are shown at once
  const MAX_CHARACTERS = 16;
  const TRACE_SECONDS = 6;
  const SUBTITLE_AFTER_MS = 600;  // a group's text stays this long after its speech ends
  const PING_EVERY_MS = 2000;
  // The top of the lung's bar: the largest breath the planner takes (share of vital capacity
  // above rest: BreathPlanner.volumeRange[1], the lung's maximum in the mirror's value specs;
  // held to it by tests/python/test_protocol_sc.py). Not BreatherMapping.fullBreath (0.2),
  // the speech breath that moves thorax, abdomen and neck to their largest.
  const LUNG_TOP = 0.4;
  // The lips' half width for each viseme, in the order of their codes (breather.protocol.VISEMES,
  // held to it by tests/python/test_viewer_page.py): closed and wide for PP, spread for ih,
  // rounded for oh and ou. The height is the jaw's.
  const LIPS = [["sil", 10], ["PP", 10], ["FF", 9.5], ["TH", 10], ["DD", 10], ["kk", 10], ["CH", 7.5], ["SS", 11],
                ["nn", 10], ["RR", 8], ["aa", 10], ["E", 11], ["ih", 12], ["oh", 7], ["ou", 5]];

  const dict = () => Object.create(null);  // no prototype: a name such as "__proto__" is just a key
  const breather = window.breather = {
    frames: dict(), states: dict(), subtitles: dict(), stats: dict(), timing: [],
    clock: { offset: 0, rtt: null, synced: false }, connected: false, osc: null,
  };
  const queue = [];
  const characters = new Map();
  const pings = [];
  let socket = null, retry = 500, pinger = null;

  const pageNow = () => performance.timeOrigin + performance.now();  // ms since the epoch, monotonic
  const finite = (x) => typeof x === "number" && Number.isFinite(x);
  const clamp = (x, lo, hi) => Math.min(hi, Math.max(lo, x));

  // --- the connection -------------------------------------------------------------------
  function connect() {
    setConnection(false, "connecting…");
    socket = new WebSocket(`ws://${location.host}/ws`);
    socket.onopen = () => {
      retry = 500; breather.connected = true; setConnection(true, "connected");
      for (let i = 0; i < 5; i++) setTimeout(ping, i * 50);
      pinger = setInterval(ping, PING_EVERY_MS);
    };
    socket.onmessage = (event) => {
      let msg;
      try { msg = JSON.parse(event.data); } catch { return; }
      if (msg && typeof msg === "object") receive(msg);
    };
    socket.onclose = () => {
      breather.connected = false; clearInterval(pinger);
      setConnection(false, "disconnected: trying again");
      setTimeout(connect, retry); retry = Math.min(5000, retry * 2);
    };
  }

  function ping() {
    if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify({ kind: "ping", t: pageNow() }));
  }

  // NTP-style: offset = server - midpoint of the round trip, from the quickest of the last ten pings.
  function pong(msg) {
    const now = pageNow();
    if (!finite(msg.t) || !finite(msg.server) || msg.t > now) return;
    pings.push({ rtt: now - msg.t, offset: msg.server * 1000 - (msg.t + now) / 2 });
    if (pings.length > 10) pings.shift();
    const best = pings.reduce((a, b) => (b.rtt < a.rtt ? b : a));
    breather.clock = { offset: best.offset, rtt: best.rtt, synced: true };
    document.getElementById("clock").textContent =
      `clock offset ${best.offset.toFixed(1)} ms, round trip ${best.rtt.toFixed(1)} ms`;
  }

  function setConnection(on, text) {
    const el = document.getElementById("connection");
    el.className = on ? "on" : "off";
    el.textContent = text;
  }

  // --- holding until the tag ------------------------------------------------------------
  function receive(msg) {
    if (msg.kind === "pong") return pong(msg);
    if (msg.kind === "hello") {
      if (typeof msg.osc === "string") {
        breather.osc = msg.osc;
        const port = msg.osc.split(":").pop();
        document.getElementById("hint").textContent = `b.addClient(NetAddr("127.0.0.1", ${port}))`;
      }
      return;
    }
    if (typeof msg.name !== "string" || !msg.name || msg.name.length > 64) return;
    if (!["frame", "state", "group", "status", "character"].includes(msg.kind)) return;
    const c = character(msg.name);
    if (!c) return;
    const now = pageNow();
    let due = now;
    if (finite(msg.tag)) {
      const mapped = msg.tag * 1000 - breather.clock.offset;
      if (mapped - now > MAX_HOLD_MS) c.stats.unheld++;
      else if (mapped > now) { due = mapped; if (msg.kind === "frame") { c.stats.held++; c.stats.maxHoldMs = Math.max(c.stats.maxHoldMs, mapped - now); } }
      else due = mapped;  // passed already: shown at the next refresh
    }
    if (msg.kind === "frame") c.stats.received++;
    msg.due = due; msg.arrived = now; msg.offset = breather.clock.offset;
    let i = queue.length;  // messages come mostly in order: insert from the end, stably
    while (i > 0 && queue[i - 1].due > due) i--;
    queue.splice(i, 0, msg);
    while (queue.length > MAX_QUEUE) present(queue.shift(), now);
  }

  function tick() {
    const now = pageNow();
    while (queue.length && queue[0].due <= now) present(queue.shift(), now);
    for (const c of characters.values()) {
      if (c.pending) { draw(c, c.pending); c.pending = null; c.stats.drawn++; }
      if (c.subtitleUntil && now > c.subtitleUntil) setSubtitle(c, "");
    }
    if (document.hidden) setTimeout(tick, 50); else requestAnimationFrame(tick);
  }

  function present(msg, now) {
    const c = characters.get(msg.name);
    if (!c) return;
    if (msg.kind === "frame") {
      if (!["counter", "time", "lung", "thorax", "abdomen", "neck", "nostril", "mouth"].every((k) => finite(msg[k]))) return;
      if (c.pending) c.stats.skipped++;
      c.pending = msg; c.stats.shown++;
      c.stats.maxLateMs = Math.max(c.stats.maxLateMs, now - msg.due);
      msg.shown = now;
      return;
    }
    breather.timing.push({ kind: msg.kind, name: msg.name, tag: finite(msg.tag) ? msg.tag : null,
                           due: msg.due, arrived: msg.arrived, shown: now });
    if (breather.timing.length > 500) breather.timing.shift();
    if (msg.kind === "state" && typeof msg.state === "string") {
      breather.states[msg.name] = { state: msg.state, time: msg.time, tag: msg.tag };
    } else if (msg.kind === "group" && typeof msg.spoken === "string") {
      setSubtitle(c, msg.spoken);
      const duration = finite(msg.duration) ? clamp(msg.duration, 0, 120) : 5;
      c.subtitleUntil = now + duration * 1000 + SUBTITLE_AFTER_MS;
    } else if (msg.kind === "status" && typeof msg.status === "string") {
      c.status = msg.status.slice(0, 40); updateTitle(c);
    } else if (msg.kind === "character" && finite(msg.rate)) {
      c.rate = msg.rate; updateTitle(c);
    }
  }

  // --- drawing --------------------------------------------------------------------------
  function character(name) {
    if (characters.has(name)) return characters.get(name);
    if (characters.size >= MAX_CHARACTERS) return null;
    const node = document.getElementById("character").content.firstElementChild.cloneNode(true);
    node.dataset.name = name;
    const part = (cls) => node.querySelector("." + cls);
    const c = {
      name, node, pending: null, subtitleUntil: 0, status: "", rate: null, trace: [],
      parts: { title: part("name"), figureTitle: part("figure-title"), svg: part("figure"), chest: part("chest"),
               belly: part("belly"), head: part("head"), nostril: part("nostril"), mouth: part("mouth"),
               level: part("lung-level"), state: part("state"), trace: part("trace"), readout: part("readout"),
               subtitle: part("subtitle") },
      stats: { received: 0, shown: 0, drawn: 0, skipped: 0, held: 0, unheld: 0, maxHoldMs: 0, maxLateMs: 0 },
    };
    breather.stats[name] = c.stats;
    breather.subtitles[name] = "";
    characters.set(name, c);
    updateTitle(c);
    document.getElementById("waiting").hidden = true;
    document.getElementById("stage").appendChild(node);
    return c;
  }

  function updateTitle(c) {
    const extra = [c.rate ? `${c.rate} frames/s` : "", c.status].filter(Boolean).join(", ");
    c.parts.title.textContent = extra ? `${c.name} (${extra})` : c.name;
    c.parts.figureTitle.textContent = `${c.name} breathing`;
  }

  function setSubtitle(c, text) {
    c.parts.subtitle.textContent = text;
    breather.subtitles[c.name] = text;
    if (!text) c.subtitleUntil = 0;
  }

  // The figure faces right: the back stays, the chest and belly grow forward.
  const BACK = 122, CHEST = 44, BELLY = 40, GROW = 18;
  function draw(c, f) {
    const p = c.parts;
    const thorax = clamp(f.thorax, 0, 4), abdomen = clamp(f.abdomen, 0, 4);
    const chestRx = CHEST + GROW * thorax, bellyRx = BELLY + GROW * abdomen;
    p.chest.setAttribute("rx", chestRx.toFixed(2));
    p.chest.setAttribute("cx", (BACK + chestRx).toFixed(2));
    p.chest.setAttribute("ry", (56 + 4 * thorax).toFixed(2));
    p.belly.setAttribute("rx", bellyRx.toFixed(2));
    p.belly.setAttribute("cx", (BACK + bellyRx).toFixed(2));
    // Head pitch in degrees, up is counter-clockwise (SVG turns clockwise for positive angles).
    p.head.setAttribute("transform", `rotate(${(-clamp(f.neck, -45, 45)).toFixed(2)} 150 122)`);
    p.nostril.setAttribute("rx", (1.5 + 4 * clamp(f.nostril, 0, 1)).toFixed(2));
    p.nostril.setAttribute("ry", (1.2 + 2 * clamp(f.nostril, 0, 1)).toFixed(2));
    // The jaw and the visemes where the frame has them; the mouth (the loudness) where not.
    const shaped = finite(f.jaw) && finite(f.viseme);
    const shape = (code) => LIPS[clamp(Math.round(code), 0, LIPS.length - 1)];
    const blend = shaped && finite(f.visemeBlend) ? clamp(f.visemeBlend, 0, 1) : 0;
    const now = shaped ? shape(f.viseme) : LIPS[0], next = shaped && finite(f.visemeNext) ? shape(f.visemeNext) : now;
    p.mouth.setAttribute("rx", ((1 - blend) * now[1] + blend * next[1]).toFixed(2));
    p.mouth.setAttribute("ry", (0.8 + 10 * clamp(shaped ? f.jaw : f.mouth, 0, 1)).toFixed(2));
    const level = 250 * clamp(f.lung / LUNG_TOP, 0, 1);
    p.level.setAttribute("height", level.toFixed(2));
    p.level.setAttribute("y", (320 - level).toFixed(2));
    const state = typeof f.state === "string" ? f.state.slice(0, 20) : "";
    p.state.textContent = state;
    p.svg.dataset.state = state;
    // The lung over the last seconds, on the frames' own clock.
    c.trace.push([f.time, f.lung]);
    while (c.trace.length > 1 && (f.time - c.trace[0][0] > TRACE_SECONDS || c.trace[0][0] > f.time)) c.trace.shift();
    p.trace.setAttribute("points", c.trace.map(([t, l]) =>
      `${(340 - (f.time - t) / TRACE_SECONDS * 280).toFixed(1)},${(376 - 28 * clamp(l / LUNG_TOP, 0, 1)).toFixed(1)}`).join(" "));
    p.readout.textContent =
      `#${f.counter}  t ${f.time.toFixed(2)} s  lung ${f.lung.toFixed(3)}  neck ${f.neck.toFixed(1)}°\n` +
      `thorax ${f.thorax.toFixed(2)}  abdomen ${f.abdomen.toFixed(2)}  nostril ${f.nostril.toFixed(2)}  mouth ${f.mouth.toFixed(2)}` +
      (shaped ? `\njaw ${f.jaw.toFixed(2)}  ${now[0]}${blend > 0 ? ` > ${next[0]} ${blend.toFixed(2)}` : ""}` : "");
    breather.frames[c.name] = {
      counter: f.counter, time: f.time, lung: f.lung, thorax: f.thorax, abdomen: f.abdomen, neck: f.neck,
      nostril: f.nostril, mouth: f.mouth, jaw: shaped ? f.jaw : null, viseme: shaped ? now[0] : null,
      visemeNext: shaped ? next[0] : null, visemeBlend: shaped ? blend : null,
      state, tag: finite(f.tag) ? f.tag : null, due: f.due, shown: f.shown,
      offset: f.offset,
    };
  }

  connect();
  requestAnimationFrame(tick);
})();
