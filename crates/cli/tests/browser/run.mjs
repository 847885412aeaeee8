// Drives headless Chromium (software WebGL) for crates/cli/tests/browser_view.rs.
//   node run.mjs still DIR QUERY SIZE OUT.png      serve DIR, open index.html?QUERY, screenshot
//   node run.mjs gltf DIR FILE.glb                 serve DIR, load FILE.glb with three's GLTFLoader
//   node run.mjs validate FILE.glb                 the Khronos glTF-Validator's report
//   node run.mjs session URL OUTDIR                the live page's controls against `forwardrobe view`
// Each prints one JSON line on stdout; screenshots go where the arguments say.
import http from "node:http";
import fs from "node:fs";
import path from "node:path";
import puppeteer from "puppeteer-core";

const chromium = process.env.FORWARDROBE_CHROMIUM || "/usr/bin/chromium";
const args = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"];
const types = { ".html": "text/html", ".js": "text/javascript", ".mjs": "text/javascript", ".json": "application/json" };

function serve(dir) {
  const server = http.createServer((req, res) => {
    const rel = decodeURIComponent(new URL(req.url, "http://x").pathname).replace(/^\/+/, "") || "index.html";
    const file = path.join(dir, rel);
    if (!file.startsWith(path.resolve(dir)) || !fs.existsSync(file) || !fs.statSync(file).isFile()) {
      res.writeHead(404);
      res.end();
      return;
    }
    res.writeHead(200, { "content-type": types[path.extname(file)] || "application/octet-stream" });
    fs.createReadStream(file).pipe(res);
  });
  return new Promise((resolve) => server.listen(0, "127.0.0.1", () => resolve(server)));
}

async function open(url, width, height) {
  const browser = await puppeteer.launch({ executablePath: chromium, headless: true, args });
  const page = await browser.newPage();
  const log = [];
  page.on("console", (m) => log.push(m.text()));
  page.on("pageerror", (e) => log.push("pageerror: " + e.message));
  await page.setViewport({ width, height });
  const t0 = Date.now();
  await page.goto(url);
  await page.waitForFunction(() => document.title.length > 0, { timeout: 180000 });
  const title = await page.title();
  return { browser, page, log, title, openMs: Date.now() - t0 };
}

async function still(dir, query, size, out) {
  const server = await serve(path.resolve(dir));
  const url = `http://127.0.0.1:${server.address().port}/index.html?${query}`;
  const { browser, page, log, title, openMs } = await open(url, size, size);
  if (title === "ready") await (await page.$("canvas")).screenshot({ path: out });
  const loadMs = await page.evaluate(() => (window.forwardrobe ? window.forwardrobe.loadMs : null));
  await browser.close();
  server.close();
  return { title, openMs, loadMs, log: log.slice(-5) };
}

async function gltf(dir, file) {
  const page = `<!doctype html><html><head><title></title>
<script type="importmap">{ "imports": { "three": "./vendor/three.module.min.js", "three/addons/": "./vendor/addons/" } }</script>
</head><body><script type="module">
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
new GLTFLoader().load("${file}", (g) => {
  let points = 0, skinned = 0, meshes = 0;
  g.scene.traverse((o) => { if (o.isPoints) { points += o.geometry.attributes.position.count; meshes++; } if (o.isSkinnedMesh || (o.skeleton)) skinned++; });
  const bones = []; g.scene.traverse((o) => { if (o.isBone) bones.push(o.name); });
  window.result = { points, meshes, skinned, bones: bones.length, animations: g.animations.length,
    tracks: g.animations.length ? g.animations[0].tracks.length : 0, duration: g.animations.length ? g.animations[0].duration : 0 };
  document.title = "ready";
}, undefined, (e) => { document.title = "error: " + e.message; });
</script></body></html>`;
  fs.writeFileSync(path.join(dir, "gltf.html"), page);
  const server = await serve(path.resolve(dir));
  const { browser, page: p, log, title } = await open(`http://127.0.0.1:${server.address().port}/gltf.html`, 64, 64);
  const result = await p.evaluate(() => window.result || null);
  await browser.close();
  server.close();
  return { title, result, log: log.slice(-5) };
}

// One splat file (PLY or SPZ) in a plain Spark mesh, seen from the bundle's front camera.
async function splat(dir, file, size, out) {
  const page = `<!doctype html><html><head><title></title>
<script type="importmap">{ "imports": { "three": "./vendor/three.module.min.js", "three/addons/": "./vendor/addons/", "@sparkjsdev/spark": "./vendor/spark.module.min.js" } }</script>
</head><body style="margin:0"><canvas id="c"></canvas><script type="module">
import * as THREE from "three";
import { SparkRenderer, SplatMesh } from "@sparkjsdev/spark";
try {
  const m = await (await fetch("manifest.json")).json();
  const S = ${size}, c = m.cameras.front, k = S / c.width;
  const renderer = new THREE.WebGLRenderer({ canvas: document.getElementById("c"), antialias: false, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1); renderer.setSize(S, S, false); renderer.setClearColor(0xffffff, 1);
  const scene = new THREE.Scene();
  scene.add(new SparkRenderer({ renderer, ...m.spark }));
  const cam = new THREE.PerspectiveCamera();
  const fx = c.fx * k, fy = c.fy * k, cx = c.cx * k, cy = c.cy * k, n = 0.01, f = 100;
  cam.projectionMatrix.set(2*fx/S, 0, 1-2*cx/S, 0, 0, 2*fy/S, 2*cy/S-1, 0, 0, 0, -(f+n)/(f-n), -2*f*n/(f-n), 0, 0, -1, 0);
  cam.projectionMatrixInverse.copy(cam.projectionMatrix).invert();
  const v = c.viewmat, V = new THREE.Matrix4().set(...v[0], ...v[1], ...v[2], ...v[3]);
  new THREE.Matrix4().multiplyMatrices(new THREE.Matrix4().makeScale(1, -1, -1), V).invert().decompose(cam.position, cam.quaternion, cam.scale);
  cam.updateMatrixWorld(true);
  const mesh = new SplatMesh({ url: "${file}" });
  await mesh.initialized;
  scene.add(mesh);
  const gl = renderer.getContext(), px = new Uint8Array(S * S * 4), start = performance.now();
  let last = -1, same = 0;
  for (let i = 0; ; i++) {
    renderer.render(scene, cam);
    gl.readPixels(0, 0, S, S, gl.RGBA, gl.UNSIGNED_BYTE, px);
    let sum = 0;
    for (let j = 0; j < px.length; j += 7) sum = (sum * 31 + px[j]) >>> 0;
    same = sum === last ? same + 1 : 0;
    last = sum;
    if ((i >= 6 && same >= 3) || performance.now() - start > 60000) break;
    await new Promise((r) => setTimeout(r, 50));
  }
  renderer.render(scene, cam);
  document.title = "ready";
} catch (e) { document.title = "error: " + e.message; }
</script></body></html>`;
  fs.writeFileSync(path.join(dir, "splat.html"), page);
  const server = await serve(path.resolve(dir));
  const { browser, page: p, log, title } = await open(`http://127.0.0.1:${server.address().port}/splat.html`, size, size);
  if (title === "ready") await (await p.$("canvas")).screenshot({ path: out });
  await browser.close();
  server.close();
  return { title, log: log.slice(-5) };
}

