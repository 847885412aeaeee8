// Forwardrobe's browser viewer: the avatar's layers as Spark splat meshes, skinned on the GPU by
// Spark's linear-blend SplatSkinning with the project's per-frame joint matrices, and the
// Gaussians the garment module moves updated from the motion file each frame. The bundle layout
// (manifest.json, layerN.ply, layerN.skin, motion-*.bin) is written by `forwardrobe view` and
// `forwardrobe export-web` (crates/pipeline/src/web.rs states the byte layouts).
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { SparkRenderer, SplatMesh, SplatSkinning } from "@sparkjsdev/spark";

const query = new URLSearchParams(location.search);
const still = query.get("still") === "1";
const canvas = document.getElementById("view");
const ui = (id) => document.getElementById(id);

let manifest = null;
let motion = null;
let layers = [];
let frame = 0;
let playing = !still;
let speed = 1;
let clockStart = performance.now();
let clockFrame = 0;
let renderer, scene, camera, controls, spark;
const frameTimes = [];
let editCount = 0;
// For tests and scripts: the frame shown, the measured frame rate, the layers, finished edits.
window.forwardrobe = {
  frame: () => frame,
  fps: () => measuredFps(),
  layers: () => layers.filter((l) => l).map((l) => l.info.name),
  garments: () => layers.filter((l) => l && l.info.kind === "garment").map((l) => l.info.name),
  edits: () => editCount,
  settle: (before, quiet) => settle(before, quiet),
  sum: () => pictureSum(),
};

// A checksum of the drawn picture (the canvas keeps its drawing buffer).
function pictureSum() {
  const gl = renderer.getContext();
  const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
  const px = new Uint8Array(w * h * 4);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
  let sum = 0;
  for (let j = 0; j < px.length; j += 7) sum = (sum * 31 + px[j]) >>> 0;
  return sum;
}

// Resolves once the picture has stopped changing (`quiet` equal checks 100 ms apart, 3 unless
// given; at most 60 s):
// Spark's sort worker and texture uploads have caught up with the last change. With `before`
// (a `pictureSum` taken before a change was asked for), it first waits for the picture to
// differ from it, since Spark shows a change only after its next sort pass.
async function settle(before, quiet = 3) {
  const start = performance.now();
  if (before !== undefined) {
    while (pictureSum() === before && performance.now() - start < 60000) {
      await new Promise((r) => setTimeout(r, 100));
    }
  }
  let last = -1, same = 0;
  while (same < quiet && performance.now() - start < 60000) {
    await new Promise((r) => setTimeout(r, 100));
    const sum = pictureSum();
    same = sum === last ? same + 1 : 0;
    last = sum;
  }
}

function fail(e) {
  console.error(e);
  ui("error").textContent = String(e && e.message ? e.message : e);
  document.title = "error: " + (e && e.message ? e.message : e);
}

// A slow operation shows the busy indicator after half a second.
async function busy(what, job) {
  const timer = setTimeout(() => { ui("busy").textContent = what + "..."; ui("busy").style.display = "block"; }, 500);
  try {
    return await job();
  } finally {
    clearTimeout(timer);
    ui("busy").style.display = "none";
  }
}

async function fetchOk(url, init) {
  const r = await fetch(url, init);
  if (!r.ok) {
    let msg = r.status + " " + r.statusText;
    try { const j = await r.json(); if (j.error) msg = j.error; } catch (_) { /* not JSON */ }
    throw new Error(url + ": " + msg);
  }
  return r;
}

const bust = () => "?v=" + (manifest ? manifest.version_tag || 0 : 0);

function parseMotion(buf) {
  const dv = new DataView(buf);
  const magic = String.fromCharCode(dv.getUint8(0), dv.getUint8(1), dv.getUint8(2), dv.getUint8(3));
  if (magic !== "FWM1") throw new Error("motion file: not a Forwardrobe motion (magic " + magic + ")");
  const frames = dv.getUint32(4, true), joints = dv.getUint32(8, true), nl = dv.getUint32(12, true);
  const fps = dv.getFloat32(16, true);
  let off = 20;
  const moved = [];
  for (let l = 0; l < nl; l++) {
    const c = dv.getUint32(off, true);
    off += 4;
    moved.push(new Uint32Array(buf, off, c));
    off += 4 * c;
  }
  // Per frame: joints x 12 f32 bone rows, then the moved Gaussians' 14 states each as f16.
  const states = moved.reduce((a, m) => a + m.length, 0) * 14;
  const frameBytes = joints * 48 + states * 2 + (states % 2) * 2;
  if (buf.byteLength !== off + frames * frameBytes) throw new Error("motion file: " + buf.byteLength + " bytes, the header says " + (off + frames * frameBytes));
  return { frames, joints, fps, moved, states, frameBytes, buf, base: off, frame: new Float32Array(joints * 12 + states) };
}

