// blockc's operator console: the page's side of blockc/console/protocol.py. A strip chart of
// the signals watched (in their display units) and the parameters, each edit sent as a write.
"use strict";

const state = { signals: [], units: {}, traces: {}, frame: 0, names: [] };
const socket = new WebSocket(`ws://${location.host}/ws`);

function matches(pattern, names) {
  const rx = new RegExp("^" + pattern.replace(/[.[\]]/g, "\\$&").replace(/\\\[\\\*\\\]/g,
    "\\[\\d+\\]") + "$");
  return names.filter((n) => rx.test(n));
}

function watch() {
  const wanted = document.getElementById("signal").value.split(",").map((s) => s.trim())
    .filter((s) => s);
  const chosen = wanted.flatMap((p) => matches(p, state.names));
  state.traces = {};
  socket.send(JSON.stringify({ type: "scope", signals: chosen, rate: 50 }));
}

function paramRow(p) {
  const row = document.createElement("tr");
  const input = document.createElement("input");
  input.value = p.value;
  input.disabled = !p.writable;
  input.dataset.name = p.name;
  const said = document.createElement("span");
  said.className = "said";
  input.addEventListener("change", () => {
    socket.send(JSON.stringify({ type: "set", name: p.name, value: Number(input.value) }));
  });
  for (const cell of [p.name, input, p.unit + (p.writable ? "" : " (fixed while running)"),
    said]) {
    const td = document.createElement("td");
    if (typeof cell === "string") td.textContent = cell; else td.appendChild(cell);
    row.appendChild(td);
  }
  row.id = "param-" + p.name;
  return row;
}

function draw() {
  const canvas = document.getElementById("scope");
  const g = canvas.getContext("2d");
  g.clearRect(0, 0, canvas.width, canvas.height);
  const names = Object.keys(state.traces);
  let lo = Infinity, hi = -Infinity;
  for (const n of names) for (const [, v] of state.traces[n]) {
    if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  }
  if (!(hi > lo)) { hi = lo + 1; lo -= 1; }
  const colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"];
  names.forEach((n, i) => {
    const trace = state.traces[n];
    if (!trace.length) return;
    const f0 = trace[0][0], f1 = trace[trace.length - 1][0] || f0 + 1;
    g.strokeStyle = colours[i % colours.length];
    g.beginPath();
    trace.forEach(([f, v], j) => {
      const x = (f - f0) / Math.max(1, f1 - f0) * canvas.width;
      const y = canvas.height - (v - lo) / (hi - lo) * canvas.height;
      if (j) g.lineTo(x, y); else g.moveTo(x, y);
    });
    g.stroke();
    g.fillStyle = g.strokeStyle;
    g.fillText(`${n} (${state.units[n] || "-"})`, 5, 12 + 12 * i);
  });
}

socket.onmessage = (event) => {
  const m = JSON.parse(event.data);
  if (m.type === "hello") {
    document.getElementById("title").textContent = `blockc console: ${m.diagram}`;
    state.names = m.signals.map((s) => s.name);
    for (const s of m.signals) state.units[s.name] = s.unit;
    const table = document.getElementById("params");
    for (const p of m.params) table.appendChild(paramRow(p));
  } else if (m.type === "status") {
    document.getElementById("status").textContent =
      `${m.state}: frame ${m.frame}, t = ${m.t.toFixed(3)} s` + (m.fault ? `: ${m.fault}` : "");
  } else if (m.type === "samples") {
    m.signals.forEach((n, j) => {
      const trace = (state.traces[n] = state.traces[n] || []);
      m.frames.forEach((f, i) => trace.push([f, m.values[i][j]]));
      if (trace.length > 2000) trace.splice(0, trace.length - 2000);
    });
    draw();
  } else if (m.type === "control") {
    document.getElementById("control").textContent = m.ok ? "" : m.error;
  } else if (m.type === "error") {
    document.getElementById("control").textContent = m.error;
  } else if (m.type === "set") {
    const said = document.querySelector(`#param-${CSS.escape(m.name)} .said`);
    said.textContent = m.ok ? "taken" : m.error;
    said.className = "said" + (m.ok ? "" : " refused");
  }
};
socket.onclose = () => {
  document.getElementById("status").textContent += " (the server has gone)";
};
document.getElementById("watch").addEventListener("click", watch);
for (const action of ["pause", "resume", "stop"]) {
  document.getElementById(action).addEventListener("click", () =>
    socket.send(JSON.stringify({ type: "control", action })));
}
