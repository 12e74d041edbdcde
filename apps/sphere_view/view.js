// The page of sphere_view: the scene from /scene.json, the rows from /rows (polled while the run
// is still written). Each sphere is drawn as the last row at or before the time shown says
// (sample and hold: what is drawn is exactly what the telemetry holds). Quaternions are scalar
// last, [q1 q2 q3 q4] with Θ(q) global → body (docs/DESIGN.md §1); the body-to-global rotation
// that three.js applies is the same four numbers as (x, y, z, w).
import * as THREE from "three";
import { OrbitControls } from "/three/examples/jsm/controls/OrbitControls.js";

const el = (id) => document.getElementById(id);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x111111);
const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 100);
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
el("view").appendChild(renderer.domElement);
const controls = new OrbitControls(camera, renderer.domElement);
scene.add(new THREE.AmbientLight(0xffffff, 0.6));
const sun = new THREE.DirectionalLight(0xffffff, 0.8);
sun.position.set(3, 5, 4);
scene.add(sun);
camera.up.set(0, 0, 1);

const colors = [0x4fc3f7, 0xef5350, 0x9ccc65];
const spheres = new Map();  // id -> drawn objects and rows
let rows = [], total = 0, dropped = 0, done = false, t = 0, t0 = 0, t1 = 0, playing = true, lastFrame = performance.now();

function resize() {
  const w = el("view").clientWidth, h = el("view").clientHeight;
  renderer.setSize(w, h);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
}
window.addEventListener("resize", resize);

function body(color, radius, wire) {
  const g = new THREE.Group();
  const m = new THREE.Mesh(new THREE.SphereGeometry(radius, 24, 16),
    new THREE.MeshStandardMaterial({ color, wireframe: wire, transparent: !wire, opacity: wire ? 1 : 0.55 }));
  g.add(m);
  g.add(new THREE.AxesHelper(radius * 1.8));
  return g;
}

function build(s) {
  const v = s.volume, size = v.max.map((x, i) => x - v.min[i]);
  const box = new THREE.LineSegments(new THREE.EdgesGeometry(new THREE.BoxGeometry(...size)),
    new THREE.LineBasicMaterial({ color: 0x888888 }));
  box.position.set(...v.min.map((x, i) => x + size[i] / 2));
  scene.add(box);
  for (const b of s.beacons) {
    const m = new THREE.Mesh(new THREE.OctahedronGeometry(0.04), new THREE.MeshStandardMaterial({ color: 0xffee58 }));
    m.position.set(...b.position);
    scene.add(m);
  }
  const center = new THREE.Vector3(...v.min.map((x, i) => x + size[i] / 2));
  camera.position.set(center.x + 1.9, center.y - 2.4, center.z + 1.5);
  controls.target.copy(center);
  controls.update();
  s.spheres.forEach((sp, k) => {
    const c = colors[k % colors.length], r = sp.shell_diameter / 2;
    const truth = body(c, r, false), est = body(c, r, true);
    const target = new THREE.Mesh(new THREE.TorusGeometry(r * 0.6, 0.006, 8, 32), new THREE.MeshBasicMaterial({ color: c }));
    const plumes = sp.thrusters.map((th) => {
      // The plume leaves the thruster against the force it gives the sphere.
      const cone = new THREE.Mesh(new THREE.ConeGeometry(0.02, 0.12, 12), new THREE.MeshBasicMaterial({ color: 0xff9800 }));
      const away = new THREE.Vector3(...th.direction).normalize().negate();
      cone.quaternion.setFromUnitVectors(new THREE.Vector3(0, -1, 0), away);  // the cone's tip points +y
      cone.position.set(...th.position).addScaledVector(away, 0.06);
      cone.visible = false;
      truth.add(cone);
      return cone;
    });
    // The PADS master's IR flash (3.2.2): a glow around the sphere and a ray to each beacon.
    const flash = new THREE.Group();
    flash.add(new THREE.Mesh(new THREE.SphereGeometry(r * 1.9, 24, 16),
      new THREE.MeshBasicMaterial({ color: 0xff4081, transparent: true, opacity: 0.35, depthWrite: false })));
    const rays = new THREE.BufferGeometry();
    rays.setAttribute("position", new THREE.Float32BufferAttribute(new Array(6 * s.beacons.length).fill(0), 3));
    const rayLines = new THREE.LineSegments(rays, new THREE.LineBasicMaterial({ color: 0xff4081 }));
    rayLines.frustumCulled = false;
    [truth, est, target, flash, rayLines].forEach((o) => { o.visible = false; scene.add(o); });
    spheres.set(sp.id, { truth, est, target, plumes, flash, rayLines, rows: [] });
  });
}

// The index of the last row at or before time x (rows in time order), -1 before the first.
function at(list, x) {
  let lo = 0, hi = list.length - 1, best = -1;
  while (lo <= hi) {
    const mid = (lo + hi) >> 1;
    if (list[mid].t <= x + 1e-9) { best = mid; lo = mid + 1; } else hi = mid - 1;
  }
  return best;
}

function place(o, pose) {
  if (!pose) { o.visible = false; return; }
  o.visible = true;
  o.position.set(pose[0], pose[1], pose[2]);
  o.quaternion.set(pose[3], pose[4], pose[5], pose[6]);
}