async function loadLayer(info) {
  const [ply, skin] = await Promise.all([
    fetchOk(info.ply + bust()).then((r) => r.arrayBuffer()),
    fetchOk(info.skin + bust()).then((r) => r.arrayBuffer()),
  ]);
  // Linear-blend skinning needs covariance splats (Spark's dual-quaternion mode measured
  // 27.9 dB against the CPU frame where linear blend gives 29.2 dB; BENCHMARKS).
  const mesh = new SplatMesh({ fileBytes: new Uint8Array(ply), fileName: info.ply, covSplats: true, extSplats: true });
  await mesh.initialized;
  const sk = new SplatSkinning({ mesh, numSplats: info.count, numBones: manifest.joints, mode: "linear_blend" });
  const packed = new Uint16Array(skin);
  if (packed.length !== info.count * 4) throw new Error(info.skin + ": " + packed.length / 4 + " rows for " + info.count + " Gaussians");
  sk.skinData.set(packed);
  sk.skinTexture.needsUpdate = true;
  mesh.skinning = sk;
  return { info, mesh, sk };
}

const boneMatrix = new THREE.Matrix4();
const centre = new THREE.Vector3(), scales = new THREE.Vector3();
const rotation = new THREE.Quaternion();
const colour = new THREE.Color();

// Poses every layer at frame k: the joint matrices into each skinning, then the canonical
// state of every Gaussian the module or the composition moves.
// IEEE half to float, by table.
const HALF = (() => {
  const t = new Float32Array(65536);
  for (let h = 0; h < 65536; h++) {
    const s = h & 0x8000 ? -1 : 1, e = (h >> 10) & 0x1f, f = h & 0x3ff;
    t[h] = e === 0 ? s * f * 2 ** -24 : e === 31 ? (f ? NaN : s * Infinity) : s * (1 + f / 1024) * 2 ** (e - 15);
  }
  return t;
})();

// Frame k's bones and states as floats.
function decodeFrame(m, k) {
  const start = m.base + k * m.frameBytes;
  const bones = m.joints * 12;
  m.frame.set(new Float32Array(m.buf, start, bones));
  const halfs = new Uint16Array(m.buf, start + bones * 4, m.states);
  for (let i = 0; i < halfs.length; i++) m.frame[bones + i] = HALF[halfs[i]];
  return m.frame;
}

function applyFrame(k) {
  const m = motion, d = decodeFrame(motion, k);
  for (const L of layers) {
    if (!L) continue;
    for (let j = 0; j < m.joints; j++) {
      const b = j * 12;
      boneMatrix.set(d[b], d[b + 1], d[b + 2], d[b + 3], d[b + 4], d[b + 5], d[b + 6], d[b + 7],
        d[b + 8], d[b + 9], d[b + 10], d[b + 11], 0, 0, 0, 1);
      L.sk.setBoneMatrix(j, boneMatrix);
    }
    L.sk.updateBones();
  }
  let s = m.joints * 12;
  m.moved.forEach((idx, li) => {
    const L = layers[li];
    if (!idx.length) return;
    if (!L) { s += idx.length * 14; return; }
    const ext = L.mesh.extSplats;
    for (let n = 0; n < idx.length; n++, s += 14) {
      centre.set(d[s], d[s + 1], d[s + 2]);
      rotation.set(d[s + 4], d[s + 5], d[s + 6], d[s + 3]);
      scales.set(d[s + 7], d[s + 8], d[s + 9]);
      colour.r = d[s + 11]; colour.g = d[s + 12]; colour.b = d[s + 13];
      ext.setSplat(idx[n], centre, scales, rotation, d[s + 10], colour);
    }
    ext.textures[0].needsUpdate = true;
    ext.textures[1].needsUpdate = true;
    L.mesh.needsUpdate = true;
  });
  frame = k;
  ui("scrub").value = String(k);
  ui("frameno").textContent = String(k);
}