async function validate(file) {
  const validator = await import("gltf-validator");
  const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), { maxIssues: 100 });
  return {
    errors: report.issues.numErrors,
    warnings: report.issues.numWarnings,
    messages: report.issues.messages.map((m) => `${m.severity} ${m.code} ${m.pointer || ""} ${m.message}`),
  };
}

async function session(url, out) {
  const size = 320;
  const { browser, page, log, title, openMs } = await open(url, size, size);
  const result = { title, openMs, steps: {} };
  if (title !== "ready") {
    await browser.close();
    return { ...result, log };
  }
  // Software WebGL draws a 40K avatar at a few frames a second, and a change shows after the
  // sort worker's next pass: give it several frames.
  // Spark shows a change after its next sort pass, and software WebGL draws a few frames a
  // second: give each change 4 s. (Waiting for the picture to hold still does not work while
  // the page's render loop runs: its checksum keeps moving.)
  const settle = () => new Promise((r) => setTimeout(r, 4000));
  const shot = (name) => page.screenshot({ path: path.join(out, name + ".png") });
  const edits = () => page.evaluate(() => window.forwardrobe.edits());
  const waitEdit = async (before) => page.waitForFunction((b) => window.forwardrobe.edits() > b, { timeout: 180000 }, before);
  // Playback: the frame advances while playing.
  const f0 = await page.evaluate(() => window.forwardrobe.frame());
  await new Promise((r) => setTimeout(r, 2500));
  const f1 = await page.evaluate(() => window.forwardrobe.frame());
  result.steps.play = { before: f0, after: f1, fps: await page.evaluate(() => window.forwardrobe.fps()) };
  // Pause and scrub to frame 0 so the pictures below compare like with like.
  await page.click("#play");
  await page.evaluate(() => { const s = document.getElementById("scrub"); s.value = "0"; s.dispatchEvent(new Event("input")); });
  await page.evaluate(() => document.getElementById("panel").style.display = "none");
  await settle();
  await shot("base");
  // Hide the first garment layer, then show it again.
  const garment = await page.evaluate(() => window.forwardrobe.garments()[0]);
  await page.evaluate((g) => document.getElementById("layer-" + g).click(), garment);
  await settle();
  await shot("hidden");
  await page.evaluate((g) => document.getElementById("layer-" + g).click(), garment);
  await settle();
  // Recolour the garment.
  let e = await edits();
  await page.evaluate(() => { const c = document.getElementById("colour"); c.value = "#1f4fd0"; });
  await page.evaluate(() => document.getElementById("recolor").click());
  await waitEdit(e);
  await settle();
  await shot("recolored");
  result.steps.recolor = { error: await page.evaluate(() => document.getElementById("error").textContent) };
  // Try on the wardrobe's first garment.
  e = await edits();
  await page.evaluate(() => document.getElementById("tryon").click());
  await waitEdit(e);
  await settle();
  await shot("tryon");
  result.steps.tryon = { error: await page.evaluate(() => document.getElementById("error").textContent) };
  // A bad upload: the page shows the server's error and keeps working.
  e = await edits();
  const bad = await page.evaluate(async () => {
    const r = await fetch("api/upload?name=bad.npz", { method: "POST", body: new Uint8Array([1, 2, 3, 4]) });
    return { status: r.status, body: await r.json() };
  });
  result.steps.badUpload = bad;
  result.steps.alive = await page.evaluate(async () => (await fetch("manifest.json")).status);
  result.log = log.slice(-8);
  await browser.close();
  return result;
}

const [cmd, ...rest] = process.argv.slice(2);
let out;
try {
  if (cmd === "still") out = await still(rest[0], rest[1], Number(rest[2]), rest[3]);
  else if (cmd === "gltf") out = await gltf(rest[0], rest[1]);
  else if (cmd === "splat") out = await splat(rest[0], rest[1], Number(rest[2]), rest[3]);
  else if (cmd === "validate") out = await validate(rest[0]);
  else if (cmd === "session") out = await session(rest[0], rest[1]);
  else throw new Error("unknown command " + cmd);
} catch (e) {
  out = { failure: String(e && e.stack ? e.stack : e) };
}
console.log(JSON.stringify(out));
