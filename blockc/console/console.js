// blockc's operator console: the page's side of blockc/console/protocol.py. The run's status,
// the signals (search, a family as cyl[*].p) and the scope (scope.js), the parameters (each
// edit sent as a staged write, the answer beside the field), a hardware run's link and a
// scenario's runs.
"use strict";

const page = {
  names: [], units: {}, frame: 0, status: null, scope: new Scope(document.getElementById("scope")),
  answers: {}, // the last answer to an edit, by parameter
};
window.blockcConsole = page; // (what the browser tests read; a user's devtools too)
const socket = new WebSocket(`ws://${location.host}/ws`);
const $ = (id) => document.getElementById(id);

function matches(pattern, names) {
  // a name, or a family: cyl[*].p is every cyl[j].p
  const rx = new RegExp("^" + pattern.replace(/[.*+?^${}()|[\]\\]/g, "\\$&")
    .replace(/\\\[\\\*\\\]/g, "\\[\\d+\\]") + "$");
  return names.filter((n) => rx.test(n));
}

function send(message) {
  socket.send(JSON.stringify(message));
}

function watch() {
  const wanted = $("signal").value.split(",").map((s) => s.trim()).filter((s) => s);
  const chosen = [];
  for (const p of wanted) {
    const found = matches(p, page.names);
    if (!found.length) { $("scope-said").textContent = `no signal ${p}`; return; }
    for (const n of found) if (!chosen.includes(n)) chosen.push(n);
  }
  const scope = page.scope;
  scope.view = $("view").value;
  scope.angle = $("angle").value.trim();
  if (scope.view === "cycle") {
    if (!page.names.includes(scope.angle)) {
      $("scope-said").textContent = `no angle signal ${scope.angle}`;
      return;
    }
    if (!chosen.includes(scope.angle)) chosen.push(scope.angle);
  }
  $("scope-said").textContent = "";
  send({ type: "scope", signals: chosen, rate: Number($("rate").value) });
}

function search() {
  const text = $("search").value.trim();
  const list = $("names");
  list.replaceChildren();
  const found = text.includes("[*]") ? matches(text, page.names) :
    page.names.filter((n) => n.includes(text));
  for (const n of found.slice(0, 300)) {
    const item = document.createElement("li");
    item.textContent = `${n} (${page.units[n] || "-"})`;
    item.addEventListener("click", () => {
      const field = $("signal");
      field.value = field.value.trim() ? `${field.value.trim()}, ${n}` : n;
    });
    list.appendChild(item);
  }
}

function paramRow(p) {
  const row = document.createElement("tr");
  row.id = "param-" + p.name;
  const input = document.createElement("input");
  input.value = p.value;
  input.disabled = !p.writable;
  input.addEventListener("change", () => {
    const text = input.value.trim();
    if (text === "" || !isFinite(Number(text))) {  // (Number("") is 0: never sent as a value)
      said.textContent = "a number, please";
      said.className = "said refused";
      return;
    }
    send({ type: "set", name: p.name, value: Number(text) });
  });
  const said = document.createElement("span");
  said.className = "said";
  const unit = p.unit + (p.writable ? "" : " (fixed while running)");
  for (const cell of [p.name, input, unit, said]) {
    const td = document.createElement("td");
    if (typeof cell === "string") td.textContent = cell; else td.appendChild(cell);
    if (!p.writable) td.className = "fixed";
    row.appendChild(td);
  }
  return row;
}

function showParams(params) {
  // the diagram's own first; an instance's (cyl[0].bore) folded under its instance
  const box = $("params");
  box.replaceChildren();
  const groups = new Map();
  for (const p of params) {
    const dot = p.name.lastIndexOf(".");
    const owner = dot < 0 ? "" : p.name.slice(0, dot);
    if (!groups.has(owner)) groups.set(owner, []);
    groups.get(owner).push(p);
  }
  for (const [owner, mine] of groups) {
    const rows = document.createElement("table");
    rows.replaceChildren(...mine.map(paramRow));
    if (!owner) { box.appendChild(rows); continue; }
    const fold = document.createElement("details");
    fold.id = "params-" + owner;
    const title = document.createElement("summary");
    title.textContent = `${owner} (${mine.length})`;
    fold.replaceChildren(title, rows);
    box.appendChild(fold);
  }
}

