/* The report's image viewer (compare/report/viewer.py): self-contained, no network.
   Each .viewer element holds its data inline (<script type="application/json">) or names a
   script file beside the page (data-src) that sets window.compareViewerData[id]; it is read
   when the viewer is first visible (its <details> opened). */
(function () {
  "use strict";

  // IEEE 754 half -> float, for every 16-bit pattern (the pixels travel as float16).
  const HALF = (function () {
    const t = new Float32Array(65536);
    for (let h = 0; h < 65536; h++) {
      const s = h & 0x8000 ? -1 : 1, e = (h >> 10) & 0x1f, m = h & 0x3ff;
      t[h] = e === 0 ? s * m * Math.pow(2, -24)
        : e === 31 ? (m ? NaN : s * Infinity) : s * (1 + m / 1024) * Math.pow(2, e - 15);
    }
    return t;
  })();

  async function unpack(b64) {
    const bin = atob(b64), bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
    const u16 = new Uint16Array(await new Response(stream).arrayBuffer());
    const f = new Float32Array(u16.length);
    for (let i = 0; i < u16.length; i++) f[i] = HALF[u16[i]];
    return f;
  }

  // CIELAB of display-referred linear sRGB (clipped to [0, 1]) with the shared white; CIE 15:2004.
  function labOf(rgb, M, W) {
    const n = rgb.length / 3, out = new Float64Array(rgb.length);
    const f = t => t > 216 / 24389 ? Math.cbrt(t) : (24389 / 27 * t + 16) / 116;
    for (let i = 0; i < n; i++) {
      const c = [0, 1, 2].map(k => Math.min(Math.max(rgb[3 * i + k], 0), 1));
      const xyz = M.map(row => row[0] * c[0] + row[1] * c[1] + row[2] * c[2]);
      const fx = f(xyz[0] / W[0]), fy = f(xyz[1] / W[1]), fz = f(xyz[2] / W[2]);
      out[3 * i] = 116 * fy - 16; out[3 * i + 1] = 500 * (fx - fy); out[3 * i + 2] = 200 * (fy - fz);
    }
    return out;
  }

  // CIEDE2000 (kL = kC = kH = 1), as in Sharma, Wu & Dalal (2005), Color Res. Appl. 30(1).
  function de2000(L1, a1, b1, L2, a2, b2) {
    const rad = Math.PI / 180, p25 = Math.pow(25, 7);
    const C1 = Math.hypot(a1, b1), C2 = Math.hypot(a2, b2), Cb = (C1 + C2) / 2;
    const G = 0.5 * (1 - Math.sqrt(Math.pow(Cb, 7) / (Math.pow(Cb, 7) + p25)));
    const ap1 = (1 + G) * a1, ap2 = (1 + G) * a2;
    const Cp1 = Math.hypot(ap1, b1), Cp2 = Math.hypot(ap2, b2);
    const hue = (b, a) => { if (a === 0 && b === 0) return 0; const h = Math.atan2(b, a) / rad; return h < 0 ? h + 360 : h; };
    const hp1 = hue(b1, ap1), hp2 = hue(b2, ap2);
    const dL = L2 - L1, dC = Cp2 - Cp1;
    let dh = 0;
    if (Cp1 * Cp2 !== 0) { dh = hp2 - hp1; if (dh > 180) dh -= 360; else if (dh < -180) dh += 360; }
    const dH = 2 * Math.sqrt(Cp1 * Cp2) * Math.sin(dh * rad / 2);
    const Lb = (L1 + L2) / 2, Cpb = (Cp1 + Cp2) / 2;
    let hb = hp1 + hp2;
    if (Cp1 * Cp2 !== 0) {
      if (Math.abs(hp1 - hp2) <= 180) hb = (hp1 + hp2) / 2;
      else hb = hp1 + hp2 < 360 ? (hp1 + hp2 + 360) / 2 : (hp1 + hp2 - 360) / 2;
    }
    const T = 1 - 0.17 * Math.cos((hb - 30) * rad) + 0.24 * Math.cos(2 * hb * rad)
      + 0.32 * Math.cos((3 * hb + 6) * rad) - 0.2 * Math.cos((4 * hb - 63) * rad);
    const dTheta = 30 * Math.exp(-Math.pow((hb - 275) / 25, 2));
    const RC = 2 * Math.sqrt(Math.pow(Cpb, 7) / (Math.pow(Cpb, 7) + p25));
    const SL = 1 + 0.015 * Math.pow(Lb - 50, 2) / Math.sqrt(20 + Math.pow(Lb - 50, 2));
    const SC = 1 + 0.045 * Cpb, SH = 1 + 0.015 * Cpb * T;
    const RT = -Math.sin(2 * dTheta * rad) * RC;
    return Math.sqrt(Math.pow(dL / SL, 2) + Math.pow(dC / SC, 2) + Math.pow(dH / SH, 2)
      + RT * (dC / SC) * (dH / SH));
  }

  const srgb = v => v <= 0.0031308 ? 12.92 * v : 1.055 * Math.pow(v, 1 / 2.4) - 0.055;
  const fmt = (v, d) => Number.isFinite(v) ? v.toFixed(d) : String(v);
  const SCALES = ["fixed", "scene", "log"];

  class Viewer {
    constructor(root, data) {
      this.root = root; this.d = data; this.w = data.w; this.h = data.h;
      this.q = sel => root.querySelector(sel);
      this.a = +root.dataset.a; this.b = +root.dataset.b;
      this.flipped = false; this.mode = "flip"; this.split = 0.5; this.exposure = 0;
      this.scale = "fixed"; this.labs = {}; this.des = {};
      this.img = this.q("canvas.vw-img"); this.dem = this.q("canvas.vw-de");
      this.off = [document.createElement("canvas"), document.createElement("canvas"), document.createElement("canvas")];
      for (const c of this.off) { c.width = this.w; c.height = this.h; }
      this.fit();
    }
    async load() {
      this.px = await Promise.all(this.d.pixels.map(unpack));
      this.noise = this.d.noise ? await unpack(this.d.noise) : null;
      // a map the page computed for the default pair replaces the browser's for that pair
      this.given = this.d.delta_e ? { key: this.d.delta_e.pair.join(","), map: await unpack(this.d.delta_e.map) } : null;
      this.bind(); this.refresh();
      this.root.classList.add("ready"); this.root.dataset.ready = "1";
    }
    lab(i) { return this.labs[i] || (this.labs[i] = labOf(this.px[i], this.d.rgb_to_xyz, this.d.white)); }
    deMap() {
      const key = this.a + "," + this.b;
      if (this.des[key]) return this.des[key];
      const n = this.w * this.h;
      let m;
      if (this.given && this.given.key === key) m = this.given.map;
      else {
        const A = this.lab(this.a), B = this.lab(this.b);
        m = new Float32Array(n);
        for (let i = 0; i < n; i++) m[i] = de2000(B[3 * i], B[3 * i + 1], B[3 * i + 2], A[3 * i], A[3 * i + 1], A[3 * i + 2]);
      }
      const fin = Array.from(m).filter(Number.isFinite).sort((x, y) => x - y);
      const p99 = fin.length ? fin[Math.min(fin.length - 1, Math.floor(0.99 * (fin.length - 1)))] : 0;
      return (this.des[key] = { map: m, p99: Math.max(p99, 1e-3), nFinite: fin.length });
    }
    vmax(de) { return this.scale === "fixed" ? this.d.fixed_max : this.scale === "scene" ? de.p99 : 100; }
    drawImageData(idx, canvas) {
      const ctx = canvas.getContext("2d"), id = ctx.createImageData(this.w, this.h), p = this.px[idx];
      const k = Math.pow(2, this.exposure);
      for (let i = 0; i < this.w * this.h; i++) {
        const r = p[3 * i], g = p[3 * i + 1], b = p[3 * i + 2];
        if (!(Number.isFinite(r) && Number.isFinite(g) && Number.isFinite(b))) {
          id.data.set([0, 255, 255, 255], 4 * i); continue;
        }
        for (let c = 0; c < 3; c++) id.data[4 * i + c] = Math.round(255 * srgb(Math.min(Math.max(p[3 * i + c] * k, 0), 1)));
        id.data[4 * i + 3] = 255;
      }
      ctx.putImageData(id, 0, 0);
    }
    drawDe() {
      const de = this.deMap(), vmax = this.vmax(de), ctx = this.off[2].getContext("2d");
      const id = ctx.createImageData(this.w, this.h), lut = this.d.lut;
      let sat = 0;
      for (let i = 0; i < de.map.length; i++) {
        const v = de.map[i];
        if (!Number.isFinite(v)) { id.data.set([0, 255, 255, 255], 4 * i); continue; }
        if (v > vmax) sat++;
        const t = this.scale === "log" ? (Math.log10(Math.min(Math.max(v, 0.01), 100)) + 2) / 4 : Math.min(v / vmax, 1);
        const c = lut[Math.round(255 * t)];
        id.data.set([c[0], c[1], c[2], 255], 4 * i);
      }
      ctx.putImageData(id, 0, 0);
      const frac = de.nFinite ? sat / de.nFinite : 0;
      this.root.dataset.saturated = frac;
      this.q(".vw-scale").textContent = (this.scale === "fixed" ? "ΔE00 fixed 0–" + this.d.fixed_max
        : this.scale === "scene" ? "ΔE00 0–" + fmt(vmax, 2) + " (this pair's p99)" : "ΔE00 log 0.01–100")
        + " · saturated " + (100 * frac).toFixed(1) + " %";
    }
    refresh() {
      this.drawImageData(this.a, this.off[0]); this.drawImageData(this.b, this.off[1]); this.drawDe();
      const names = this.d.names;
      this.q("select.vw-a").value = this.a; this.q("select.vw-b").value = this.b;
      this.q(".vw-showing").textContent = this.mode === "slider"
        ? (this.flipped ? names[this.b] + " | " + names[this.a] : names[this.a] + " | " + names[this.b])
        : "showing " + (this.flipped ? names[this.b] : names[this.a]);
      this.root.dataset.showing = this.flipped ? this.b : this.a;
      this.q(".vw-exposure").textContent = "exposure " + (this.exposure >= 0 ? "+" : "") + this.exposure.toFixed(1) + " EV";
      this.q("input.vw-split").hidden = this.mode !== "slider";
      this.paint();
    }
    fit() { this.s = Math.min(this.img.width / this.w, this.img.height / this.h); this.ox = (this.img.width - this.w * this.s) / 2; this.oy = (this.img.height - this.h * this.s) / 2; }
    paint() {
      const first = this.off[this.flipped ? 1 : 0], second = this.off[this.flipped ? 0 : 1];
      for (const [cv, src] of [[this.img, first], [this.dem, this.off[2]]]) {
        const ctx = cv.getContext("2d");
        ctx.imageSmoothingEnabled = false;            // nearest neighbour: pixels stay pixels
        ctx.fillStyle = "#777"; ctx.fillRect(0, 0, cv.width, cv.height);
        ctx.drawImage(src, this.ox, this.oy, this.w * this.s, this.h * this.s);
      }
      if (this.mode === "slider") {
        const ctx = this.img.getContext("2d"), sx = Math.round(this.split * this.w);
        ctx.drawImage(second, sx, 0, this.w - sx, this.h, this.ox + sx * this.s, this.oy, (this.w - sx) * this.s, this.h * this.s);
        ctx.fillStyle = "#fff"; ctx.fillRect(this.ox + sx * this.s - 1, this.oy, 2, this.h * this.s);
      }
      this.root.dataset.zoom = this.s;
    }
    pixelAt(ev) {
      const r = ev.target.getBoundingClientRect();
      const cx = (ev.clientX - r.left) * ev.target.width / r.width, cy = (ev.clientY - r.top) * ev.target.height / r.height;
      return [Math.floor((cx - this.ox) / this.s), Math.floor((cy - this.oy) / this.s), cx, cy];
    }
    readout(x, y) {
      const out = this.q(".vw-readout");
      if (x < 0 || y < 0 || x >= this.w || y >= this.h) { out.textContent = "move over the image for a readout"; return; }
      const i = y * this.w + x, names = this.d.names, lines = [`pixel (${x}, ${y})`];
      const rgbs = [this.a, this.b].map(k => Array.from(this.px[k].slice(3 * i, 3 * i + 3)));
      [this.a, this.b].forEach((k, j) => {
        const L = this.lab(k).slice(3 * i, 3 * i + 3);
        lines.push(`${names[k]}: linear RGB ${rgbs[j].map(v => fmt(v, 4)).join(" ")} · L*a*b* ${Array.from(L).map(v => fmt(v, 2)).join(" ")}`);
      });
      const de = this.deMap().map[i], nf = this.noise ? this.noise[i] : NaN;
      lines.push(`ΔE00 ${fmt(de, 3)}` + (this.noise ? ` · ${this.d.noise_label} ${fmt(nf, 3)}` : ""));
      out.textContent = lines.join("\n");
      Object.assign(out.dataset, { x, y, de, noise: nf, aRgb: rgbs[0].join(","), bRgb: rgbs[1].join(",") });
    }
    zoomAt(cx, cy, f) {
      const s = Math.min(Math.max(this.s * f, 0.25), 64);
      this.ox = cx - (cx - this.ox) * s / this.s; this.oy = cy - (cy - this.oy) * s / this.s; this.s = s; this.paint();
    }
    flip() { this.flipped = !this.flipped; this.refresh(); }
    pick(which, idx) {
      if (idx < 0 || idx >= this.d.names.length) return;
      this[which] = idx; this.refresh();
    }
    key(ev) {
      const k = ev.key, n = this.d.names.length, which = ev.shiftKey ? "b" : "a";
      const digit = /^Digit[1-9]$/.test(ev.code) ? +ev.code.slice(5) - 1 : -1;
      if (k === " ") this.flip();
      else if (digit >= 0) this.pick(which, digit);
      else if (k === "ArrowUp" || k === "w" || k === "W") this.pick(which, (this[which] + n - 1) % n);
      else if (k === "ArrowDown" || k === "s" || k === "S") this.pick(which, (this[which] + 1) % n);
      else if (k === "e") { this.exposure += 0.5; this.refresh(); }
      else if (k === "E") { this.exposure -= 0.5; this.refresh(); }
      else if (k === "r" || k === "R") { this.exposure = 0; this.fit(); this.refresh(); }
      else if (k === "f" || k === "F") { this.fit(); this.paint(); }
      else if (k === "+" || k === "=") this.zoomAt(this.img.width / 2, this.img.height / 2, 2);
      else if (k === "-" || k === "_") this.zoomAt(this.img.width / 2, this.img.height / 2, 0.5);
      else if (k === "m" || k === "M") { this.mode = this.mode === "flip" ? "slider" : "flip"; this.refresh(); }
      else if (k === "l" || k === "L") { this.scale = SCALES[(SCALES.indexOf(this.scale) + 1) % 3]; this.q("select.vw-scalesel").value = this.scale; this.drawDe(); this.paint(); }
      else if (k === "h" || k === "H" || k === "?") { const h = this.q(".vw-help"); h.hidden = !h.hidden; }
      else return;
      ev.preventDefault();
    }
    bind() {
      let drag = null;
      for (const cv of [this.img, this.dem]) {
        cv.addEventListener("mousedown", ev => { const p = this.pixelAt(ev); drag = { x: p[2], y: p[3], ox: this.ox, oy: this.oy, moved: false }; });
        cv.addEventListener("mousemove", ev => {
          const p = this.pixelAt(ev);
          if (drag && ev.buttons & 1) {
            if (Math.abs(p[2] - drag.x) + Math.abs(p[3] - drag.y) > 3) drag.moved = true;
            if (drag.moved) { this.ox = drag.ox + p[2] - drag.x; this.oy = drag.oy + p[3] - drag.y; this.paint(); }
          }
          this.readout(p[0], p[1]);
        });
        cv.addEventListener("mouseup", () => { if (drag && !drag.moved && cv === this.img) this.flip(); drag = null; });
        cv.addEventListener("wheel", ev => { ev.preventDefault(); const p = this.pixelAt(ev); this.zoomAt(p[2], p[3], ev.deltaY < 0 ? 1.25 : 0.8); }, { passive: false });
      }
      this.root.addEventListener("keydown", ev => this.key(ev));
      this.q("select.vw-a").addEventListener("change", ev => this.pick("a", +ev.target.value));
      this.q("select.vw-b").addEventListener("change", ev => this.pick("b", +ev.target.value));
      this.q("select.vw-scalesel").addEventListener("change", ev => { this.scale = ev.target.value; this.drawDe(); this.paint(); });
      this.q("input.vw-split").addEventListener("input", ev => { this.split = +ev.target.value; this.paint(); });
      this.q("button.vw-mode").addEventListener("click", () => { this.mode = this.mode === "flip" ? "slider" : "flip"; this.refresh(); });
      this.q("button.vw-flip").addEventListener("click", () => this.flip());
    }
  }

  function dataOf(root) {
    const inline = document.getElementById(root.id + "-data");
    if (inline) return Promise.resolve(JSON.parse(inline.textContent));
    return new Promise((resolve, reject) => {
      const s = document.createElement("script");
      s.src = root.dataset.src;
      s.onload = () => resolve(window.compareViewerData[root.id]);
      s.onerror = () => reject(new Error("viewer data not found: " + root.dataset.src));
      document.head.appendChild(s);
    });
  }

  function start(root) {
    if (root.dataset.started) return;
    root.dataset.started = "1";
    dataOf(root).then(d => new Viewer(root, d).load()).catch(err => {
      root.querySelector(".vw-readout").textContent = String(err.message || err);
      root.dataset.error = String(err.message || err);
    });
  }

  function init() {
    for (const root of document.querySelectorAll(".viewer")) {
      const det = root.closest("details");
      if (!det || det.open) start(root);
      else det.addEventListener("toggle", () => { if (det.open) start(root); });
    }
  }
  // a link to a collapsed section (the table of contents) opens it
  function openTarget() {
    const t = location.hash && document.getElementById(decodeURIComponent(location.hash.slice(1)));
    const det = t && t.closest("details");
    if (det) det.open = true;
  }
  window.addEventListener("hashchange", openTarget);
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", () => { init(); openTarget(); });
  else { init(); openTarget(); }
})();
