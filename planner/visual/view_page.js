// hexaplan viewer: the glue between the page's data and plotly.js (see view_page.py).
function viewerMain() {
  "use strict";
  window.viewerErrors = [];
  function fail(msg) {
    window.viewerErrors.push(String(msg));
    document.getElementById("errors").textContent = window.viewerErrors.join("\n");
  }
  window.addEventListener("error", function (e) { fail(e.message); });
  window.addEventListener("unhandledrejection", function (e) { fail(e.reason); });
  var D = JSON.parse(document.getElementById("view-data").textContent);
  var LEG_COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"];
  var clip = null, k = 0, playing = false, last = null, acc = 0;
  var scene = document.getElementById("scene");
  var angles = document.getElementById("angles");
  var speeds = document.getElementById("speeds");
  var slider = document.getElementById("frame");
  var select = document.getElementById("clip");
  var speedSel = document.getElementById("speed");

  function col(a, j) { return a.map(function (r) { return r[j]; }); }
  function frameTraces(c, f) {
    var L = c.legs[f], out = [];
    var body = [0, 1, 2, 5, 4, 3, 0].map(function (i) { return L[i][0]; });
    out.push({x: body.map(function (p) { return p[0]; }), y: body.map(function (p) { return p[1]; }),
              z: body.map(function (p) { return p[2]; })});
    for (var i = 0; i < 6; i++) {
      out.push({x: L[i].map(function (p) { return p[0]; }), y: L[i].map(function (p) { return p[1]; }),
                z: L[i].map(function (p) { return p[2]; })});
    }
    out.push({x: L.map(function (l) { return l[3][0]; }), y: L.map(function (l) { return l[3][1]; }),
              z: L.map(function (l) { return l[3][2]; }),
              "marker.color": [c.contact[f].map(function (d) { return d ? "#000" : "#e0a000"; })]});
    var sup = c.support[f].concat(c.support[f].length ? [c.support[f][0]] : []);
    out.push({x: sup.map(function (i) { return L[i][3][0]; }), y: sup.map(function (i) { return L[i][3][1]; }),
              z: sup.map(function () { return 0; })});
    return out;
  }
  function sceneData(c) {
    var traces = [], t = frameTraces(c, 0);
    traces.push({type: "scatter3d", mode: "lines", name: "body", x: t[0].x, y: t[0].y, z: t[0].z,
                 line: {color: "#333", width: 8}});
    for (var i = 0; i < 6; i++) {
      traces.push({type: "scatter3d", mode: "lines+markers", name: D.legs[i], x: t[i + 1].x,
                   y: t[i + 1].y, z: t[i + 1].z, line: {color: LEG_COLORS[i], width: 7},
                   marker: {size: 3, color: LEG_COLORS[i]}});
    }
    traces.push({type: "scatter3d", mode: "markers", name: "feet (black: down)", x: t[7].x,
                 y: t[7].y, z: t[7].z, marker: {size: 5, color: t[7]["marker.color"][0]}});
    traces.push({type: "scatter3d", mode: "lines", name: "support polygon", x: t[8].x, y: t[8].y,
                 z: t[8].z, line: {color: "#00a050", width: 4}});
    var lo = [1e9, 1e9], hi = [-1e9, -1e9];
    for (var j = 0; j < 6; j++) {
      var xs = c.legs.map(function (F) { return F[j][3][0]; });
      var ys = c.legs.map(function (F) { return F[j][3][1]; });
      var zs = c.legs.map(function (F) { return F[j][3][2]; });
      xs.concat([]).forEach(function (v) { lo[0] = Math.min(lo[0], v); hi[0] = Math.max(hi[0], v); });
      ys.forEach(function (v) { lo[1] = Math.min(lo[1], v); hi[1] = Math.max(hi[1], v); });
      traces.push({type: "scatter3d", mode: "lines", name: D.legs[j] + " foot path", x: xs, y: ys, z: zs,
                   line: {color: LEG_COLORS[j], width: 1}, opacity: 0.5, showlegend: false});
    }
    var gx = [], gy = [], gz = [], step = 50;
    var x0 = Math.floor((lo[0] - 150) / step) * step, x1 = Math.ceil((hi[0] + 150) / step) * step;
    var y0 = Math.floor((lo[1] - 150) / step) * step, y1 = Math.ceil((hi[1] + 150) / step) * step;
    for (var x = x0; x <= x1; x += step) { gx.push(x, x, null); gy.push(y0, y1, null); gz.push(0, 0, null); }
    for (var y = y0; y <= y1; y += step) { gx.push(x0, x1, null); gy.push(y, y, null); gz.push(0, 0, null); }
    traces.push({type: "scatter3d", mode: "lines", name: "ground (50 mm grid)", x: gx, y: gy, z: gz,
                 line: {color: "#ccc", width: 1}, hoverinfo: "skip"});
    return traces;
  }
  function chart(div, values, title, unit, limits) {
    var traces = [];
    for (var j = 0; j < D.joints.length; j++) {
      traces.push({type: "scatter", mode: "lines", name: D.joints[j], x: clip.t, y: col(values, j),
                   line: {width: 1, color: LEG_COLORS[Math.floor(j / 3)],
                          dash: ["solid", "dash", "dot"][j % 3]}});
    }
    var shapes = [{type: "line", xref: "x", yref: "paper", x0: 0, x1: 0, y0: 0, y1: 1,
                   line: {color: "#000", width: 1.5}}];
    limits.forEach(function (v) {
      shapes.push({type: "line", xref: "paper", yref: "y", x0: 0, x1: 1, y0: v, y1: v,
                   line: {color: "#c00", width: 1, dash: "dash"}});
    });
    return Plotly.newPlot(div, traces, {title: {text: title, font: {size: 13}},
      margin: {l: 50, r: 10, t: 30, b: 35}, showlegend: false, shapes: shapes,
      xaxis: {title: {text: "time [s]"}}, yaxis: {title: {text: unit}}},
      {displaylogo: false, responsive: false});
  }
  function uniq(a) { return a.filter(function (v, i) { return a.indexOf(v) === i; }); }
  function load(index) {
    clip = D.clips[index];
    k = 0;
    slider.max = clip.t.length - 1;
    slider.value = 0;
    var lo = uniq(D.lower_deg), hi = uniq(D.upper_deg), vmax = uniq(D.speed_limit_deg_s);
    return Promise.all([
      Plotly.newPlot(scene, sceneData(clip), {margin: {l: 0, r: 0, t: 0, b: 0},
        scene: {aspectmode: "data", xaxis: {title: {text: "x [mm]"}}, yaxis: {title: {text: "y [mm]"}},
                zaxis: {title: {text: "z [mm]"}}, camera: {eye: {x: -1.4, y: -1.4, z: 0.9}}},
        legend: {x: 0, y: 1}, uirevision: "keep"}, {displaylogo: false}),
      chart(angles, clip.angles, "joint angles, with the joint limits", "deg", lo.concat(hi)),
      chart(speeds, clip.speed, "joint speed per frame, with the servo limit", "deg/s", vmax)
    ]).then(function () { show(0); });
  }
  function show(f) {
    k = Math.max(0, Math.min(clip.t.length - 1, f));
    slider.value = k;
    var t = frameTraces(clip, k);
    var idx = [0, 1, 2, 3, 4, 5, 6, 7, 8];
    Plotly.restyle(scene, {x: t.map(function (u) { return u.x; }), y: t.map(function (u) { return u.y; }),
                           z: t.map(function (u) { return u.z; })}, idx);
    Plotly.restyle(scene, {"marker.color": t[7]["marker.color"]}, [7]);
    var tt = clip.t[k];
    [angles, speeds].forEach(function (d) {
      Plotly.relayout(d, {"shapes[0].x0": tt, "shapes[0].x1": tt});
    });
    var down = clip.contact[k].reduce(function (a, b) { return a + b; }, 0);
    document.getElementById("figures").textContent =
      "time " + tt.toFixed(2) + " s   frame " + k + " of " + (clip.t.length - 1) +
      "   segment " + clip.parts[clip.segment[k]] + "\nfeet down " + down +
      "   stability margin " + clip.margin[k].toFixed(1) + " mm   peak speed " +
      (100 * clip.peak_speed_fraction[k]).toFixed(1) + " % of the servo limit";
  }
  function tick(now) {
    if (!playing) { last = null; return; }
    if (last !== null) {
      acc += (now - last) / 1000 * Number(speedSel.value);
      var steps = Math.floor(acc / D.period_s);
      if (steps > 0) { acc -= steps * D.period_s; show((k + steps) % clip.t.length); }
    }
    last = now;
    window.requestAnimationFrame(tick);
  }
  D.clips.forEach(function (c, i) {
    var o = document.createElement("option");
    o.value = i; o.textContent = c.name; select.appendChild(o);
  });
  select.addEventListener("change", function () { load(Number(select.value)); });
  slider.addEventListener("input", function () { show(Number(slider.value)); });
  document.getElementById("play").addEventListener("click", function () { setPlaying(!playing); });
  function setPlaying(on) {
    playing = on;
    document.getElementById("play").textContent = playing ? "pause" : "play";
    if (playing) { window.requestAnimationFrame(tick); }
  }
  // A live page (view --watch) reloads itself when the page on disk changes, keeping the
  // clip, frame, camera, speed and playing state for this tab in sessionStorage.
  var STAMP = JSON.parse(document.getElementById("live-stamp").textContent);
  var STATE_KEY = "hexaplan-view:" + location.pathname;
  function camera() { return (scene.layout && scene.layout.scene && scene.layout.scene.camera) || null; }
  function keep() {
    sessionStorage.setItem(STATE_KEY, JSON.stringify({clip: clip ? clip.name : null, frame: k,
      camera: camera(), speed: speedSel.value, playing: playing}));
  }
  function kept() {
    try { return JSON.parse(sessionStorage.getItem(STATE_KEY) || "null"); } catch (e) { return null; }
  }
  var state = STAMP ? kept() : null, first = 0, reloading = false;
  if (state) {
    D.clips.forEach(function (c, i) { if (c.name === state.clip) { first = i; } });
    select.value = first;
    if (state.speed) { speedSel.value = state.speed; }
  }
  if (STAMP) {
    window.hexaplanLive = function (onDisk) {
      if (onDisk !== STAMP && !reloading) { reloading = true; keep(); window.location.reload(); }
    };
    var polls = 0;
    window.setInterval(function () {
      var s = document.createElement("script");
      s.src = "view.stamp.js?" + (polls++);
      s.onload = s.onerror = function () { s.remove(); };
      document.head.appendChild(s);
    }, 500);
  }
  window.viewer = {ready: false, show: function (f) { show(f); }, frame: function () { return k; },
                   load: function (i) { return load(i); }, camera: camera,
                   clip: function () { return clip.name; }, stamp: STAMP};
  load(first).then(function () {
    if (!state) { return null; }
    show(state.frame || 0);
    if (state.playing) { setPlaying(true); }
    return state.camera ? Plotly.relayout(scene, {"scene.camera": state.camera}) : null;
  }).then(function () { window.viewer.ready = true; }, fail);
}

(function () {
  "use strict";
  var packed = document.getElementById("plotly-gz").textContent.trim();
  var bytes = Uint8Array.from(atob(packed), function (c) { return c.charCodeAt(0); });
  var stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
  new Response(stream).text().then(function (code) {
    var s = document.createElement("script");
    s.textContent = code;
    document.head.appendChild(s);
    viewerMain();
  }, function (e) {
    document.getElementById("errors").textContent = "could not unpack plotly.js: " + e;
  });
})();