// The thrusters (1..12) open at test-bed time x by the row's on-times: a control job's on-times
// start counting at the next millisecond (command_ms, propulsion.hpp), so thruster j is open for
// on_j ms from the row's time + 1 ms.
function firing(r, x) {
  const elapsed = Math.round((x - r.t) * 1000) - 1;
  const out = [];
  r.on.forEach((on, j) => { if (on > 0 && elapsed >= 0 && elapsed < on) out.push(j + 1); });
  return out;
}

// A row's flash flag says the master flashed since its previous row: the flash is drawn over the
// interval before the flagged row (for at most kFlashS of it), so at time x it shows when the
// next row is flagged.
const kFlashS = 0.2;
function flashing(list, i, x) {
  const next = list[i + 1];
  return !!(next && next.flash && x >= next.t - kFlashS - 1e-9);
}

function showFlash(s, on) {
  s.flash.visible = on;
  s.rayLines.visible = on;
  if (!on) return;
  s.flash.position.copy(s.truth.position);
  const p = s.rayLines.geometry.attributes.position;
  sceneJson.beacons.forEach((b, k) => {
    p.setXYZ(2 * k, s.truth.position.x, s.truth.position.y, s.truth.position.z);
    p.setXYZ(2 * k + 1, b.position[0], b.position[1], b.position[2]);
  });
  p.needsUpdate = true;
}

function show(x) {
  t = x;
  for (const [id, s] of spheres) {
    const i = at(s.rows, x);
    if (i < 0) { [s.truth, s.est, s.target].forEach((o) => (o.visible = false)); showFlash(s, false); s.shown = null; continue; }
    const r = s.rows[i];
    place(s.truth, r.true || r.est);
    place(s.est, r.est);
    place(s.target, r.tgt);
    const fire = firing(r, x);
    s.plumes.forEach((p, j) => (p.visible = fire.includes(j + 1)));
    const flash = flashing(s.rows, i, x);
    showFlash(s, flash);
    s.shown = { row: i, time: r.t, test: r.test, maneuver: r.maneuver, phase: r.phase, firing: fire, ir_flash: flash,
                truth: s.truth.visible ? s.truth.position.toArray() : null, estimate: s.est.position.toArray(),
                truth_quaternion: s.truth.quaternion.toArray() };
  }
  el("clock").textContent = `t = ${x.toFixed(2)} s`;
  if (t1 > t0) el("seek").value = String((x - t0) / (t1 - t0));
}

function marks() {
  const tl = el("timeline");
  tl.querySelectorAll(".mark").forEach((m) => m.remove());
  if (!(t1 > t0)) return;
  const seen = new Set();
  for (const r of rows) {
    const key = `${r.sphere}/${r.test}/${r.maneuver}`;
    if (seen.has(key) || r.test === 0) continue;
    seen.add(key);
    const m = document.createElement("div");
    m.className = r.maneuver <= 1 ? "mark test" : "mark";
    m.style.left = `${(100 * (r.t - t0)) / (t1 - t0)}%`;
    m.title = `sphere ${r.sphere} test ${r.test} maneuver ${r.maneuver} at ${r.t.toFixed(1)} s`;
    tl.appendChild(m);
  }
}

async function fetchRows() {
  const res = await fetch(`/rows?since=${total}`);
  const j = await res.json();
  for (const r of j.rows) {
    rows.push(r);
    const s = spheres.get(r.sphere);
    if (s) s.rows.push(r);
  }
  total = j.total;
  dropped += j.skipped;
  done = j.done;
  if (rows.length) {
    t0 = rows[0].t;
    t1 = rows[rows.length - 1].t;
  }
  if (j.rows.length) marks();
  const behind = dropped ? ` (${dropped} skipped: the page fell behind)` : "";
  el("status").textContent = (done ? `· ${rows.length} rows` : `· live, ${rows.length} rows`) + behind;
  if (!done) setTimeout(fetchRows, 250);
}

function frame(now) {
  const dt = (now - lastFrame) / 1000;
  lastFrame = now;
  if (playing && rows.length) {
    let x = t + dt;
    if (!done) x = Math.max(x, t1 - 0.5);  // live: keep near the newest row
    show(Math.min(Math.max(x, t0), t1));
  }
  renderer.render(scene, camera);
  requestAnimationFrame(frame);
}

el("play").onclick = () => { playing = !playing; el("play").textContent = playing ? "pause" : "play"; };
el("seek").oninput = () => { playing = false; el("play").textContent = "play"; show(t0 + Number(el("seek").value) * (t1 - t0)); };

// For tests and scripts: what is drawn now, and a way to show a given time.
window.viewState = () => ({ time: t, start: t0, end: t1, rows: rows.length, dropped, done,
  spheres: Object.fromEntries([...spheres].map(([id, s]) => [id, s.shown || null])) });
window.viewSeek = (x) => { playing = false; el("play").textContent = "play"; show(x); renderer.render(scene, camera); return window.viewState(); };
window.viewPlay = (on) => { playing = on; el("play").textContent = playing ? "pause" : "play"; };

const sceneJson = await (await fetch("/scene.json")).json();
document.title = `spheres view: ${sceneJson.name}`;
build(sceneJson);
resize();
await fetchRows();
show(t0);
requestAnimationFrame(frame);
window.viewReady = true;