// The project's OpenCV camera (row-major world-to-camera, pixel intrinsics) on a three.js camera.
function setCvCamera(cam, c, w, h) {
  const n = 0.01, f = 100;
  cam.projectionMatrix.set(2 * c.fx / w, 0, 1 - 2 * c.cx / w, 0, 0, 2 * c.fy / h, 2 * c.cy / h - 1, 0,
    0, 0, -(f + n) / (f - n), -2 * f * n / (f - n), 0, 0, -1, 0);
  cam.projectionMatrixInverse.copy(cam.projectionMatrix).invert();
  const v = c.viewmat;
  const view = new THREE.Matrix4().set(...v[0], ...v[1], ...v[2], ...v[3]);
  const world = new THREE.Matrix4().multiplyMatrices(new THREE.Matrix4().makeScale(1, -1, -1), view).invert();
  world.decompose(cam.position, cam.quaternion, cam.scale);
  cam.updateMatrixWorld(true);
}

// A camera of the manifest scaled to `size` pixels wide (the front camera is square; the
// photo's keeps its aspect).
function scaledCamera(name, size) {
  const c = manifest.cameras[name];
  if (!c) throw new Error("camera " + name + ": the avatar has none (have: front" + (manifest.cameras.input ? ", input" : "") + ")");
  const k = size / c.width;
  return { fx: c.fx * k, fy: c.fy * k, cx: c.cx * k, cy: c.cy * k, viewmat: c.viewmat, w: size, h: Math.round(c.height * k) };
}

function measuredFps() {
  if (frameTimes.length < 2) return 0;
  return (frameTimes.length - 1) / ((frameTimes[frameTimes.length - 1] - frameTimes[0]) / 1000);
}

async function loadMotion() {
  const buf = await fetchOk(manifest.motion.file + bust()).then((r) => r.arrayBuffer());
  motion = parseMotion(buf);
  if (motion.moved.length !== manifest.layers.length) throw new Error("motion file: " + motion.moved.length + " layers, the manifest has " + manifest.layers.length);
  ui("scrub").max = String(motion.frames - 1);
  clockStart = performance.now();
  clockFrame = 0;
}

async function loadLayers() {
  for (const L of layers) if (L) { scene.remove(L.mesh); L.mesh.dispose(); }
  layers = await Promise.all(manifest.layers.map((info) => (info.count > 0 ? loadLayer(info) : null)));
  for (const L of layers) if (L) scene.add(L.mesh);
  const box = ui("layers");
  box.replaceChildren();
  const pick = ui("recolor-layer");
  pick.replaceChildren();
  layers.forEach((L, i) => {
    const info = manifest.layers[i];
    const label = document.createElement("label");
    const cb = document.createElement("input");
    cb.type = "checkbox";
    cb.checked = true;
    cb.id = "layer-" + info.name;
    cb.disabled = !L;
    cb.onchange = () => { if (L) L.mesh.visible = cb.checked; };
    label.append(cb, " " + info.name + (info.category ? " (" + info.category + ")" : "") + ", " + info.count);
    box.append(label);
    if (info.kind === "garment") {
      const o = document.createElement("option");
      o.value = info.name; o.textContent = info.name;
      pick.append(o);
    }
  });
  ui("stats").textContent = manifest.gaussians + " Gaussians, " + manifest.layers.length + " layers";
  ui("heading").textContent = manifest.title;
}

async function refresh(newManifest, what) {
  const layersChanged = !manifest || newManifest.layers_tag !== manifest.layers_tag;
  manifest = newManifest;
  if (layersChanged) await loadLayers();
  await loadMotion();
  applyFrame(Math.min(frame, motion.frames - 1));
  if (what) console.log(what + " done");
}

async function post(url, body, what) {
  ui("error").textContent = "";
  try {
    const m = await busy(what, async () => (await fetchOk(url, { method: "POST", body })).json());
    await busy(what, () => refresh(m, what));
    editCount++;
  } catch (e) {
    ui("error").textContent = String(e.message || e);
  }
}

function download(url) {
  const a = document.createElement("a");
  a.href = url;
  a.download = "";
  document.body.append(a);
  a.click();
  a.remove();
}

