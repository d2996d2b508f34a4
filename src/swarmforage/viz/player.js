/* swarmforage recording player: plain JavaScript on a <canvas>, no network, no libraries.
 *
 * SwarmforagePlayer(root, data) fills the empty element `root` with the player and plays the
 * recording `data` built by swarmforage.viz.player.player_data (see its docstring for the
 * encoding: base64 little-endian typed arrays, positions quantised to 16 bits over the arena).
 * Several players may share one page (a notebook): all state lives in the closure, all
 * elements are found through `root`. `root.sfpPlayer` exposes a small API for scripts and
 * tests: frame, nFrames, playing, play(), pause(), step(d), seek(f), setLayer(name, on),
 * robotClient(i) (CSS px inside the arena canvas) and worldToDevice(x, y) (canvas pixels).
 */
(function () {
  "use strict";
  if (window.SwarmforagePlayer) return;

  var SPEEDS = [1, 2, 5, 10, 20, 30, 60, 120, 300];
  var LAYERS = [["targets", "targets"], ["nest", "nest"], ["robots", "robots"], ["signals", "signals"],
                ["trails", "trails"], ["carried", "carried"]];
  var TRAIL_S = 20;   // simulated s of trail behind each robot
  var FADE_S = 30;    // simulated s over which a picked target fades
  var ARENA_PX = 600; // CSS px, width = height of the arena canvas
  var CHART_H = 110;  // CSS px, height of the picks chart

  function decode(s) {
    var bin = atob(s), out = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out.buffer;
  }

  function make(tag, parent, attrs, text) {
    var e = document.createElement(tag);
    if (attrs) for (var k in attrs) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    if (parent) parent.appendChild(e);
    return e;
  }

  function clock(t) {
    var m = Math.floor(t / 60), s = t - 60 * m;
    return m + ":" + (s < 10 ? "0" : "") + s.toFixed(1);
  }

  function niceLength(x) { // largest 1, 2 or 5 × 10^k not above x
    var p = Math.pow(10, Math.floor(Math.log10(x))), best = p;
    [1, 2, 5].forEach(function (m) { if (m * p <= x) best = m * p; });
    return best;
  }

  function Player(root, data) {
    var n = data.n, F = data.F, T = data.T, L = data.L;
    var times = new Float64Array(decode(data.times));
    var posq = new Uint16Array(decode(data.pos));
    var headq = new Uint8Array(decode(data.heading));
    var mode = new Uint8Array(decode(data.mode)); // state + 16 * broadcast signal
    var state = new Uint8Array(F * n), signal = new Uint8Array(F * n);
    for (var m = 0; m < F * n; m++) { state[m] = mode[m] & 15; signal[m] = mode[m] >> 4; }
    var carried = new Uint8Array(decode(data.carried));
    var targets = new Float32Array(decode(data.targets));
    var pickFrame = new Uint32Array(decode(data.pick_frame));
    var picked = new Uint32Array(F); // targets picked by frame f
    for (var k = 0; k < T; k++) if (pickFrame[k] < F) picked[pickFrame[k]]++;
    for (var f0 = 1; f0 < F; f0++) picked[f0] += picked[f0 - 1];
    var trailFrames = Math.max(1, Math.round(TRAIL_S / Math.max(1e-9, data.every)));
    var ctrl = (data.controller || []).map(function (c) { // per-robot controller fields, (F, n) float32
      return {name: c.name, whole: c.whole, v: new Float32Array(decode(c.values))};
    });

    function px(f, i) { return posq[2 * (f * n + i)] * L / 65535 - L / 2; }
    function py(f, i) { return posq[2 * (f * n + i) + 1] * L / 65535 - L / 2; }
    function heading(f, i) { return headq[f * n + i] * 2 * Math.PI / 256; }

    // ---------------------------------------------------------------- the page
    root.classList.add("sfp");
    root.setAttribute("tabindex", "0");
    root.textContent = "";
    var caption = make("div", root, {"class": "sfp-caption", "data-role": "caption"});
    var main = make("div", root, {"class": "sfp-main"});
    var arena = make("canvas", main, {"class": "sfp-arena", "data-role": "arena"});
    var side = make("div", main, {"class": "sfp-side"});
    make("div", side, {"class": "sfp-head"}, "layers");
    var layerBoxes = {}, layers = {};
    LAYERS.forEach(function (pair) {
      var lab = make("label", side, {"class": "sfp-layer"});
      var box = make("input", lab, {"type": "checkbox", "data-layer": pair[0]});
      box.checked = true;
      layers[pair[0]] = true;
      lab.appendChild(document.createTextNode(" " + pair[1]));
      box.addEventListener("change", function () { layers[pair[0]] = box.checked; draw(); });
      layerBoxes[pair[0]] = box;
    });
    make("div", side, {"class": "sfp-head"}, "legend");
    data.states.forEach(function (name, s) {
      var row = make("div", side, {"class": "sfp-key"});
      make("span", row, {"class": "sfp-dot", "style": "background:" + data.colours.state[s]});
      row.appendChild(document.createTextNode(" " + name));
    });
    data.signals.forEach(function (name, s) {
      if (s === 0) return; // silent: no ring
      var row = make("div", side, {"class": "sfp-key"});
      make("span", row, {"class": "sfp-ring", "style": "border-color:" + data.colours.signal[s]});
      row.appendChild(document.createTextNode(" " + name));
    });
    var info = make("div", side, {"class": "sfp-info", "data-role": "info"}, "hover or click a robot");
    var controls = make("div", root, {"class": "sfp-controls"});
    var back = make("button", controls, {"type": "button", "data-role": "back", "title": "one frame back (←)"}, "\u25C0\u25AE");
    var play = make("button", controls, {"type": "button", "data-role": "play", "title": "play / pause (space)"}, "\u25B6 play");
    var fwd = make("button", controls, {"type": "button", "data-role": "fwd", "title": "one frame forward (→)"}, "\u25AE\u25B6");
    var timeline = make("input", controls, {"type": "range", "data-role": "timeline", "min": "0",
                                             "max": String(F - 1), "step": "1", "value": "0"});
    var counter = make("span", controls, {"class": "sfp-counter", "data-role": "counter"});
    var speedLab = make("label", controls, {"class": "sfp-speed"}, "speed ");
    var speedSel = make("select", speedLab, {"data-role": "speed"});
    SPEEDS.forEach(function (s) {
      var o = make("option", speedSel, {"value": String(s)}, s + "\u00D7");
      if (s === data.speed) o.selected = true;
    });
    var chart = make("canvas", root, {"class": "sfp-chart", "data-role": "chart"});

    var dpr = window.devicePixelRatio || 1;
    function size(c, w, h) {
      c.style.width = w + "px"; c.style.height = h + "px";
      c.width = Math.round(w * dpr); c.height = Math.round(h * dpr);
      var ctx = c.getContext("2d");
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      return ctx;
    }
    var ctx = size(arena, ARENA_PX, ARENA_PX);
    var cctx = size(chart, ARENA_PX, CHART_H);

    // world (m, y up) -> canvas CSS px; the arena plus a 4 % margin fills the canvas
    var span = L * 1.08, scale = ARENA_PX / span;
    function cx(x) { return (x + span / 2) * scale; }
    function cy(y) { return (span / 2 - y) * scale; }
    var rPx = Math.max(3, data.r * scale);

    // ---------------------------------------------------------------- drawing
    var frame = 0, hover = -1, pinned = -1;

    function drawArena(f) {
      var t = times[f];
      ctx.fillStyle = "#ffffff";
      ctx.fillRect(0, 0, ARENA_PX, ARENA_PX);
      ctx.strokeStyle = data.colours.wall; ctx.lineWidth = 1.5;
      ctx.strokeRect(cx(-L / 2), cy(L / 2), L * scale, L * scale);
      if (layers.nest) {
        ctx.fillStyle = data.colours.nest;
        ctx.beginPath(); ctx.arc(cx(0), cy(0), Math.max(2, data.nest * scale), 0, 2 * Math.PI); ctx.fill();
      }
      if (layers.targets) {
        var tr = Math.max(1.5, 0.12 * scale);
        for (var k = 0; k < T; k++) {
          var x = cx(targets[2 * k]), y = cy(targets[2 * k + 1]);
          if (pickFrame[k] <= f) { // picked: a grey ring, the filled dot fading out over FADE_S
            var fade = 1 - (t - times[pickFrame[k]]) / FADE_S;
            ctx.strokeStyle = data.colours.picked; ctx.lineWidth = 1;
            ctx.beginPath(); ctx.arc(x, y, tr, 0, 2 * Math.PI); ctx.stroke();
            if (fade <= 0) continue;
            ctx.globalAlpha = fade;
          }
          ctx.fillStyle = data.colours.target;
          ctx.beginPath(); ctx.arc(x, y, tr, 0, 2 * Math.PI); ctx.fill();
          ctx.globalAlpha = 1;
        }
      }
      var i;
      if (layers.trails && f > 0) {
        var f1 = Math.max(0, f - trailFrames);
        ctx.lineWidth = 1; ctx.globalAlpha = 0.45;
        for (i = 0; i < n; i++) {
          ctx.strokeStyle = data.colours.state[state[f * n + i]];
          ctx.beginPath(); ctx.moveTo(cx(px(f1, i)), cy(py(f1, i)));
          for (var g = f1 + 1; g <= f; g++) ctx.lineTo(cx(px(g, i)), cy(py(g, i)));
          ctx.stroke();
        }
        ctx.globalAlpha = 1;
      }
      if (layers.signals) {
        ctx.lineWidth = 1.5;
        for (i = 0; i < n; i++) {
          var s = signal[f * n + i];
          if (!s) continue;
          ctx.strokeStyle = data.colours.signal[s];
          ctx.beginPath(); ctx.arc(cx(px(f, i)), cy(py(f, i)), rPx * data.ring, 0, 2 * Math.PI); ctx.stroke();
        }
      }
      if (layers.robots) {
        for (i = 0; i < n; i++) {
          var X = cx(px(f, i)), Y = cy(py(f, i)), h = heading(f, i);
          ctx.fillStyle = data.colours.state[state[f * n + i]];
          ctx.beginPath(); ctx.arc(X, Y, rPx, 0, 2 * Math.PI); ctx.fill();
          ctx.strokeStyle = "#ffffff"; ctx.lineWidth = Math.max(1, rPx / 3);
          ctx.beginPath(); ctx.moveTo(X, Y); ctx.lineTo(X + rPx * Math.cos(h), Y - rPx * Math.sin(h)); ctx.stroke();
        }
      }
      if (layers.carried) {
        ctx.font = "bold 10px sans-serif"; ctx.textAlign = "left"; ctx.textBaseline = "bottom";
        ctx.fillStyle = "#000000";
        for (i = 0; i < n; i++) {
          var c = carried[f * n + i];
          if (c) ctx.fillText(String(c), cx(px(f, i)) + rPx, cy(py(f, i)) - rPx);
        }
      }
      var sel = pinned >= 0 ? pinned : hover;
      if (sel >= 0) {
        ctx.strokeStyle = "#000000"; ctx.lineWidth = 1.5;
        ctx.beginPath(); ctx.arc(cx(px(f, sel)), cy(py(f, sel)), rPx + 3, 0, 2 * Math.PI); ctx.stroke();
      }
      // clock and counters in the top margin, scale bar in the bottom margin
      var margin = 0.04 * L * scale;
      ctx.fillStyle = "#000000"; ctx.font = "13px monospace"; ctx.textBaseline = "middle";
      ctx.textAlign = "left"; ctx.fillText("t = " + clock(t) + " (" + t.toFixed(1) + " s)", cx(-L / 2), margin / 2);
      var load = 0;
      for (i = 0; i < n; i++) load += carried[f * n + i];
      ctx.textAlign = "right";
      ctx.fillText("picked " + picked[f] + " / " + T + (layers.carried ? "  carried " + load : ""), cx(L / 2), margin / 2);
      var bar = niceLength(L / 5), x0 = cx(-L / 2), yb = ARENA_PX - margin / 2;
      ctx.strokeStyle = "#000000"; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(x0, yb); ctx.lineTo(x0 + bar * scale, yb);
      ctx.moveTo(x0, yb - 4); ctx.lineTo(x0, yb + 4); ctx.moveTo(x0 + bar * scale, yb - 4);
      ctx.lineTo(x0 + bar * scale, yb + 4); ctx.stroke();
      ctx.textAlign = "left"; ctx.font = "12px sans-serif";
      ctx.fillText(bar + " m", x0 + bar * scale + 6, yb);
    }

    var chartBack = document.createElement("canvas");
    var chartL = 34, chartR = 8, chartT = 16, chartB = 18;
    function chartX(t) { return chartL + (t - times[0]) / Math.max(1e-9, times[F - 1] - times[0]) * (ARENA_PX - chartL - chartR); }
    function chartY(c) { return CHART_H - chartB - c / Math.max(1, T) * (CHART_H - chartT - chartB); }
    (function drawChartBack() {
      var b = size(chartBack, ARENA_PX, CHART_H);
      b.fillStyle = "#ffffff"; b.fillRect(0, 0, ARENA_PX, CHART_H);
      b.strokeStyle = "#888888"; b.lineWidth = 1;
      b.strokeRect(chartL, chartT, ARENA_PX - chartL - chartR, CHART_H - chartT - chartB);
      b.fillStyle = "#333333"; b.font = "11px sans-serif"; b.textBaseline = "middle";
      b.textAlign = "right"; b.fillText(String(T), chartL - 4, chartY(T)); b.fillText("0", chartL - 4, chartY(0));
      b.textAlign = "left"; b.fillText("targets picked", chartL + 4, chartT - 8);
      b.textAlign = "right"; b.fillText(clock(times[F - 1]), ARENA_PX - chartR, CHART_H - chartB / 2);
      b.textAlign = "left"; b.fillText(clock(times[0]), chartL, CHART_H - chartB / 2);
      b.strokeStyle = data.colours.target; b.lineWidth = 1.5;
      b.beginPath(); b.moveTo(chartX(times[0]), chartY(picked[0]));
      for (var g = 1; g < F; g++) { b.lineTo(chartX(times[g]), chartY(picked[g - 1])); b.lineTo(chartX(times[g]), chartY(picked[g])); }
      b.stroke();
    })();

    function drawChart(f) {
      cctx.setTransform(1, 0, 0, 1, 0, 0);
      cctx.drawImage(chartBack, 0, 0);
      cctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      var x = chartX(times[f]);
      cctx.strokeStyle = "#d62728"; cctx.lineWidth = 1.5;
      cctx.beginPath(); cctx.moveTo(x, chartT); cctx.lineTo(x, CHART_H - chartB); cctx.stroke();
      cctx.fillStyle = "#d62728"; cctx.font = "11px sans-serif"; cctx.textBaseline = "middle";
      cctx.textAlign = x > ARENA_PX / 2 ? "right" : "left";
      cctx.fillText(picked[f] + " / " + T, x + (x > ARENA_PX / 2 ? -4 : 4), chartT + 10);
    }

    function describe(i, f) {
      var s = signal[f * n + i];
      return "robot " + i + ": state " + data.states[state[f * n + i]] + " \u00B7 signal mode " + data.signals[s] +
        (s ? " (broadcasting)" : "") + " \u00B7 carried " + carried[f * n + i] + " \u00B7 at (" +
        px(f, i).toFixed(2) + ", " + py(f, i).toFixed(2) + ") m \u00B7 heading " +
        Math.round(heading(f, i) * 180 / Math.PI) + "\u00B0" +
        ctrl.map(function (c) {
          var x = c.v[f * n + i];
          return " \u00B7 " + c.name + " " + (c.whole || !isFinite(x) ? String(x) : String(Number(x.toPrecision(4))));
        }).join("");
    }

    function draw() {
      var f = frame;
      drawArena(f);
      drawChart(f);
      counter.textContent = "frame " + f + " / " + (F - 1) + " \u00B7 t = " + times[f].toFixed(1) + " s";
      caption.textContent = data.caption + " \u00B7 t = " + clock(times[f]);
      root.setAttribute("data-frame", String(f));
      timeline.value = String(f);
      var sel = pinned >= 0 ? pinned : hover;
      info.textContent = sel >= 0 ? describe(sel, f) : "hover or click a robot";
      info.setAttribute("data-robot", String(sel));
    }

    // ---------------------------------------------------------------- playback
    var playing = false, simTime = 0, last = 0, speed = data.speed;
    function show(f) { frame = Math.max(0, Math.min(F - 1, f)); draw(); }
    function tick(now) {
      if (!playing) return;
      simTime += (now - last) / 1000 * speed;
      last = now;
      var f = frame;
      while (f + 1 < F && times[f + 1] <= simTime + 1e-9) f++;
      if (f !== frame) show(f);
      if (frame >= F - 1) { pause(); return; }
      requestAnimationFrame(tick);
    }
    function start() {
      if (playing) return;
      if (frame >= F - 1) show(0);
      playing = true; simTime = times[frame]; last = performance.now();
      play.textContent = "\u275A\u275A pause"; root.setAttribute("data-playing", "1");
      requestAnimationFrame(tick);
    }
    function pause() {
      playing = false;
      play.textContent = "\u25B6 play"; root.setAttribute("data-playing", "0");
    }
    function step(d) { pause(); show(frame + d); }
    function seek(f) { show(f); simTime = times[frame]; }

    play.addEventListener("click", function () { if (playing) pause(); else start(); });
    back.addEventListener("click", function () { step(-1); });
    fwd.addEventListener("click", function () { step(1); });
    timeline.addEventListener("input", function () { seek(parseInt(timeline.value, 10)); });
    speedSel.addEventListener("change", function () { speed = parseFloat(speedSel.value); });
    root.addEventListener("keydown", function (e) {
      var tag = e.target.tagName;
      if (tag === "INPUT" || tag === "SELECT") return; // the slider, a checkbox, the speed list: their own keys
      if (e.key === " " && tag !== "BUTTON") { if (playing) pause(); else start(); e.preventDefault(); } // a button clicks itself
      else if (e.key === "ArrowRight") { step(1); e.preventDefault(); }
      else if (e.key === "ArrowLeft") { step(-1); e.preventDefault(); }
    });
    function chartSeek(e) {
      var r = chart.getBoundingClientRect();
      var u = (e.clientX - r.left - chartL) / (ARENA_PX - chartL - chartR), t = times[0] + u * (times[F - 1] - times[0]);
      var f = 0;
      while (f + 1 < F && times[f + 1] <= t) f++;
      seek(f);
    }
    chart.addEventListener("click", chartSeek);

    function nearest(e) {
      var r = arena.getBoundingClientRect(), mx = e.clientX - r.left, my = e.clientY - r.top;
      var best = -1, bestD = Math.max(8, 1.5 * rPx);
      for (var i = 0; i < n; i++) {
        var d = Math.hypot(cx(px(frame, i)) - mx, cy(py(frame, i)) - my);
        if (d <= bestD) { best = i; bestD = d; }
      }
      return best;
    }
    arena.addEventListener("mousemove", function (e) { var h = nearest(e); if (h !== hover) { hover = h; draw(); } });
    arena.addEventListener("mouseleave", function () { hover = -1; draw(); });
    arena.addEventListener("click", function (e) { pinned = nearest(e); draw(); });

    root.sfpPlayer = {
      get frame() { return frame; },
      get playing() { return playing; },
      get clock() { return [simTime, last]; }, // playback's own clock: simulated s reached, at page time (ms)
      nFrames: F,
      play: start, pause: pause, step: step, seek: seek,
      setLayer: function (name, on) { layerBoxes[name].checked = !!on; layers[name] = !!on; draw(); },
      robotClient: function (i) { return [cx(px(frame, i)), cy(py(frame, i))]; },
      worldToDevice: function (x, y) { return [Math.round(cx(x) * dpr), Math.round(cy(y) * dpr)]; }
    };
    show(0);
    if (data.autoplay) start();
  }

  window.SwarmforagePlayer = Player;
})();
