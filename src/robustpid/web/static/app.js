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
    const payload = Object.assign({}, body, { seq: state.seq });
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
    linearRedraw(body);
    robustRedraw(body);
    nonlinearRedraw(Object.assign({}, body, { output_rate_limit: state.rateLimit }));
  }

  async function linearRedraw(body) {
    const t0 = performance.now();
    const res = await post("linear", body);
    if (res.superseded) return;
    if (res.error) {
      showMessage(res.field || "kp", res.error);
      return;
    }
    clearMessages(GAINS);
    state.linear = res.data;
    await drawLinear();
    const ms = performance.now() - t0;
    timings.push({ ms, server_ms: res.data.server_ms });
    if (timings.length > 200) timings.shift();
    showTiming();
    drawTable();
    showExport();
    setStatus("", false);
    await drawNonlinear();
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
    setNonlinearTitle("nonlinear simulation: running…");
    const res = await post("nonlinear", body);
    if (res.superseded) return;
    if (res.error) {
      showMessage(res.field || "kp", res.error);
      setNonlinearTitle("nonlinear simulation: not run");
      return;
    }
    state.nonlinear = res.data;
    await drawNonlinear();
    drawTable();
  }

  function showTiming() {
    const last = timings[timings.length - 1];
    const sorted = timings.map((t) => t.ms).sort((a, b) => a - b);
    const median = sorted[Math.floor(sorted.length / 2)];
    $("timing").textContent =
      "linear redraw " + last.ms.toFixed(0) + " ms (server " + last.server_ms.toFixed(0) +
      " ms); median of " + timings.length + ": " + median.toFixed(0) + " ms";
    document.body.dataset.linearMs = last.ms.toFixed(1);
  }

  // ---------------------------------------------------------------- plots
  const base = {
    margin: { l: 52, r: 14, t: 48, b: 40 },
    font: { size: 11 },
    legend: { orientation: "h", x: 1, xanchor: "right", y: 1.12, yanchor: "bottom", font: { size: 10 },
      bgcolor: "rgba(255,255,255,0.6)" },
    showlegend: true,
  };
  const config = { displaylogo: false, responsive: true };

  function layout(title, xtitle, ytitle, extra) {
    return Object.assign({}, base, {
      title: { text: title, font: { size: 12 }, x: 0.02, y: 0.98, yanchor: "top" },
      xaxis: { title: { text: xtitle }, zeroline: false },
      yaxis: { title: { text: ytitle }, zeroline: false },
    }, extra || {});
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

  function pinnedLinear() {
    return state.pinned ? state.pinned.linear : null;
  }

  function stepTraces(lin, name, color, dash) {
    return line(lin.t, lin.step.y, name, color, dash);
  }

  async function drawLinear() {
    const lin = state.linear;
    const pin = pinnedLinear();
    const tEnd = lin.t[lin.t.length - 1];
    const sp = lin.step.setpoint;
    const jobs = [];
    // step, linear
    const step = [stepTraces(lin, "linear model", COLORS.linear)];
    if (pin) step.push(stepTraces(pin, "pinned", COLORS.pinned, "dash"));
    step.push(hline(sp, 0, tEnd, "setpoint", "#444"));
    jobs.push(Plotly.react("plot-step-linear", step,
      layout("step response: linear model", "time [s]", "measurement"), config));
    jobs.push(drawLoad());
    jobs.push(drawControl());
    jobs.push(drawBode());
    jobs.push(drawNyquist());
    await Promise.all(jobs);
  }

  function nonlinearStep(nl) {
    // the step part of the nonlinear run (before the load step)
    const n = nl.t.findIndex((t) => t >= nl.load_at);
    const end = n < 0 ? nl.t.length : n;
    return { t: nl.t.slice(0, end), y: nl.y.slice(0, end), u: nl.u.slice(0, end) };
  }

  function nonlinearLoad(nl, y0) {
    const n = nl.t.findIndex((t) => t >= nl.load_at);
    if (n < 0) return null;
    return {
      t: nl.t.slice(n).map((t) => t - nl.load_at),
      y: nl.y.slice(n).map((y) => (y === null ? null : y - y0)),
    };
  }

  function setNonlinearTitle(text) {
    const el = $("plot-step-nonlinear");
    if (el && el.layout) Plotly.relayout(el, { "title.text": text });
  }

  async function drawNonlinear() {
    const lin = state.linear;
    const nl = state.nonlinear;
    const pin = state.pinned;
    const traces = [];
    let title = "nonlinear simulation: running…";
    if (nl) {
      const s = nonlinearStep(nl);
      traces.push(line(s.t, s.y, "simulation (limits, noise)", COLORS.nonlinear));
      title = "step response: nonlinear simulation" + (nl.diverged ? " (DIVERGED)" : "");
    }
    if (pin && pin.nonlinear) {
      const s = nonlinearStep(pin.nonlinear);
      traces.push(line(s.t, s.y, "pinned", COLORS.pinned, "dash"));
    }
    if (lin) {
      const tEnd = lin.t[lin.t.length - 1];
      traces.push(hline(lin.step.setpoint, 0, tEnd, "setpoint", "#444"));
    }
    const lay = layout(title, "time [s]", "measurement");
    if (lin) lay.xaxis.range = [0, lin.t[lin.t.length - 1]];
    const jobs = [Plotly.react("plot-step-nonlinear", traces, lay, config)];
    if (nl && lin) {
      jobs.push(drawLoad());
      jobs.push(drawControl());
    }
    await Promise.all(jobs);
  }

  function drawLoad() {
    const lin = state.linear;
    const y0 = state.target.operating_measurement;
    const dev = (ys) => ys.map((y) => (y === null ? null : y - y0));
    const traces = [line(lin.t, dev(lin.load.y), "linear model", COLORS.linear)];
    const nl = state.nonlinear;
    if (nl) {
      const ld = nonlinearLoad(nl, lin.step.setpoint);
      if (ld) traces.push(line(ld.t, ld.y, "simulation", COLORS.nonlinear));
    }
    const pin = pinnedLinear();
    if (pin) traces.push(line(pin.t, dev(pin.load.y), "pinned", COLORS.pinned, "dash"));
    const lay = layout("load step " + fmt(state.target.load_size, 3) + " at the plant input",
      "time after the load step [s]", "deviation");
    lay.xaxis.range = [0, lin.t[lin.t.length - 1]];
    return Plotly.react("plot-load", traces, lay, config);
  }

  function drawControl() {
    const lin = state.linear;
    const tEnd = lin.t[lin.t.length - 1];
    const traces = [line(lin.t, lin.control.u, "linear model", COLORS.linear)];
    const nl = state.nonlinear;
    if (nl) {
      const s = nonlinearStep(nl);
      traces.push(line(s.t, s.u, "simulation", COLORS.nonlinear));
    }
    const pin = pinnedLinear();
    if (pin) traces.push(line(pin.t, pin.control.u, "pinned", COLORS.pinned, "dash"));
    const [lo, hi] = lin.control.limits;
    if (lo !== null) traces.push(hline(lo, 0, tEnd, "limit", COLORS.limit));
    if (hi !== null) traces.push(hline(hi, 0, tEnd, hi !== null && lo !== null ? "" : "limit", COLORS.limit));
    if (lo !== null && hi !== null) traces[traces.length - 1].showlegend = false;
    const lay = layout("control signal and its limits", "time [s]", "command");
    lay.xaxis.range = [0, tEnd];
    // show the limits, but keep an unlimited linear spike from flattening the plot
    const vals = [];
    for (const tr of traces) for (const v of tr.y) if (v !== null) vals.push(v);
    if (lo !== null && hi !== null) {
      const pad = 0.15 * (hi - lo);
      const ymin = Math.max(Math.min(...vals, lo), lo - 2 * (hi - lo));
      const ymax = Math.min(Math.max(...vals, hi), hi + 2 * (hi - lo));
      lay.yaxis.range = [ymin - pad, ymax + pad];
    }
    return Plotly.react("plot-control", traces, lay, config);
  }

  function drawBode() {
    const lin = state.linear;
    const b = lin.bode;
    const m = lin.markers;
    const traces = [
      line(b.w, b.mag_db, "|L| linear", COLORS.linear, "solid", { xaxis: "x", yaxis: "y" }),
      line(b.w, b.phase_deg, "arg L", COLORS.linear, "solid", { xaxis: "x2", yaxis: "y2", showlegend: false }),
    ];
    const pin = pinnedLinear();
    if (pin) {
      traces.push(line(pin.bode.w, pin.bode.mag_db, "pinned", COLORS.pinned, "dash", { xaxis: "x", yaxis: "y" }));
      traces.push(line(pin.bode.w, pin.bode.phase_deg, "pinned", COLORS.pinned, "dash",
        { xaxis: "x2", yaxis: "y2", showlegend: false }));
    }
    const w0 = b.w[0], w1 = b.w[b.w.length - 1];
    traces.push(line([w0, w1], [0, 0], "0 dB", "#444", "dot", { xaxis: "x", yaxis: "y", showlegend: false, hoverinfo: "skip" }));
    traces.push(line([w0, w1], [-180, -180], "-180 deg", "#444", "dot", { xaxis: "x2", yaxis: "y2", showlegend: false, hoverinfo: "skip" }));
    const annotations = [];
    const gx = [], gy = [], gtext = [];
    for (const c of m.gain_crossovers) {
      gx.push(c.w); gy.push(c.phase_deg);
      gtext.push("PM " + fmt(c.pm_deg, 3) + "° at " + fmt(c.w, 3) + " rad/s");
      annotations.push({ x: Math.log10(c.w), y: c.phase_deg, xref: "x2", yref: "y2",
        text: "PM " + fmt(c.pm_deg, 3) + "°", showarrow: true, arrowhead: 0, ax: 24, ay: -22, font: { size: 10, color: "#0b7a2d" } });
    }
    traces.push({ x: gx, y: gy, xaxis: "x2", yaxis: "y2", type: "scatter", mode: "markers", name: "phase margin",
      marker: { color: "#0b7a2d", size: 8, symbol: "diamond" }, text: gtext, hoverinfo: "text" });
    const px = [], py = [], ptext = [];
    for (const c of m.phase_crossovers) {
      if (c.phase_deg !== -180) continue;
      px.push(c.w); py.push(c.mag_db);
      // below the crossover (an unstable plant's), the gain may only shrink that much
      const kind = c.gm_db > 0 ? "GM " : "gain-reduction margin ";
      ptext.push(kind + fmt(c.gm_db, 3) + " dB at " + fmt(c.w, 3) + " rad/s");
      annotations.push({ x: Math.log10(c.w), y: c.mag_db, xref: "x", yref: "y",
        text: kind + fmt(c.gm_db, 3) + " dB", showarrow: true, arrowhead: 0, ax: 24, ay: c.gm_db > 0 ? 22 : -22,
        font: { size: 10, color: "#8e44ad" } });
    }
    traces.push({ x: px, y: py, xaxis: "x", yaxis: "y", type: "scatter", mode: "markers", name: "gain margin",
      marker: { color: "#8e44ad", size: 8, symbol: "square" }, text: ptext, hoverinfo: "text" });
    const mags = b.mag_db.filter((v) => v !== null);
    const lay = Object.assign({}, base, {
      title: { text: "Bode of the loop L = C G, margins marked", font: { size: 12 }, x: 0.02, y: 0.98, yanchor: "top" },
      xaxis: { type: "log", anchor: "y", domain: [0, 1], showticklabels: false, matches: "x2" },
      yaxis: { title: { text: "dB" }, domain: [0.52, 1], range: [Math.max(Math.min(...mags), -80) - 5, Math.min(Math.max(...mags), 80) + 5] },
      xaxis2: { type: "log", anchor: "y2", domain: [0, 1], title: { text: "frequency [rad/s]" } },
      yaxis2: { title: { text: "deg" }, domain: [0, 0.46], range: phaseRange(b.phase_deg) },
      annotations,
    });
    return Plotly.react("plot-bode", traces, lay, config);
  }

  function phaseRange(phase) {
    const ps = phase.filter((v) => v !== null);
    const top = Math.max(...ps);
    return [Math.max(Math.min(...ps), -450) - 10, top + 20];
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

  function drawNyquist() {
    const lin = state.linear;
    const nq = lin.nyquist;
    const traces = [
      line(nq.re, nq.im, "L(jw), w > 0", COLORS.linear),
      line(nq.re, nq.im.map((v) => (v === null ? null : -v)), "w < 0", COLORS.linear, "dot", { opacity: 0.5 }),
    ];
    const pin = pinnedLinear();
    if (pin) traces.push(line(pin.nyquist.re, pin.nyquist.im, "pinned", COLORS.pinned, "dash"));
    if (nq.ms_radius !== null) {
      const c = circle(-1, 0, nq.ms_radius, 120);
      traces.push(line(c.x, c.y, "Ms circle (Ms " + fmt(nq.ms, 3) + ")", "#e67e22", "dash", { hoverinfo: "skip" }));
    }
    traces.push({ x: [-1], y: [0], type: "scatter", mode: "markers", name: "-1",
      marker: { color: "#c0392b", size: 9, symbol: "x" } });
    const lay = layout("Nyquist of L with the Ms circle", "Re", "Im");
    lay.xaxis.range = [-3, 1.5];
    lay.yaxis.range = [-2.2, 2.2];
    lay.yaxis.scaleanchor = "x";
    lay.yaxis.scaleratio = 1;
    return Plotly.react("plot-nyquist", traces, lay, config);
  }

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
    drawLinear().then(drawNonlinear);
    drawTable();
  }

  function unpin() {
    state.pinned = null;
    $("unpin").disabled = true;
    $("pin").textContent = "pin this design";
    drawLinear().then(drawNonlinear);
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
    // an empty field is null; a number is sent as one; anything else is sent as the text, and
    // the server says what is wrong with it
    const s = text.trim();
    if (s === "") return null;
    const x = Number(s);
    return Number.isNaN(x) && s.toLowerCase() !== "nan" ? s : x;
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
      drawNonlinear();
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
