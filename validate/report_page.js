// The validation report page's script (validate/report.cpp inlines it into index.html; the
// page must work opened from disk, with no network and no library). It reads report.json's
// content from the page itself (#shadeval-report), filters the overview matrix, and shows
// one scene at a time in #scene-view: the images side by side, the A/B viewer on the float
// data of img/SCENE-data.js (validate/report_data.h: base64 PNGs carrying float32 bytes),
// metrics, named differences and the translation record.
(function () {
  "use strict";

  const report = JSON.parse(document.getElementById("shadeval-report").textContent);
  const meta = document.querySelector("meta[name=shadeval-generation]");
  const generation = meta ? meta.content : "";
  const scenes = new Map(report.scenes.map((s) => [s.name, s]));
  const severity = { fail: 0, error: 1, difference: 2, new: 3, skipped: 4, pass: 5 };

  function esc(v) {
    return String(v).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);
  }
  function num(v) {
    if (v === null || v === undefined) return "";
    if (typeof v !== "number") return String(v);
    if (v === 0) return "0";
    if (!isFinite(v) || Number.isInteger(v)) return String(v);
    return Math.abs(v) >= 1e4 || Math.abs(v) < 1e-3 ? v.toExponential(3) : String(+v.toPrecision(4));
  }

  // --- the overview matrix's filters --------------------------------------------------------

  function statusMatches(status, wanted) {
    if (!wanted) return true;
    if (wanted === "fail") return status === "fail" || status === "error";
    if (wanted === "not-pass") return status !== "pass";
    return status === wanted;
  }

  function applyFilters() {
    const wanted = document.getElementById("filter-status").value;
    const renderer = document.getElementById("filter-renderer").value;
    const text = document.getElementById("filter-text").value.trim().toLowerCase();
    document.querySelectorAll("#matrix [data-renderer]").forEach((el) => {
      el.classList.toggle("hidden", !!renderer && el.dataset.renderer !== renderer);
    });
    let shown = 0;
    const rows = document.querySelectorAll("#matrix tr.row");
    rows.forEach((row) => {
      const cells = Array.from(row.querySelectorAll("td.cell[data-status]")).filter((c) => !c.classList.contains("hidden"));
      const statusOk = !wanted || cells.some((c) => statusMatches(c.dataset.status, wanted));
      const textOk = !text || row.dataset.text.toLowerCase().includes(text);
      const visible = statusOk && textOk && (cells.length > 0 || !renderer);
      row.classList.toggle("hidden", !visible);
      if (visible) shown++;
    });
    document.getElementById("filter-count").textContent = shown + " of " + rows.length + " scenes";
  }

  // --- the viewer's float data -------------------------------------------------------------

  const dataCache = new Map(); // scene name -> Promise of the decoded data
  const pending = new Map(); // scene name -> {resolve, reject} until its script has run

  function base64Bytes(text) {
    const bin = atob(text);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return bytes;
  }

  // A PNG's RGBA bytes, without colour conversion (the PNGs hold data, not colours).
  async function pngPixels(text) {
    const blob = new Blob([base64Bytes(text)], { type: "image/png" });
    const bitmap = await createImageBitmap(blob, { colorSpaceConversion: "none", premultiplyAlpha: "none" });
    const canvas = document.createElement("canvas");
    canvas.width = bitmap.width;
    canvas.height = bitmap.height;
    const ctx = canvas.getContext("2d", { willReadFrequently: true });
    ctx.drawImage(bitmap, 0, 0);
    return { width: bitmap.width, height: bitmap.height, rgba: ctx.getImageData(0, 0, bitmap.width, bitmap.height).data };
  }

  // W x 4H RGB PNG, byte plane b in rows [bH, (b+1)H) -> W x H x 3 float32.
  async function decodeFloat(text, w, h) {
    const px = await pngPixels(text);
    if (px.width !== w || px.height !== 4 * h) throw new Error("float image is " + px.width + "x" + px.height + ", expected " + w + "x" + 4 * h);
    const n = w * h;
    const bits = new Uint32Array(n * 3);
    for (let p = 0; p < n; p++)
      for (let c = 0; c < 3; c++) {
        let v = 0;
        for (let b = 3; b >= 0; b--) v = v * 256 + px.rgba[(b * n + p) * 4 + c];
        bits[p * 3 + c] = v;
      }
    return new Float32Array(bits.buffer);
  }

  async function decodeData(d) {
    if (d.generation !== generation)
      throw new Error("the float data is of another run (generation " + d.generation + ", this page " + generation + "); run validate again");
    const mask = await pngPixels(d.mask);
    const classes = new Uint8Array(d.width * d.height);
    for (let p = 0; p < classes.length; p++) classes[p] = mask.rgba[p * 4];
    const images = {};
    for (const name of Object.keys(d.images)) images[name] = await decodeFloat(d.images[name], d.width, d.height);
    return { width: d.width, height: d.height, mask: classes, images: images };
  }

  // Called by img/SCENE-data.js.
  window.shadevalViewerData = function (d) {
    const p = pending.get(d.scene);
    if (!p) return;
    pending.delete(d.scene);
    decodeData(d).then(p.resolve, p.reject);
  };

  function loadData(scene) {
    if (dataCache.has(scene.name)) return dataCache.get(scene.name);
    const promise = new Promise((resolve, reject) => {
      if (!scene.viewer_data) {
        reject(new Error("this scene has no float data (no reference image)"));
        return;
      }
      pending.set(scene.name, { resolve: resolve, reject: reject });
      const el = document.createElement("script");
      el.src = scene.viewer_data;
      el.onerror = () => {
        pending.delete(scene.name);
        reject(new Error("cannot load " + scene.viewer_data));
      };
      document.head.appendChild(el);
    });
    dataCache.set(scene.name, promise);
    return promise;
  }

  // --- the A/B viewer ----------------------------------------------------------------------

  let viewer = null; // the open scene's viewer state

  function srgb(v) {
    return v <= 0.0031308 ? 12.92 * v : 1.055 * Math.pow(v, 1 / 2.4) - 0.055;
  }

  function draw() {
    const V = viewer;
    if (!V || !V.data) return;
    const w = V.data.width, h = V.data.height;
    const A = V.A, B = V.B;
    const img = V.ctx.createImageData(w, h);
    const out = img.data;
    const k = Math.pow(2, V.ev);
    const split = V.showA ? w : Math.round(V.wipe * w);
    const invGamma = 1 / V.gamma;
    for (let y = 0; y < h; y++)
      for (let x = 0; x < w; x++) {
        const p = y * w + x;
        const src = x < split ? A : B;
        let bad = false;
        for (let c = 0; c < 3; c++) {
          let v = V.mode === "diff" ? Math.abs(B[p * 3 + c] - A[p * 3 + c]) : src[p * 3 + c];
          if (!isFinite(v)) bad = true;
          v *= k;
          v = v > 0 ? (V.srgb ? srgb(v) : Math.pow(v, invGamma)) : 0;
          out[p * 4 + c] = v >= 1 ? 255 : Math.round(v * 255);
        }
        if (bad) {
          out[p * 4] = 255;
          out[p * 4 + 1] = 0;
          out[p * 4 + 2] = 255;
        }
        out[p * 4 + 3] = 255;
      }
    V.ctx.putImageData(img, 0, 0);
    V.canvas.style.width = w * V.zoom + "px";
    V.canvas.style.height = h * V.zoom + "px";
    const line = V.root.querySelector(".wipe-line");
    line.hidden = V.showA || V.mode === "diff" || split <= 0 || split >= w;
    line.style.left = split * V.zoom + "px";
    const label = V.root.querySelector(".stage .label");
    label.textContent =
      V.mode === "diff" ? "|" + V.nameB + " \u2212 " + V.nameA + "|"
      : V.showA ? "A: " + V.nameA
      : split > 0 ? "A: " + V.nameA + " | B: " + V.nameB
      : "B: " + V.nameB;
    drawRect();
    V.root.querySelector("[data-out=ev]").textContent = V.ev.toFixed(1);
    V.root.querySelector("[data-out=gamma]").textContent = V.srgb ? "sRGB" : V.gamma.toFixed(2);
    V.root.querySelector("[data-out=wipe]").textContent = Math.round(V.wipe * 100) + " %";
    V.root.querySelector("[data-out=zoom]").textContent = V.zoom + "\u00d7";
  }

  function drawRect() {
    const V = viewer;
    const el = V.root.querySelector(".stage .rect");
    const r = V.rect;
    el.hidden = !r;
    if (!r) return;
    el.style.left = r.x0 * V.zoom + "px";
    el.style.top = r.y0 * V.zoom + "px";
    el.style.width = (r.x1 - r.x0) * V.zoom + "px";
    el.style.height = (r.y1 - r.y0) * V.zoom + "px";
  }

  function pixelAt(e) {
    const V = viewer;
    const box = V.canvas.getBoundingClientRect();
    const x = Math.floor(((e.clientX - box.left) / box.width) * V.data.width);
    const y = Math.floor(((e.clientY - box.top) / box.height) * V.data.height);
    return { x: Math.max(0, Math.min(V.data.width - 1, x)), y: Math.max(0, Math.min(V.data.height - 1, y)) };
  }

  const kClass = ["outside", "interior", "edge"];

  // The pixel inspector: the values themselves (data-v holds the full float32 value).
  function inspect(x, y) {
    const V = viewer;
    const p = y * V.data.width + x;
    const root = V.root.querySelector(".inspector");
    root.querySelector("[data-k=pixel]").textContent = "(" + x + ", " + y + ")";
    root.dataset.x = x;
    root.dataset.y = y;
    root.querySelector("[data-k=class]").textContent = kClass[V.data.mask[p]] || "?";
    let worst = 0;
    for (let c = 0; c < 3; c++) {
      const a = V.A[p * 3 + c], b = V.B[p * 3 + c];
      const cells = { ref: a, render: b, diff: b - a };
      for (const key of Object.keys(cells)) {
        const td = root.querySelector("[data-k=" + key + "][data-c='" + c + "']");
        td.dataset.v = String(cells[key]);
        td.textContent = cells[key].toPrecision(7);
      }
      worst = Math.max(worst, Math.abs(b - a));
    }
    root.querySelector("[data-k=absmax]").textContent = worst.toExponential(3);
  }

  // The region statistic: |render - reference| over channel values inside the rectangle.
  function regionStats(r) {
    const V = viewer;
    const w = V.data.width;
    const s = { pixels: 0, interior: 0, nonfinite: 0, max: 0, sum: 0, values: 0, interior_max: 0, interior_sum: 0, interior_values: 0 };
    for (let y = r.y0; y < r.y1; y++)
      for (let x = r.x0; x < r.x1; x++) {
        const p = y * w + x;
        s.pixels++;
        const inside = V.data.mask[p] === 1;
        if (inside) s.interior++;
        let finite = true;
        for (let c = 0; c < 3; c++) if (!isFinite(V.A[p * 3 + c]) || !isFinite(V.B[p * 3 + c])) finite = false;
        if (!finite) {
          s.nonfinite++;
          continue;
        }
        for (let c = 0; c < 3; c++) {
          const d = Math.abs(V.B[p * 3 + c] - V.A[p * 3 + c]);
          s.max = Math.max(s.max, d);
          s.sum += d;
          s.values++;
          if (inside) {
            s.interior_max = Math.max(s.interior_max, d);
            s.interior_sum += d;
            s.interior_values++;
          }
        }
      }
    s.mean = s.values ? s.sum / s.values : 0;
    s.interior_mean = s.interior_values ? s.interior_sum / s.interior_values : 0;
    return s;
  }

  function showRegion(r) {
    const V = viewer;
    V.rect = r;
    drawRect();
    const s = regionStats(r);
    V.region = s;
    const el = V.root.querySelector(".region");
    el.dataset.max = String(s.max);
    el.dataset.mean = String(s.mean);
    el.dataset.pixels = String(s.pixels);
    el.innerHTML =
      "<b>region</b> x " + r.x0 + "\u2013" + (r.x1 - 1) + ", y " + r.y0 + "\u2013" + (r.y1 - 1) + ": " + s.pixels + " px (" + s.interior + " interior" +
      (s.nonfinite ? ", " + s.nonfinite + " NaN/Inf" : "") + ")<br>|" + esc(V.nameB) + " \u2212 " + esc(V.nameA) + "|: max " + s.max.toExponential(3) +
      ", mean " + s.mean.toExponential(3) + "; interior: max " + s.interior_max.toExponential(3) + ", mean " + s.interior_mean.toExponential(3);
  }

  function viewerHtml(nameB) {
    return (
      "<h3>A/B viewer</h3><div class=small>A = reference, B = " + esc(nameB) +
      ". Hold <b>F</b> (or click the image) to flick to A; drag a rectangle for its max/mean error; " +
      "move the pointer to read values.</div>" +
      "<div class=controls>" +
      "<span class=ctl><label for=v-mode>view</label> <select id=v-mode data-c=mode><option value=ab>A/B</option><option value=diff>|B \u2212 A|</option></select></span>" +
      "<span class=ctl><label for=v-wipe>wipe (A left of the line)</label> <input id=v-wipe data-c=wipe type=range min=0 max=1 step=0.005 value=0> <output data-out=wipe></output></span>" +
      "<span class=ctl><label for=v-ev>exposure (EV)</label> <input id=v-ev data-c=ev type=range min=-10 max=10 step=0.1 value=0> <output data-out=ev></output></span>" +
      "<span class=ctl><label for=v-gamma>gamma</label> <input id=v-gamma data-c=gamma type=range min=0.5 max=3 step=0.05 value=2.2> <output data-out=gamma></output></span>" +
      "<span class=ctl><label for=v-srgb>sRGB curve</label> <input id=v-srgb data-c=srgb type=checkbox checked></span>" +
      "<span class=ctl>zoom <button data-c=zoom-out>\u2212</button> <button data-c=zoom-in>+</button> <output data-out=zoom></output></span>" +
      "<span class=ctl><button data-c=flicker>flick A/B</button> <button data-c=reset>reset</button></span>" +
      "</div>" +
      "<div class=viewer><div class=stage-wrap><div class=stage><canvas class=view></canvas><div class=wipe-line hidden></div><div class=rect hidden></div><div class=label></div></div></div>" +
      "<div><table class=inspector><tr><th>pixel</th><td colspan=3 data-k=pixel>\u2013</td></tr><tr><th>mask</th><td colspan=3 data-k=class>\u2013</td></tr>" +
      "<tr><th></th><th>R</th><th>G</th><th>B</th></tr>" +
      ["ref", "render", "diff"].map((k) => "<tr><th>" + (k === "ref" ? "reference" : k === "render" ? esc(nameB) : "B \u2212 A") + "</th>" + [0, 1, 2].map((c) => "<td data-k=" + k + " data-c=" + c + "></td>").join("") + "</tr>").join("") +
      "<tr><th>max |B \u2212 A|</th><td colspan=3 data-k=absmax></td></tr></table>" +
      "<p class='region small'>drag a rectangle on the image for its error statistics</p></div></div>"
    );
  }

  function setupViewer(root, scene, result, data) {
    const nameB = result ? result.renderer : "reference";
    const B = data.images[nameB] || data.images.reference;
    const V = {
      root: root, scene: scene.name, nameA: "reference", nameB: nameB, data: data, A: data.images.reference, B: B,
      zoom: Math.max(1, Math.min(4, Math.floor(720 / data.width))), ev: 0, gamma: 2.2, srgb: true, wipe: 0, showA: false, mode: "ab", rect: null, drag: null,
    };
    V.defaultZoom = V.zoom;
    viewer = V;
    V.canvas = root.querySelector("canvas.view");
    V.canvas.width = data.width;
    V.canvas.height = data.height;
    V.ctx = V.canvas.getContext("2d", { willReadFrequently: true });
    const c = (name) => root.querySelector("[data-c=" + name + "]");
    c("mode").addEventListener("change", (e) => { V.mode = e.target.value; draw(); });
    c("wipe").addEventListener("input", (e) => { V.wipe = +e.target.value; draw(); });
    c("ev").addEventListener("input", (e) => { V.ev = +e.target.value; draw(); });
    c("gamma").addEventListener("input", (e) => { V.gamma = +e.target.value; V.srgb = false; c("srgb").checked = false; draw(); });
    c("srgb").addEventListener("change", (e) => { V.srgb = e.target.checked; draw(); });
    c("zoom-in").addEventListener("click", () => { V.zoom = Math.min(32, V.zoom * 2); draw(); });
    c("zoom-out").addEventListener("click", () => { V.zoom = Math.max(1, V.zoom / 2); draw(); });
    c("flicker").addEventListener("click", () => { V.showA = !V.showA; draw(); });
    c("reset").addEventListener("click", () => {
      Object.assign(V, { zoom: V.defaultZoom, ev: 0, gamma: 2.2, srgb: true, wipe: 0, showA: false, mode: "ab", rect: null });
      c("mode").value = "ab"; c("wipe").value = 0; c("ev").value = 0; c("gamma").value = 2.2; c("srgb").checked = true;
      draw();
    });
    V.canvas.addEventListener("mousemove", (e) => {
      const p = pixelAt(e);
      inspect(p.x, p.y);
      if (V.drag && (p.x !== V.drag.x || p.y !== V.drag.y)) {
        V.drag.moved = true;
        V.rect = { x0: Math.min(p.x, V.drag.x), y0: Math.min(p.y, V.drag.y), x1: Math.max(p.x, V.drag.x) + 1, y1: Math.max(p.y, V.drag.y) + 1 };
        drawRect();
      }
    });
    V.canvas.addEventListener("mousedown", (e) => {
      e.preventDefault();
      const p = pixelAt(e);
      V.drag = { x: p.x, y: p.y, moved: false };
    });
    window.addEventListener("mouseup", () => {
      if (!V.drag || viewer !== V) return;
      const d = V.drag;
      V.drag = null;
      if (d.moved && V.rect) showRegion(V.rect);
      else {
        V.showA = !V.showA;
        draw();
      }
    });
    draw();
  }

  function flickKey(e, down) {
    if (!viewer || e.key.toLowerCase() !== "f" || e.ctrlKey || e.metaKey || e.altKey) return;
    const t = e.target;
    if (t && (t.tagName === "INPUT" && t.type !== "range" && t.type !== "checkbox" || t.tagName === "TEXTAREA" || t.tagName === "SELECT")) return;
    if (viewer.showA === down) return;
    viewer.showA = down;
    draw();
  }
  document.addEventListener("keydown", (e) => flickKey(e, true));
  document.addEventListener("keyup", (e) => flickKey(e, false));

  // --- a scene's panel ---------------------------------------------------------------------

  function metricsTable(m) {
    if (!m) return "";
    const rows = [["max abs", "max_abs"], ["max rel", "max_rel"], ["mean abs", "mean_abs"], ["RMSE", "rmse"], ["SSIM", "ssim"], ["FLIP", "flip"], ["pixels", "pixels"]];
    return (
      "<table class=m><tr><th></th><th>interior (gated)</th><th>edge</th><th>all</th></tr>" +
      rows.map(([label, key]) => "<tr><td>" + label + "</td><td>" + num(m[key]) + "</td><td>" + num(m.edge[key]) + "</td><td>" + num(m.all[key]) + "</td></tr>").join("") +
      "</table><div class=small>max at (" + m.max_at[0] + ", " + m.max_at[1] + ", " + (m.max_at[2] >= 0 ? "RGB"[m.max_at[2]] : "-") + ")</div>"
    );
  }

  function differencesHtml(r) {
    if (!r.differences || !r.differences.length) return "<p class=small>No named differences: the export is exact up to the renderer's arithmetic.</p>";
    return (
      "<table class=m><tr><th>difference</th><th>scope</th><th>region px</th><th>explains px</th><th>max |error| inside</th><th>mean</th><th>predicted</th><th>detail</th></tr>" +
      r.differences.map((d) => "<tr><td><b>" + esc(d.id) + "</b></td><td>" + esc(d.scope) + "</td><td>" + num(d.pixels) + "</td><td>" + num(d.explained) + "</td><td>" + num(d.max_error) + "</td><td>" + num(d.mean_error) + "</td><td>" + (d.predicted === "unbounded" ? "unbounded" : d.predicted === undefined ? "" : "\u2264 " + num(d.predicted)) + "</td><td class=small>" + esc(d.detail) + "</td></tr>").join("") +
      "</table>"
    );
  }

  function params(o) {
    if (o === null || o === undefined) return "";
    if (typeof o !== "object") return esc(o);
    if (Array.isArray(o)) return "<code>&lt;" + o.map(num).join(", ") + "&gt;</code>";
    return Object.keys(o).map((k) => "<div><code>" + esc(k) + "</code> " + (o[k] !== null && typeof o[k] === "object" && !Array.isArray(o[k]) ? "<div style='margin-left:1em'>" + params(o[k]) + "</div>" : params(o[k])) + "</div>").join("");
  }

  function translationHtml(r) {
    const t = r.translation;
    if (!t) return "";
    const target = t.renderer === "povray" ? "pov" : "cycles";
    const head = t.renderer === "povray" ? "POV-Ray" : "Cycles (" + esc(t.mode) + ")";
    const section = (title, items, label) =>
      "<tr><th colspan=4>" + title + "</th></tr>" +
      items.map((m) => "<tr><td>" + label(m) + "</td><td>" + params(m.spec) + "</td><td>" + params(m[target]) + "</td><td class=small>" + esc(m.why) + "</td></tr>").join("");
    return (
      "<table class=translation><tr><th></th><th>the scene (spec)</th><th>" + head + "</th><th>why</th></tr>" +
      section("materials", t.materials || [], (m) => "material " + m.index + (m.name ? " <b>" + esc(m.name) + "</b>" : "")) +
      section("lights", t.lights || [], (l) => "light " + l.index) +
      "</table><div class=small>passes: " + esc(typeof t.passes === "string" ? t.passes : JSON.stringify(t.passes)) + "</div>"
    );
  }

  function figure(src, caption, w, h) {
    if (!src) return "";
    const size = w && h ? " width=" + w + " height=" + h : "";
    return "<figure><img src=\"" + esc(src) + "\" alt=\"" + esc(caption) + "\"" + size + "><figcaption>" + esc(caption) + "</figcaption></figure>";
  }

  function defaultRenderer(scene) {
    const others = scene.results.filter((r) => r.renderer !== "reference");
    if (!others.length) return "reference";
    return others.slice().sort((a, b) => (severity[a.status] ?? 5) - (severity[b.status] ?? 5))[0].renderer;
  }

  function openScene(name, rendererName) {
    const scene = scenes.get(name);
    const view = document.getElementById("scene-view");
    if (!scene) return false;
    const renderer = rendererName && scene.results.some((r) => r.renderer === rendererName) ? rendererName : defaultRenderer(scene);
    const result = scene.results.find((r) => r.renderer === renderer);
    const ref = scene.results.find((r) => r.renderer === "reference");
    const zoom = scene.width ? Math.max(1, Math.min(2, Math.floor(360 / scene.width))) : 1;
    const w = scene.width * zoom, h = scene.height * zoom;
    let html =
      "<h2 id=scene-title>" + esc(scene.name) + " <span class='small'>(" + esc(scene.file) + ")</span></h2><p>" + esc(scene.description) + "</p>" +
      "<p><a href=\"#overview\">\u2190 overview</a></p><div class=tabs>" +
      scene.results.map((r) => "<button class='" + esc(r.status) + (r.renderer === renderer ? " active" : "") + "' data-renderer=\"" + esc(r.renderer) + "\">" + esc(r.renderer) + ": " + esc(r.status) + "</button>").join("") +
      "</div>";
    if (result) {
      html += "<p><b>" + esc(result.renderer) + "</b>: <span class='" + esc(result.status) + "'>" + esc(result.status) + "</span> \u2014 " + esc(result.reason) +
        (result.gate ? "<br><span class=small>gate: " + esc(result.gate.description) + "</span>" : "") +
        "<br><span class=small>" + num(result.time_s) + " s" + (result.cached ? " (cached)" : "") + "</span></p>";
      html += "<div class=side>" + figure(scene.reference_image, "reference", w, h) +
        (result.renderer !== "reference" ? figure(result.image, result.renderer, w, h) : "") +
        figure(result.heatmap, "|difference|, log scale: black 1e-6, orange 1e-4, yellow 0.1", w, h) +
        figure(result.regions, "named differences' regions: cyan bounded, magenta unbounded", w, h) +
        (result.profile ? "<figure><img src=\"" + esc(result.profile) + "\" alt=\"profile\"><figcaption>intensity profile across the highlight</figcaption></figure>" : "") +
        "</div>";
    }
    html += "<div id=viewer-root><p class=small>loading the float data\u2026</p></div>";
    if (result && result.renderer !== "reference") {
      html += "<h3>Metrics</h3>" + metricsTable(result.metrics);
      html += "<div style='display:flex;gap:2em;flex-wrap:wrap'><div><h3>Named differences</h3>" + differencesHtml(result) + "</div>" +
        (result.translation ? "<div><h3>Translation record</h3>" + translationHtml(result) + "</div>" : "") + "</div>";
      if (result.log) html += "<h3>Log</h3><pre>" + esc(result.log) + "</pre>";
    } else if (ref) {
      html += "<p class=small>the reference: " + esc(ref.reason) + "</p>";
    }
    view.innerHTML = html;
    view.hidden = false;
    view.dataset.scene = scene.name;
    view.dataset.renderer = renderer;
    view.querySelectorAll(".tabs button").forEach((b) => b.addEventListener("click", () => {
      location.hash = "scene=" + encodeURIComponent(scene.name) + "&renderer=" + encodeURIComponent(b.dataset.renderer);
    }));
    viewer = null;
    const root = view.querySelector("#viewer-root");
    const canView = result && result.status !== "error" || renderer === "reference";
    if (!canView) {
      root.innerHTML = "<p class=small>no render to view (" + esc(result ? result.status : "none") + ")</p>";
      root.dataset.ready = "none";
    } else {
      loadData(scene).then(
        (data) => {
          if (view.dataset.scene !== scene.name || view.dataset.renderer !== renderer) return;
          if (renderer !== "reference" && !data.images[renderer]) {
            root.innerHTML = "<p class=small>no float data for " + esc(renderer) + "</p>";
            root.dataset.ready = "none";
            return;
          }
          root.innerHTML = viewerHtml(renderer);
          setupViewer(root, scene, result, data);
          root.dataset.ready = "yes";
        },
        (err) => {
          root.innerHTML = "<p class=note>" + esc(err.message) + "</p>";
          root.dataset.ready = "error";
        });
    }
    return true;
  }

  function route() {
    const m = /^#scene=([^&]+)(?:&renderer=(.+))?$/.exec(location.hash);
    if (!m) return;
    if (openScene(decodeURIComponent(m[1]), m[2] ? decodeURIComponent(m[2]) : "")) document.getElementById("scene-view").scrollIntoView();
  }

  // --- start -------------------------------------------------------------------------------

  function start() {
    for (const id of ["filter-status", "filter-renderer", "filter-text"]) {
      document.getElementById(id).addEventListener("input", applyFilters);
      document.getElementById(id).addEventListener("change", applyFilters);
    }
    // Links to what this page does not hold (the bench, the stress summary) go.
    document.querySelectorAll("nav a[data-needs]").forEach((a) => {
      if (!document.getElementById(a.dataset.needs)) a.remove();
    });
    applyFilters();
    window.addEventListener("hashchange", route);
    route();
  }

  // For the browser tests: the open viewer's state and its numbers.
  window.shadevalReport = {
    openScene: openScene,
    viewer: () => viewer && { scene: viewer.scene, renderer: viewer.nameB, width: viewer.data.width, height: viewer.data.height, zoom: viewer.zoom, ev: viewer.ev, wipe: viewer.wipe, showA: viewer.showA, region: viewer.region || null },
  };

  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
  else start();
})();
