// The robustpid tuning page. Everything is computed by the server (JSON endpoints under /api);
// this script keeps the sliders and fields in step, draws with Plotly, and measures how long a
// linear redraw takes (performance.now() around the fetch and the Plotly.react calls).
"use strict";

(function () {
  const GAINS = ["kp", "ki", "kd", "d_cutoff_hz"];
  const SPAN = 2; // a gain slider spans two decades either side of the design's value
  const COLORS = { linear: "#1f6fb2", nonlinear: "#d9480f", pinned: "#9a9a9a", limit: "#c0392b" };
  const state = {
    target: null,
    tau: 1,
    pm: 60,
    gains: { kp: 0, ki: 0, kd: 0, d_cutoff_hz: null },
    center: { kp: 1, ki: 1, kd: 1, d_cutoff_hz: 1 },
    rateLimit: null,
    linear: null,
    nonlinear: null,
    robust: null,
    pinned: null,
    seq: 0,
    client: Math.floor(Math.random() * 2 ** 52), // whose request numbers these are
    pending: {},
  };
  const timings = [];
  window.robustpidPage = { state, timings, ready: false, errors: [] };

  const $ = (id) => document.getElementById(id);
  const fmt = (x, digits = 4) =>
    x === null || x === undefined || !Number.isFinite(x) ? "–" : Number(x).toPrecision(digits);

  function setStatus(text, isError) {
    const el = $("status");
    el.textContent = text;
    el.className = isError ? "error" : "";
  }

  function showMessage(field, text) {
    const msg = $(field + "-msg");
    const input = $(field);
    if (msg) msg.textContent = text || "";
    if (input) input.classList.toggle("invalid", Boolean(text));
  }

  function clearMessages(fields) {
    for (const f of fields) showMessage(f, "");
  }

  // one request of a kind at a time: a newer one aborts the older (and the server answers a
  // late older one with 409)
  async function post(kind, body) {
    if (state.pending[kind]) state.pending[kind].abort();
    const ctrl = new AbortController();
    state.pending[kind] = ctrl;
    state.seq += 1;
    const payload = Object.assign({}, body, { seq: state.seq, client: state.client });
    let resp;
    try {
      resp = await fetch("/api/" + kind, {
        method: "POST",
        headers: { "Content-Type": "application/json" },
        body: JSON.stringify(payload),
        signal: ctrl.signal,
      });
    } catch (err) {
      if (err.name === "AbortError") return { superseded: true };
      throw err;
    }
    const data = await resp.json();
    if (state.pending[kind] === ctrl) state.pending[kind] = null;
    if (resp.status === 409) return { superseded: true };
    if (!resp.ok) return { error: data.error || "HTTP " + resp.status, field: data.field };
    return { data };
  }

  // ---------------------------------------------------------------- sliders <-> values
  function logSlider(value, center, span) {
    // slider position 0..1000 for a positive value, log scale centred on center
    if (!(value > 0) || !(center > 0)) return 0;
    const pos = 500 + (500 * Math.log10(value / center)) / span;
    return Math.max(0, Math.min(1000, Math.round(pos)));
  }

  function fromLogSlider(pos, center, span) {
    return center * Math.pow(10, ((pos - 500) * span) / 500);
  }

  function tauRange() {
    return state.target.response_time_range_s;
  }

  function tauToPos(tau) {
    const [lo, hi] = tauRange();
    return Math.round((1000 * Math.log(tau / lo)) / Math.log(hi / lo));
  }

  function posToTau(pos) {
    const [lo, hi] = tauRange();
    return lo * Math.pow(hi / lo, pos / 1000);
  }

  function pmToPos(pm) {
    const [lo, hi] = state.target.phase_margin_range_deg;
    return Math.round((1000 * (pm - lo)) / (hi - lo));
  }

  function posToPm(pos) {
    const [lo, hi] = state.target.phase_margin_range_deg;
    return lo + ((hi - lo) * pos) / 1000;
  }

  function shown(x) {
    return x === null ? "" : String(Number(x.toPrecision(6)));
  }

  function syncDesignInputs() {
    $("tau-slider").value = tauToPos(state.tau);
    $("tau").value = shown(state.tau);
    $("pm-slider").value = pmToPos(state.pm);
    $("pm").value = shown(state.pm);
  }

  function syncGainInputs(recenter) {
    for (const g of GAINS) {
      const v = state.gains[g];
      if (recenter && v !== null && v > 0) state.center[g] = v;
      $(g + "-slider").value = v === null ? 1000 : logSlider(v, state.center[g], SPAN);
      $(g).value = shown(v);
    }
  }

  // ---------------------------------------------------------------- requests
  async function redesign() {
    clearMessages(["tau", "pm"]);
    const res = await post("design", { response_time_s: state.tau, phase_margin_deg: state.pm });
    if (res.superseded) return;
    if (res.error) {
      showMessage(res.field || "tau", res.error);
      return;
    }
    const d = res.data;
    state.gains = Object.assign({}, d.gains);
    const a = d.achieved;
    $("design-info").textContent =
      "asked crossover " + fmt(d.bandwidth_rad_s) + " rad/s; achieved " +
      fmt(a.crossover_rad_s) + " rad/s, PM " + fmt(a.phase_margin_deg, 3) + " deg, Ms " +
      fmt(a.ms, 3);
    syncGainInputs(true);
    clearMessages(GAINS);
    await refresh();
  }

  function gainBody() {
    const body = {};
    for (const g of GAINS) body[g] = state.gains[g];
    return body;
  }

  async function refresh() {
    const body = gainBody();
    state.nonlinear = null; // the run of these gains is on its way
    // the linear plots first, alone (the slower requests would compete for the server's CPU);
    // then the robustness report and the simulation, each drawn when it is done
    if (!(await linearRedraw(body))) return; // superseded or refused
    robustRedraw(body);
    nonlinearRedraw(Object.assign({}, body, { output_rate_limit: state.rateLimit }));
  }

  async function linearRedraw(body) {
    const t0 = performance.now();
    const res = await post("linear", body);
    if (res.superseded) return false;
    if (res.error) {
      showMessage(res.field || "kp", res.error);
      return false;
    }
    clearMessages(GAINS);
    state.linear = res.data;
    const t1 = performance.now();
    await draw();
    const t2 = performance.now();
    const ms = t2 - t0;
    timings.push({ ms, fetch_ms: t1 - t0, draw_ms: t2 - t1, server_ms: res.data.server_ms });
    if (timings.length > 200) timings.shift();
    showTiming();
    drawTable();
    showExport();
    setStatus("", false);
    return true;
  }

  async function robustRedraw(body) {
    state.robust = null;
    drawTable();
    const res = await post("robustness", body);
    if (res.superseded) return;
    if (res.error) {
      setStatus("robustness: " + res.error, true);
      return;
    }
    state.robust = res.data;
    drawTable();
  }

  async function nonlinearRedraw(body) {
    const res = await post("nonlinear", body);
    if (res.superseded) return;
    if (res.error) {
      showMessage(res.field || "kp", res.error);
      return;
    }
    state.nonlinear = res.data;
    await draw();
    drawTable();
  }

  function showTiming() {
    const last = timings[timings.length - 1];
    const sorted = timings.map((t) => t.ms).sort((a, b) => a - b);
    const median = sorted[Math.floor(sorted.length / 2)];
    $("timing").textContent =
      "linear redraw " + last.ms.toFixed(0) + " ms (request " + last.fetch_ms.toFixed(0) +
      ", of which the server " + last.server_ms.toFixed(0) + "; plots " + last.draw_ms.toFixed(0) +
      "); median of " + timings.length + ": " + median.toFixed(0) + " ms";
    document.body.dataset.linearMs = last.ms.toFixed(1);
  }

  // ---------------------------------------------------------------- plots
  // One Plotly figure holds every panel (one react per redraw: Plotly's cost is mostly per
  // figure, not per point). The panels, by their axes:
  const PANELS = {
    step: { x: "x", y: "y", col: 0, row: 0, title: "step response: linear model" },
    sim: { x: "x2", y: "y2", col: 1, row: 0, title: "step response: nonlinear simulation" },
    load: { x: "x3", y: "y3", col: 0, row: 1, title: "load step at the plant input" },
    control: { x: "x4", y: "y4", col: 1, row: 1, title: "control signal and its limits" },
    mag: { x: "x5", y: "y5", col: 0, row: 2, title: "Bode of the loop L = C G, margins marked" },
    phase: { x: "x6", y: "y6", col: 0, row: 2 },
    nyquist: { x: "x7", y: "y7", col: 1, row: 2, title: "Nyquist of L with the Ms circle" },
  };
  const COLS = [[0, 0.45], [0.55, 1]];
  const ROWS_Y = [[0.73, 0.97], [0.39, 0.63], [0.0, 0.29]];
  const config = { displaylogo: false, responsive: true };
  const seen = new Set();

  function on(panel, trace, kind) {
    // a trace on a panel; the legend shows each kind (legendgroup) once
    const p = PANELS[panel];
    trace.xaxis = p.x;
    trace.yaxis = p.y;
    trace.legendgroup = kind;
    trace.showlegend = !seen.has(kind) && trace.showlegend !== false;
    if (trace.showlegend) seen.add(kind);
    trace.meta = panel;
    return trace;
  }

  function line(x, y, name, color, dash, extra) {
    return Object.assign(
      { x, y, name, type: "scatter", mode: "lines", line: { color, width: 1.6, dash: dash || "solid" } },
      extra || {}
    );
  }

  function hline(value, x0, x1, name, color) {
    return line([x0, x1], [value, value], name, color, "dot", { hoverinfo: "skip" });
  }

  function nonlinearStep(nl) {
    // the step part of the nonlinear run (before the load step)
    const n = nl.t.findIndex((t) => t >= nl.load_at);
    const end = n < 0 ? nl.t.length : n;
    return { t: nl.t.slice(0, end), y: nl.y.slice(0, end), u: nl.u.slice(0, end) };
  }

  function nonlinearLoad(nl, setpoint) {
    const n = nl.t.findIndex((t) => t >= nl.load_at);
    if (n < 0) return null;
    return {
      t: nl.t.slice(n).map((t) => t - nl.load_at),
      y: nl.y.slice(n).map((y) => (y === null ? null : y - setpoint)),
    };
  }

  function phaseRange(phase) {
    const ps = phase.filter((v) => v !== null);
    return [Math.max(Math.min(...ps), -450) - 10, Math.max(...ps) + 20];
  }

  function circle(cx, cy, r, n) {
    const x = [], y = [];
    for (let i = 0; i <= n; i++) {
      const a = (2 * Math.PI * i) / n;
      x.push(cx + r * Math.cos(a));
      y.push(cy + r * Math.sin(a));
    }
    return { x, y };
  }

  function axes(lay, panel, xtitle, ytitle, extra) {
    const p = PANELS[panel];
    const xa = "xaxis" + p.x.slice(1), ya = "yaxis" + p.y.slice(1);
    lay[xa] = Object.assign({ domain: COLS[p.col], anchor: p.y, zeroline: false,
      title: { text: xtitle, standoff: 2 } }, (extra || {}).x || {});
    lay[ya] = Object.assign({ domain: ROWS_Y[p.row], anchor: p.x, zeroline: false,
      title: { text: ytitle, standoff: 2 } }, (extra || {}).y || {});
    if (p.title) {
      lay.annotations.push({ text: p.title, xref: "paper", yref: "paper", x: COLS[p.col][0],
        y: ROWS_Y[p.row][1] + 0.005, xanchor: "left", yanchor: "bottom", showarrow: false,
        font: { size: 12 } });
    }
  }

  function figure() {
    seen.clear();
    const lin = state.linear;
    const nl = state.nonlinear;
    const pin = state.pinned;
    const plin = pin ? pin.linear : null;
    const traces = [];
    const lay = {
      margin: { l: 56, r: 14, t: 40, b: 40 },
      font: { size: 11 },
      showlegend: true,
      legend: { orientation: "h", x: 0, y: 1.0, yanchor: "bottom", font: { size: 11 } },
      annotations: [],
      hovermode: "closest",
    };
    const tEnd = lin.t[lin.t.length - 1];
    const sp = lin.step.setpoint;
    const y0 = state.target.operating_measurement;
    const dev = (ys) => ys.map((y) => (y === null ? null : y - y0));
    // step responses, side by side
    traces.push(on("step", line(lin.t, lin.step.y, "linear model", COLORS.linear), "linear"));
    if (plin) traces.push(on("step", line(plin.t, plin.step.y, "pinned", COLORS.pinned, "dash"), "pinned"));
    traces.push(on("step", hline(sp, 0, tEnd, "setpoint", "#444"), "setpoint"));
    if (nl) {
      const s = nonlinearStep(nl);
      traces.push(on("sim", line(s.t, s.y, "simulation (limits, slew, noise)", COLORS.nonlinear), "sim"));
    }
    if (pin && pin.nonlinear) {
      const s = nonlinearStep(pin.nonlinear);
      traces.push(on("sim", line(s.t, s.y, "pinned", COLORS.pinned, "dash"), "pinned"));
    }
    traces.push(on("sim", hline(sp, 0, tEnd, "setpoint", "#444"), "setpoint"));
    axes(lay, "step", "time [s]", "measurement");
    axes(lay, "sim", "time [s]", "measurement", { x: { range: [0, tEnd] }, y: { matches: "y" } });
    if (!nl) {
      lay.annotations.push({ text: "running…", xref: "x2 domain", yref: "y2 domain", x: 0.5, y: 0.5,
        showarrow: false, font: { size: 14, color: "#888" } });
    } else if (nl.diverged) {
      lay.annotations.push({ text: "DIVERGED", xref: "x2 domain", yref: "y2 domain", x: 0.5, y: 0.5,
        showarrow: false, font: { size: 16, color: COLORS.limit } });
    }
    // load step (the simulation under the linear model: its noise may be larger than the load)
    if (nl) {
      const ld = nonlinearLoad(nl, sp);
      if (ld) traces.push(on("load", line(ld.t, ld.y, "simulation", COLORS.nonlinear, "solid", { opacity: 0.8 }), "sim"));
    }
    traces.push(on("load", line(lin.t, dev(lin.load.y), "linear model", COLORS.linear), "linear"));
    if (plin) traces.push(on("load", line(plin.t, dev(plin.load.y), "pinned", COLORS.pinned, "dash"), "pinned"));
    axes(lay, "load", "time after the load step [s]", "deviation", { x: { range: [0, tEnd] } });
    const tg = state.target;
    lay.annotations[lay.annotations.length - 1].text =
      "load step of " + fmt(tg.load_size, 3) + " on " + tg.load_channel +
      (tg.load_channel !== tg.command ? " (as " + fmt(tg.load_input, 3) + " of command)" : "");
    // control signal
    if (nl) {
      const s = nonlinearStep(nl);
      traces.push(on("control", line(s.t, s.u, "simulation", COLORS.nonlinear, "solid", { opacity: 0.8 }), "sim"));
    }
    traces.push(on("control", line(lin.t, lin.control.u, "linear model", COLORS.linear), "linear"));
    if (plin) traces.push(on("control", line(plin.t, plin.control.u, "pinned", COLORS.pinned, "dash"), "pinned"));
    const [lo, hi] = lin.control.limits;
    if (lo !== null) traces.push(on("control", hline(lo, 0, tEnd, "output limits", COLORS.limit), "limit"));
    if (hi !== null) traces.push(on("control", hline(hi, 0, tEnd, "output limits", COLORS.limit), "limit"));
    const cy = {};
    if (lo !== null && hi !== null) {
      // the limits in view, and an unlimited linear spike not flattening the plot
      const vals = [];
      for (const tr of traces) if (tr.meta === "control") for (const v of tr.y) if (v !== null) vals.push(v);
      const span = hi - lo;
      const ymin = Math.max(Math.min(...vals, lo), lo - 2 * span);
      const ymax = Math.min(Math.max(...vals, hi), hi + 2 * span);
      cy.range = [ymin - 0.1 * span, ymax + 0.1 * span];
    }
    axes(lay, "control", "time [s]", "command", { x: { range: [0, tEnd] }, y: cy });
    // Bode with the margins
    const b = lin.bode;
    traces.push(on("mag", line(b.w, b.mag_db, "linear model", COLORS.linear), "linear"));
    traces.push(on("phase", line(b.w, b.phase_deg, "linear model", COLORS.linear), "linear"));
    if (plin) {
      traces.push(on("mag", line(plin.bode.w, plin.bode.mag_db, "pinned", COLORS.pinned, "dash"), "pinned"));
      traces.push(on("phase", line(plin.bode.w, plin.bode.phase_deg, "pinned", COLORS.pinned, "dash"), "pinned"));
    }
    const w0 = b.w[0], w1 = b.w[b.w.length - 1];
    traces.push(on("mag", line([w0, w1], [0, 0], "0 dB", "#444", "dot", { hoverinfo: "skip", showlegend: false }), "ref"));
    traces.push(on("phase", line([w0, w1], [-180, -180], "-180 deg", "#444", "dot", { hoverinfo: "skip", showlegend: false }), "ref"));
    const m = lin.markers;
    const gx = [], gy = [], gt = [];
    for (const c of m.gain_crossovers) {
      gx.push(c.w); gy.push(c.phase_deg);
      gt.push("PM " + fmt(c.pm_deg, 3) + "°");
    }
    traces.push(on("phase", { x: gx, y: gy, type: "scatter", mode: "markers+text", name: "phase margin",
      text: gt, textposition: "bottom right", cliponaxis: false, textfont: { size: 10, color: "#0b7a2d" },
      marker: { color: "#0b7a2d", size: 8, symbol: "diamond" } }, "pm"));
    const px = [], py = [], pt = [];
    for (const c of m.phase_crossovers) {
      if (c.phase_deg !== -180) continue;
      px.push(c.w); py.push(c.mag_db);
      // below the crossover (an unstable plant's), the gain may only shrink that much
      pt.push((c.gm_db > 0 ? "GM " : "gain-reduction margin ") + fmt(c.gm_db, 3) + " dB");
    }
    traces.push(on("mag", { x: px, y: py, type: "scatter", mode: "markers+text", name: "gain margin",
      text: pt, textposition: "top right", cliponaxis: false, textfont: { size: 10, color: "#8e44ad" },
      marker: { color: "#8e44ad", size: 8, symbol: "square" } }, "gm"));
    const mags = b.mag_db.filter((v) => v !== null);
    axes(lay, "mag", "", "|L| [dB]", {
      x: { type: "log", matches: "x6", showticklabels: false, title: { text: "" } },
      y: { range: [Math.max(Math.min(...mags), -80) - 5, Math.min(Math.max(...mags), 80) + 5] },
    });
    lay.yaxis5.domain = [0.165, ROWS_Y[2][1]];
    axes(lay, "phase", "frequency [rad/s]", "arg L [deg]", {
      x: { type: "log" }, y: { range: phaseRange(b.phase_deg), domain: [0, 0.135] },
    });
    // Nyquist with the Ms circle
    const nq = lin.nyquist;
    traces.push(on("nyquist", line(nq.re, nq.im, "linear model", COLORS.linear), "linear"));
    traces.push(on("nyquist", line(nq.re, nq.im.map((v) => (v === null ? null : -v)), "L(-jw)", COLORS.linear, "dot",
      { opacity: 0.5, showlegend: false }), "linear"));
    if (plin) traces.push(on("nyquist", line(plin.nyquist.re, plin.nyquist.im, "pinned", COLORS.pinned, "dash"), "pinned"));
    if (nq.ms_radius !== null) {
      const c = circle(-1, 0, nq.ms_radius, 120);
      traces.push(on("nyquist", line(c.x, c.y, "Ms circle", "#e67e22", "dash", { hoverinfo: "skip" }), "ms"));
    }
    traces.push(on("nyquist", { x: [-1], y: [0], type: "scatter", mode: "markers", name: "-1",
      marker: { color: "#c0392b", size: 9, symbol: "x" } }, "minus1"));
    axes(lay, "nyquist", "Re", "Im", { x: { range: [-3, 1.5] }, y: { range: [-2.2, 2.2], scaleanchor: "x7", scaleratio: 1 } });
    lay.annotations[lay.annotations.length - 1].text = "Nyquist of L with the Ms circle (Ms " + fmt(nq.ms, 3) + ")";
    return { traces, lay };
  }

  function draw() {
    if (!state.linear) return Promise.resolve();
    const { traces, lay } = figure();
    return Plotly.react("plots", traces, lay, config);
  }

  // the names of the traces on a panel (for the tests)
  window.robustpidPage.traces = (panel) =>
    ($("plots").data || []).filter((t) => t.meta === panel).map((t) => t.name);

  // ---------------------------------------------------------------- table, pin, export
  const ROWS = [
    ["rise time [s]", "rise_time_s", "time"],
    ["overshoot [%]", "overshoot_pct", "time"],
    ["settling (2 %) [s]", "settling_time_s", "time"],
    ["gain margin [dB]", "gain_margin_db", "robust"],
    ["phase margin [deg]", "phase_margin_deg", "robust"],
    ["Ms", "ms", "robust"],
    ["bandwidth [rad/s]", "bandwidth_rad_s", "robust"],
    ["crossover [rad/s]", "crossover_rad_s", "robust"],
  ];

  function cell(source, key, kind) {
    if (!source) return "…";
    const v = kind === "time" ? (source.figures || {})[key] : source[key];
    if (v === null && kind === "time") return "never";
    return fmt(v, 4);
  }

  function drawTable() {
    const tbody = $("figures").querySelector("tbody");
    const pin = state.pinned;
    const rows = [];
    for (const [label, key, kind] of ROWS) {
      const lin = kind === "time" ? state.linear : state.robust;
      const nl = kind === "time" ? cell(state.nonlinear, key, kind) : "";
      let pinned = "";
      if (pin) pinned = cell(kind === "time" ? pin.linear : pin.robust, key, kind);
      rows.push("<tr data-key=\"" + key + "\"><td>" + label + "</td><td class=\"lin\">" + cell(lin, key, kind) +
        "</td><td class=\"nl\">" + nl + "</td><td class=\"pinned-col\">" + pinned + "</td></tr>");
    }
    if (state.robust && !state.robust.stable) {
      rows.push("<tr><td colspan=\"4\" style=\"color:#b03a2e;text-align:left\">the closed loop is UNSTABLE</td></tr>");
    }
    tbody.innerHTML = rows.join("");
    for (const el of document.querySelectorAll(".pinned-col")) el.style.display = pin ? "" : "none";
  }

  function showExport() {
    const ex = state.linear.export;
    let python = ex.python;
    const json = Object.assign({}, ex.json);
    if (state.rateLimit !== null) {
      python = python.replace(/\)$/, ", output_rate_limit=" + state.rateLimit + ")");
      json.output_rate_limit = state.rateLimit;
    }
    $("export-python").value = "from robustpid import PID\npid = " + python;
    $("export-json").value = JSON.stringify(json, null, 2);
  }

  function pin() {
    if (!state.linear) return;
    state.pinned = {
      gains: Object.assign({}, state.gains),
      linear: state.linear,
      nonlinear: state.nonlinear,
      robust: state.robust,
    };
    $("unpin").disabled = false;
    $("pin").textContent = "pin this design instead";
    draw();
    drawTable();
  }

  function unpin() {
    state.pinned = null;
    $("unpin").disabled = true;
    $("pin").textContent = "pin this design";
    draw();
    drawTable();
  }

  async function copy(id) {
    const text = $(id).value;
    try {
      await navigator.clipboard.writeText(text);
      setStatus("copied", false);
    } catch (err) {
      $(id).select();
      setStatus("select and copy the text (the clipboard is not available)", false);
    }
  }

  function download() {
    const blob = new Blob([$("export-json").value + "\n"], { type: "application/json" });
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = "robustpid-" + state.target.name + "-gains.json";
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  }

  // ---------------------------------------------------------------- wiring
  function parseField(text) {
    // an empty field is null; a finite number is sent as one; anything else is sent as the
    // text, and the server says what is wrong with it
    const s = text.trim();
    if (s === "") return null;
    const x = Number(s);
    return Number.isFinite(x) ? x : s; // "nan", "inf", "1e999": JSON has no such number
  }

  function wire() {
    $("tau-slider").addEventListener("input", (e) => {
      state.tau = posToTau(Number(e.target.value));
      $("tau").value = shown(state.tau);
      redesign();
    });
    $("pm-slider").addEventListener("input", (e) => {
      state.pm = posToPm(Number(e.target.value));
      $("pm").value = shown(state.pm);
      redesign();
    });
    for (const [id, key] of [["tau", "tau"], ["pm", "pm"]]) {
      $(id).addEventListener("change", async (e) => {
        const v = parseField(e.target.value);
        const body = { response_time_s: state.tau, phase_margin_deg: state.pm };
        body[key === "tau" ? "response_time_s" : "phase_margin_deg"] = v;
        clearMessages([id]);
        const res = await post("design", body);
        if (res.superseded) return;
        if (res.error) {
          showMessage(id, res.error);
          return;
        }
        if (key === "tau") state.tau = v; else state.pm = v;
        syncDesignInputs();
        await redesign();
      });
    }
    for (const g of GAINS) {
      $(g + "-slider").addEventListener("input", (e) => {
        let v = fromLogSlider(Number(e.target.value), state.center[g], SPAN);
        if (g === "d_cutoff_hz") v = Math.min(v, 0.999 * state.target.nyquist_hz);
        state.gains[g] = Number(v.toPrecision(6));
        $(g).value = shown(state.gains[g]);
        refresh();
      });
      $(g).addEventListener("change", async (e) => {
        const v = parseField(e.target.value);
        const body = gainBody();
        body[g] = v;
        clearMessages([g]);
        const res = await post("linear", body);
        if (res.superseded) return;
        if (res.error) {
          showMessage(res.field || g, res.error);
          return;
        }
        state.gains[g] = v;
        if (v !== null && v > 0 && g !== "d_cutoff_hz") state.center[g] = v;
        syncGainInputs(false);
        refresh();
      });
    }
    $("output_rate_limit").addEventListener("change", async (e) => {
      const v = parseField(e.target.value);
      clearMessages(["output_rate_limit"]);
      const res = await post("nonlinear", Object.assign(gainBody(), { output_rate_limit: v }));
      if (res.superseded) return;
      if (res.error) {
        showMessage(res.field || "output_rate_limit", res.error);
        return;
      }
      state.rateLimit = v;
      state.nonlinear = res.data;
      draw();
      drawTable();
      if (state.linear) showExport();
    });
    $("pin").addEventListener("click", pin);
    $("unpin").addEventListener("click", unpin);
    $("copy-python").addEventListener("click", () => copy("export-python"));
    $("copy-json").addEventListener("click", () => copy("export-json"));
    $("download-json").addEventListener("click", download);
  }

  async function start() {
    try {
      const resp = await fetch("/api/target");
      state.target = await resp.json();
      $("target-label").textContent = state.target.label;
      document.title = "robustpid tuner: " + state.target.name;
      state.tau = state.target.nominal_response_time_s;
      state.pm = 60;
      syncDesignInputs();
      drawTable();
      wire();
      await redesign();
      window.robustpidPage.ready = true;
    } catch (err) {
      window.robustpidPage.errors.push(String(err));
      setStatus("the page could not start: " + err, true);
    }
  }

  window.addEventListener("DOMContentLoaded", start);
})();