function table(rows, columns) {
  const t = document.createElement("table");
  const head = document.createElement("tr");
  for (const c of columns) {
    const th = document.createElement("th");
    th.textContent = c;
    head.appendChild(th);
  }
  t.appendChild(head);
  for (const r of rows) {
    const tr = document.createElement("tr");
    for (const c of columns) {
      const td = document.createElement("td");
      td.textContent = r[c] === undefined ? "" : r[c];
      tr.appendChild(td);
    }
    t.appendChild(tr);
  }
  return t;
}

function showLink(link) {
  const box = $("link");
  if (!link || !link.counts) { box.replaceChildren(); return; }
  const h = document.createElement("h2");
  h.textContent = `link (${link.transport}, ${link.peer})`;
  const counts = Object.entries(link.counts).filter(([k, v]) => v || k === "accepted")
    .map(([k, v]) => ({ counter: k, count: v }));
  const timing = ["lateness_us", "compute_us", "io_us"].filter((k) => link[k] && link[k].p50 !== undefined)
    .map((k) => ({ "last 1000 frames": k.replace("_us", " (us)"), p50: link[k].p50.toFixed(1),
      p99: link[k].p99.toFixed(1), max: link[k].max.toFixed(1) }));
  box.replaceChildren(h, table(counts, ["counter", "count"]),
    table(timing, ["last 1000 frames", "p50", "p99", "max"]));
}

function showSeries(series) {
  const box = $("series");
  if (!series) return;
  const h = document.createElement("h2");
  h.id = "series-title";
  h.textContent = `${series.title}: run ${series.run} of ${series.runs}`;
  const columns = series.rows.length ? Object.keys(series.rows[0]) : [];
  box.replaceChildren(h, table(series.rows, columns));
}

function showStatus(m) {
  page.status = m;
  page.frame = m.frame;
  const rate = m.realtime_factor === null ? "" : `, ${m.realtime_factor.toFixed(2)}x real time`;
  $("status").textContent = `${m.state}: frame ${m.frame}, t = ${m.t.toFixed(3)} s${rate}`;
  $("fault").textContent = m.fault || "";
  $("pause").disabled = !m.pausable || m.state !== "running";
  $("resume").disabled = m.state !== "paused";
  $("resume").textContent = m.state === "paused" && m.frame <= 0 ? "start" : "resume";
  $("stop").disabled = !m.running;
  showLink(m.link);
  showSeries(m.series);
}

socket.onmessage = (event) => {
  const m = JSON.parse(event.data);
  if (m.type === "hello") {
    document.title = `blockc console: ${m.diagram}`;
    $("title").textContent = `blockc console: ${m.diagram}`;
    page.names = m.signals.map((s) => s.name);
    for (const s of m.signals) page.units[s.name] = s.unit;
    page.scope.frameTime = m.frame;
    const angle = page.names.find((n) => /^(theta|crank|angle)/.test(n));
    if (angle) $("angle").value = angle;
    showParams(m.params);
    search();
  } else if (m.type === "status") {
    showStatus(m);
  } else if (m.type === "scope") {
    page.scope.watch(m.signals, page.units);
    $("scope-said").textContent = `${m.rate.toPrecision(4)} Hz`;
  } else if (m.type === "samples") {
    page.scope.add(m.frames, m.values);
  } else if (m.type === "control") {
    $("control").textContent = m.ok ? "" : m.error;
  } else if (m.type === "error") {
    $("control").textContent = m.error;
  } else if (m.type === "set") {
    page.answers[m.name] = m;
    const said = document.querySelector(`#param-${CSS.escape(m.name)} .said`);
    said.textContent = m.ok ? "taken" : m.error;
    said.className = "said" + (m.ok ? "" : " refused");
  }
};
socket.onclose = () => {
  page.gone = true;
  $("status").textContent += " (the server has gone)";
};
$("watch").addEventListener("click", watch);
$("search").addEventListener("input", search);
$("view").addEventListener("change", () => {
  page.scope.view = $("view").value;
  page.scope.zoom = null; // (a zoom in seconds is no zoom in degrees)
  page.scope.draw();
});
$("span").addEventListener("change", () => {
  page.scope.span = Number($("span").value);
  page.scope.draw();
});
page.scope.onHold = (held) => {
  $("hold").textContent = held ? "go on" : "hold";
  $("scope-state").textContent = held ? "held" : "";
};
$("hold").addEventListener("click", () => page.scope.hold(page.scope.held === null));
$("unzoom").addEventListener("click", () => page.scope.unzoom());
for (const action of ["pause", "resume", "stop"]) {
  $(action).addEventListener("click", () => send({ type: "control", action }));
}