function wireControls() {
  ui("play").onclick = () => {
    playing = !playing;
    ui("play").textContent = playing ? "Pause" : "Play";
    clockStart = performance.now();
    clockFrame = frame;
  };
  ui("scrub").oninput = () => { playing = false; ui("play").textContent = "Play"; applyFrame(Number(ui("scrub").value)); };
  ui("speed").onchange = () => { speed = Number(ui("speed").value); clockStart = performance.now(); clockFrame = frame; };
  if (!manifest.server) return;
  document.body.classList.add("server");
  const sel = ui("motion");
  for (const name of manifest.motions || []) {
    const o = document.createElement("option");
    o.value = name; o.textContent = name; o.selected = name === manifest.motion.name;
    sel.append(o);
  }
  sel.onchange = () => post("api/motion", JSON.stringify({ name: sel.value }), "motion " + sel.value);
  ui("upload").onchange = async () => {
    const f = ui("upload").files[0];
    if (!f) return;
    post("api/upload?name=" + encodeURIComponent(f.name), await f.arrayBuffer(), "motion " + f.name);
  };
  const wardrobe = ui("wardrobe");
  for (const g of manifest.wardrobe || []) {
    const o = document.createElement("option");
    o.value = g; o.textContent = g;
    wardrobe.append(o);
  }
  ui("recolor").onclick = () => post("api/recolor", JSON.stringify({ layer: ui("recolor-layer").value, colour: ui("colour").value }), "recolour");
  ui("tryon").onclick = () => post("api/tryon", JSON.stringify({ garment: wardrobe.value }), "try-on");
  ui("dl-fwr").onclick = () => download("api/download/avatar.fwr");
  ui("dl-ply").onclick = () => download("api/download/frame.ply?frame=" + frame);
  ui("dl-gif").onclick = () => download("api/download/animation.gif");
}

async function main() {
  const t0 = performance.now();
  const first = await fetchOk("manifest.json?t=" + Date.now()).then((r) => r.json());
  manifest = first;
  const size = still ? Number(query.get("size") || manifest.cameras.base_size) : 0;
  if (still) {
    document.body.classList.add("still");
    if (!(size >= 1 && size <= 4096)) throw new Error("size=" + query.get("size") + " is out of range 1..=4096");
  }
  renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  const bg = manifest.background;
  renderer.setClearColor(new THREE.Color(bg[0], bg[1], bg[2]), 1);
  scene = new THREE.Scene();
  spark = new SparkRenderer({
    renderer, ...manifest.spark, covSplats: true, accumExtSplats: true,
  });
  scene.add(spark);
  camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
  manifest = null;
  await busy("loading " + first.gaussians + " Gaussians", () => refresh(first));
  if (still) {
    const cam = scaledCamera(query.get("camera") || "front", size);
    renderer.setSize(cam.w, cam.h, false);
    setCvCamera(camera, cam, cam.w, cam.h);
    const k = Number(query.get("frame") || 0);
    if (!(Number.isInteger(k) && k >= 0 && k < motion.frames)) throw new Error("frame=" + query.get("frame") + ": the motion has " + motion.frames + " frames");
    applyFrame(k);
    // Render until the picture stops changing (Spark's sort worker has caught up with this
    // frame): at least 6 renders, then 3 identical pictures in a row; at most 60 s.
    const start = performance.now();
    let last = -1, same = 0;
    for (let i = 0; ; i++) {
      renderer.render(scene, camera);
      const sum = pictureSum();
      same = sum === last ? same + 1 : 0;
      last = sum;
      if ((i >= 6 && same >= 3) || performance.now() - start > 60000) break;
      await new Promise((r) => setTimeout(r, 50));
    }
    renderer.render(scene, camera);
    window.forwardrobe.loadMs = performance.now() - t0;
    document.title = "ready";
    return;
  }
  const resize = () => {
    renderer.setSize(window.innerWidth, window.innerHeight, false);
    camera.aspect = window.innerWidth / Math.max(1, window.innerHeight);
    camera.updateProjectionMatrix();
  };
  const front = scaledCamera("front", manifest.cameras.base_size);
  camera.fov = (2 * Math.atan(manifest.cameras.base_size / 2 / front.fy) * 180) / Math.PI;
  setCvCamera(camera, front, manifest.cameras.base_size, manifest.cameras.base_size);
  resize();
  window.addEventListener("resize", resize);
  controls = new OrbitControls(camera, canvas);
  controls.target.set(...manifest.cameras.target);
  controls.update();
  wireControls();
  renderer.setAnimationLoop(() => {
    const now = performance.now();
    if (playing && motion) {
      const k = (clockFrame + Math.floor(((now - clockStart) / 1000) * motion.fps * speed)) % motion.frames;
      if (k !== frame) applyFrame(k);
    }
    controls.update();
    renderer.render(scene, camera);
    frameTimes.push(now);
    if (frameTimes.length > 60) frameTimes.shift();
  });
  window.forwardrobe.loadMs = performance.now() - t0;
  document.title = "ready";
}

main().catch(fail);
