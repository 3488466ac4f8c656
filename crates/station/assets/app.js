// heavylift station page: 3D view (three.js r170, vendored), inputs (gamepad, keyboard,
// mouse force handle), charts, live parameters, replay slider. Talks to the server over
// /ws (state in, input out) and /api/* (scenario, params, replay).
import * as THREE from "/vendor/three.module.min.js";

const $ = (id) => document.getElementById(id);
const hl = (window.heavylift = {
  scene: null, state: null, sent: 0, received: 0, charts: null, lastError: null,
});

// ---------------------------------------------------------------- connection
let ws = null;
let replay = false;
function connect() {
  ws = new WebSocket(`ws://${location.host}/ws`);
  ws.onopen = () => { $("conn").textContent = "connected"; $("conn").className = "badge"; };
  ws.onclose = () => {
    $("conn").textContent = "disconnected — retrying"; $("conn").className = "badge off";
    setTimeout(connect, 1000);
  };
  ws.onmessage = (ev) => {
    const m = JSON.parse(ev.data);
    if (m.type === "scene") onScene(m);
    else if (m.type === "state") onState(m);
    else if (m.type === "error") showError(m);
  };
}
function sendInput(msg) {
  if (replay || !ws || ws.readyState !== 1) return;
  ws.send(JSON.stringify(msg));
  hl.sent += 1;
}
async function post(path, body) {
  const r = await fetch(path, { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body) });
  const j = await r.json().catch(() => ({}));
  if (!r.ok) throw new Error(j.error || `${r.status}`);
  return j;
}
function showError(m) { hl.lastError = m.error; $("warning").textContent = m.error; }

// ---------------------------------------------------------------- 3D view
const canvas = $("view");
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
const scene3 = new THREE.Scene();
scene3.background = new THREE.Color(0xdfe6ec);
const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 200);
camera.up.set(0, 0, 1);
scene3.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(3, -2, 6);
scene3.add(sun);

const world = new THREE.Group();   // rebuilt per scene
scene3.add(world);
const mat = (color, opts = {}) => new THREE.MeshStandardMaterial({ color, roughness: 0.6, metalness: 0.1, ...opts });
const MAT = {
  link: mat(0xe0a030), joint: mat(0x3a4552), payload: mat(0x5c84b8), lug: mat(0x2f5d94),
  wing: mat(0x9aa6b2, { transparent: true, opacity: 0.35, depthWrite: false }),
  cut: mat(0x2a3038, { transparent: true, opacity: 0.55, depthWrite: false }),
  target: new THREE.MeshBasicMaterial({ color: 0x1f9d55, wireframe: true }),
  targetNext: new THREE.MeshBasicMaterial({ color: 0xd97706, wireframe: true }),
  targetDone: new THREE.MeshBasicMaterial({ color: 0x1f9d55, transparent: true, opacity: 0.25 }),
  desired: new THREE.MeshBasicMaterial({ color: 0x6b21a8, transparent: true, opacity: 0.5 }),
};

function matrix16(a) { const m = new THREE.Matrix4(); m.set(...a); return m; }
function shapeMesh(shape, material) {
  let g;
  if (shape.type === "box") { const h = shape.half_extents_m; g = new THREE.BoxGeometry(2 * h[0], 2 * h[1], 2 * h[2]); }
  else if (shape.type === "cylinder") g = new THREE.CylinderGeometry(shape.radius_m, shape.radius_m, 2 * shape.half_height_m, 32);
  else if (shape.type === "cone") g = new THREE.ConeGeometry(shape.radius_m, 2 * shape.half_height_m, 32);
  else g = new THREE.SphereGeometry(shape.radius_m, 24, 16);
  const mesh = new THREE.Mesh(g, material);
  const edges = new THREE.LineSegments(new THREE.EdgesGeometry(g, 25), new THREE.LineBasicMaterial({ color: 0x2a3038, transparent: true, opacity: 0.5 }));
  mesh.add(edges);
  return mesh;
}
function posed(ps, material) {
  const m = shapeMesh(ps.shape, material);
  m.matrixAutoUpdate = false;
  m.matrix.copy(matrix16(ps.pose));
  return m;
}

let links = [], joints = [], payloadGroup = null, targets = [], arrows = {}, contactPts = null;
let desiredMark = null, dragLine = null, L = 1;
const unitCyl = new THREE.CylinderGeometry(1, 1, 1, 16);
const unitSph = new THREE.SphereGeometry(1, 16, 12);

function makeArrow(color) {
  const a = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(), 1, color, 0.1, 0.05);
  a.visible = false; world.add(a); return a;
}
function label(text, color) {
  const c = document.createElement("canvas"); c.width = 64; c.height = 64;
  const g = c.getContext("2d"); g.fillStyle = color; g.font = "bold 44px sans-serif"; g.textAlign = "center"; g.textBaseline = "middle"; g.fillText(text, 32, 34);
  const s = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(c), depthTest: false }));
  return s;
}

function buildScene(info) {
  world.clear();
  links = []; joints = []; targets = [];
  const sc = info.scene;
  // Size of the scene: the waypoints, environment and joint limits set the camera and scales.
  const pts = [];
  sc.environment.forEach((s) => pts.push(new THREE.Vector3().setFromMatrixPosition(matrix16(s.block.pose))));
  sc.targets.forEach((t) => pts.push(new THREE.Vector3().setFromMatrixPosition(matrix16(t.pose))));
  pts.push(new THREE.Vector3(0, 0, 0));
  const box = new THREE.Box3().setFromPoints(pts);
  const size = box.getSize(new THREE.Vector3()).length();
  L = Math.max(0.3, size * 0.5);
  // Environment: block translucent, cuts dark.
  for (const s of sc.environment) {
    world.add(posed(s.block, MAT.wing));
    for (const c of s.cuts) world.add(posed(c, MAT.cut));
  }
  // Targets.
  for (const t of sc.targets) { const m = posed(t, MAT.target); world.add(m); targets.push(m);
    if (sc.targets.length > 1) { const l = label(t.label, "#1f5f3a"); l.scale.set(0.12 * L, 0.12 * L, 1); l.position.setFromMatrixPosition(m.matrix); l.position.z += 0.06 * L; world.add(l); } }
  // Payload (payload frame).
  payloadGroup = new THREE.Group(); payloadGroup.matrixAutoUpdate = false;
  for (const p of sc.payload) payloadGroup.add(posed(p, /lug/.test(p.label) ? MAT.lug : MAT.payload));
  world.add(payloadGroup);
  // Arm: links as cylinders between the skeleton points.
  const r = sc.link_radius_m;
  for (let i = 0; i < 2 * sc.joints.length + 1; i++) { const m = new THREE.Mesh(unitCyl, MAT.link); m.userData.r = r * (i < 4 ? 1.3 : 0.9); world.add(m); links.push(m); }
  for (let i = 0; i < sc.joints.length + 1; i++) { const m = new THREE.Mesh(unitSph, MAT.joint); m.scale.setScalar(r * 1.4); world.add(m); joints.push(m); }
  desiredMark = new THREE.Mesh(unitSph, MAT.desired); desiredMark.scale.setScalar(r * 0.8); world.add(desiredMark);
  // Ground grid below everything, base axes with labels.
  const zmin = Math.min(box.min.z, -0.2) - 0.3 * L;
  const grid = new THREE.GridHelper(8 * L, 16, 0x8795a3, 0xb8c2cc); grid.rotation.x = Math.PI / 2; grid.position.z = zmin; world.add(grid);
  const ax = new THREE.AxesHelper(0.5 * L); world.add(ax);
  [["X", "#c0392b", [0.58, 0, 0]], ["Y", "#1e8449", [0, 0.58, 0]], ["Z", "#1f5fa8", [0, 0, 0.58]]].forEach(([t, c, p]) => {
    const l = label(t, c); l.scale.set(0.1 * L, 0.1 * L, 1); l.position.set(p[0] * L, p[1] * L, p[2] * L); world.add(l); });
  arrows = { handle: makeArrow(0x1f5fa8), contact: makeArrow(0xc0392b), drag: makeArrow(0x7c3aed) };
  contactPts = new THREE.Points(new THREE.BufferGeometry(), new THREE.PointsMaterial({ color: 0xe67e22, size: 6, sizeAttenuation: false, depthTest: false }));
  world.add(contactPts);
  dragLine = new THREE.Line(new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), new THREE.Vector3()]), new THREE.LineDashedMaterial({ color: 0x7c3aed, dashSize: 0.02, gapSize: 0.01 }));
  dragLine.visible = false; world.add(dragLine);
  needFit = true;
}

// Fit the camera to the arm and the scene on the first state of a scene: from the side of
// the arm (a quarter turn from base → endpoint), 25° above the horizontal.
let needFit = true;
function fitCamera(s) {
  const pts = s.skeleton_base_m.map((p) => new THREE.Vector3(...p));
  pts.push(new THREE.Vector3().setFromMatrixPosition(matrix16(s.payload_pose)));
  hl.scene.scene.environment.forEach((e) => pts.push(new THREE.Vector3().setFromMatrixPosition(matrix16(e.block.pose))));
  const box = new THREE.Box3().setFromPoints(pts);
  const extent = Math.max(0.3, box.getSize(new THREE.Vector3()).length());
  L = 0.5 * extent;
  orbit.target.copy(box.getCenter(new THREE.Vector3()));
  const e = new THREE.Vector3().setFromMatrixPosition(matrix16(s.endpoint_pose));
  const dir = Math.atan2(e.y, e.x);
  orbit.theta = dir - 1.9; orbit.phi = Math.PI / 2 - 0.45; orbit.radius = 1.25 * extent;
  updateCamera();
  needFit = false;
}

function placeCylinder(m, a, b) {
  const A = new THREE.Vector3(...a), B = new THREE.Vector3(...b);
  const d = B.clone().sub(A); const len = d.length();
  m.visible = len > 1e-6;
  if (!m.visible) return;
  m.position.copy(A).add(B).multiplyScalar(0.5);
  m.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), d.normalize());
  m.scale.set(m.userData.r, len, m.userData.r);
}
function setArrow(a, origin, v, scale) {
  const V = new THREE.Vector3(...v); const n = V.length();
  a.visible = n * scale > 1e-4;
  if (!a.visible) return;
  a.position.set(...origin); a.setDirection(V.clone().normalize());
  const len = Math.min(n * scale, 3 * L); a.setLength(len, Math.min(0.25 * len, 0.08 * L), Math.min(0.12 * len, 0.04 * L));
}
function updateScene3(s) {
  if (!payloadGroup || !s.skeleton_base_m.length) return;
  if (needFit) fitCamera(s);
  const k = s.skeleton_base_m;
  for (let i = 0; i < links.length; i++) { if (i + 1 < k.length) placeCylinder(links[i], k[i], k[i + 1]); else links[i].visible = false; }
  // Joint spheres at the frame origins (every other skeleton point after the base).
  for (let i = 0; i < joints.length; i++) { const p = k[Math.min(2 * i, k.length - 1)]; joints[i].position.set(...p); }
  payloadGroup.matrix.copy(matrix16(s.payload_pose));
  const dp = matrix16(s.desired_endpoint_pose); desiredMark.position.setFromMatrixPosition(dp);
  const hp = new THREE.Vector3().setFromMatrixPosition(matrix16(s.handle_pose));
  const ep = new THREE.Vector3().setFromMatrixPosition(matrix16(s.endpoint_pose));
  const fs = 0.5 * L / Math.max(1e-9, 5 * hl.scene.scene.input_scale.force_n);
  setArrow(arrows.handle, hp.toArray(), s.handle_force_base_n, fs * 5);
  setArrow(arrows.contact, ep.toArray(), s.contact_force_base_n, fs);
  const pos = new Float32Array(s.contacts.length * 3);
  s.contacts.forEach((c, i) => pos.set(c.point_base_m, 3 * i));
  contactPts.geometry.setAttribute("position", new THREE.BufferAttribute(pos, 3));
  const st = s.status;
  targets.forEach((t, i) => {
    if (targets.length === 1) t.material = st.success ? MAT.targetDone : MAT.target;
    else t.material = i < st.reached ? MAT.targetDone : i === st.next_target ? MAT.targetNext : MAT.target;
  });
}

// Orbit camera (hand-written: three.js's OrbitControls is a separate module file).
const orbit = { target: new THREE.Vector3(), theta: 0, phi: 1.0, radius: 5, drag: null };
function updateCamera() {
  dirty = true;
  const o = orbit; const sp = Math.sin(o.phi);
  camera.position.set(o.target.x + o.radius * sp * Math.cos(o.theta), o.target.y + o.radius * sp * Math.sin(o.theta), o.target.z + o.radius * Math.cos(o.phi));
  camera.lookAt(o.target);
}
function resize() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) || canvas.height !== Math.floor(h * renderer.getPixelRatio())) {
    renderer.setSize(w, h, false); camera.aspect = w / Math.max(1, h); camera.updateProjectionMatrix();
    dirty = true;
  }
}

// ---------------------------------------------------------------- mouse: orbit and force handle
const ray = new THREE.Raycaster();
let grab = null; // {local: Vector3 in payload frame, plane: Plane, cursor: Vector3}
function ndc(ev) { const r = canvas.getBoundingClientRect(); return new THREE.Vector2(((ev.clientX - r.left) / r.width) * 2 - 1, -((ev.clientY - r.top) / r.height) * 2 + 1); }
canvas.addEventListener("contextmenu", (e) => e.preventDefault());
canvas.addEventListener("pointerdown", (ev) => {
  canvas.setPointerCapture(ev.pointerId);
  if (ev.button === 0 && payloadGroup && !replay) {
    ray.setFromCamera(ndc(ev), camera);
    const hit = ray.intersectObject(payloadGroup, true).find((h) => h.object.isMesh);
    if (hit) {
      const inv = payloadGroup.matrix.clone().invert();
      const n = camera.getWorldDirection(new THREE.Vector3());
      grab = { local: hit.point.clone().applyMatrix4(inv), plane: new THREE.Plane().setFromNormalAndCoplanarPoint(n, hit.point), cursor: hit.point.clone() };
      return;
    }
  }
  orbit.drag = { x: ev.clientX, y: ev.clientY, pan: ev.button === 2 || ev.shiftKey };
});
canvas.addEventListener("pointermove", (ev) => {
  if (grab) { ray.setFromCamera(ndc(ev), camera); ray.ray.intersectPlane(grab.plane, grab.cursor); return; }
  const d = orbit.drag; if (!d) return;
  const dx = ev.clientX - d.x, dy = ev.clientY - d.y; d.x = ev.clientX; d.y = ev.clientY;
  if (d.pan) {
    const right = new THREE.Vector3().crossVectors(camera.getWorldDirection(new THREE.Vector3()), camera.up).normalize();
    const up = new THREE.Vector3().crossVectors(right, camera.getWorldDirection(new THREE.Vector3())).normalize();
    const k = orbit.radius * 0.0015;
    orbit.target.addScaledVector(right, -dx * k).addScaledVector(up, dy * k);
  } else { orbit.theta -= dx * 0.008; orbit.phi = Math.min(3.1, Math.max(0.05, orbit.phi - dy * 0.008)); }
  updateCamera();
});
canvas.addEventListener("pointerup", () => { orbit.drag = null; if (grab) { grab = null; dragLine.visible = false; arrows.drag.visible = false; dirty = true; } });
canvas.addEventListener("wheel", (ev) => { ev.preventDefault(); orbit.radius *= Math.exp(ev.deltaY * 0.001); updateCamera(); }, { passive: false });
canvas.addEventListener("dblclick", () => { if (payloadGroup) { orbit.target.setFromMatrixPosition(payloadGroup.matrix); updateCamera(); } });

// ---------------------------------------------------------------- keyboard and gamepad
const held = new Set();
const AXES = { KeyW: [0, 1], ArrowUp: [0, 1], KeyS: [0, -1], ArrowDown: [0, -1], KeyD: [1, 1], ArrowRight: [1, 1], KeyA: [1, -1], ArrowLeft: [1, -1],
  KeyR: [2, 1], KeyF: [2, -1], KeyQ: [5, 1], KeyE: [5, -1], KeyI: [3, 1], KeyK: [3, -1], KeyL: [4, 1], KeyJ: [4, -1] };
window.addEventListener("keydown", (ev) => {
  if (ev.target.tagName === "INPUT" || ev.target.tagName === "SELECT") return;
  if (AXES[ev.code]) { held.add(ev.code); ev.preventDefault(); return; }
  if (ev.repeat) return;
  if (ev.code === "Space" || ev.code === "Escape") { ev.preventDefault(); estop(); }
  else if (ev.code === "Enter") acknowledge();
  else if (ev.code === "Digit1") sendInput({ stop: "category1" });
  else if (ev.code === "Digit2") sendInput({ stop: "category2" });
  else if (ev.code === "KeyT") sendInput({ tare: true });
  else if (ev.code === "KeyM") toggleMode();
  else if (ev.code === "KeyP") togglePause();
});
window.addEventListener("keyup", (ev) => held.delete(ev.code));
window.addEventListener("blur", () => held.clear());

// Command axes: [forward, right, up, tip, roll, turn], each in [-1, 1], as the camera looks.
function keyAxes() {
  const a = [0, 0, 0, 0, 0, 0];
  for (const k of held) { const [i, s] = AXES[k]; a[i] += s; }
  const fine = held.has("ShiftLeft") || held.has("ShiftRight") ? 0.25 : 1;
  return a.map((v) => Math.max(-1, Math.min(1, v)) * fine);
}
window.addEventListener("keydown", (ev) => { if (ev.code.startsWith("Shift")) held.add(ev.code); });
const dz = (v) => (Math.abs(v) < 0.12 ? 0 : (v - Math.sign(v) * 0.12) / 0.88);
let padPrev = [];
function padAxes() {
  const pads = navigator.getGamepads ? navigator.getGamepads() : [];
  const p = Array.from(pads || []).find((g) => g && g.connected);
  $("in-pad").textContent = p ? p.id.slice(0, 40) : "none";
  if (!p) return null;
  const ax = (i) => dz(p.axes[i] || 0);
  const bt = (i) => (p.buttons[i] ? p.buttons[i].value : 0);
  const pressed = (i) => !!(p.buttons[i] && p.buttons[i].pressed);
  // Edges of the buttons: A mode, Y tare, B e-stop, Start acknowledge.
  [[0, toggleMode], [3, () => sendInput({ tare: true })], [1, estop], [9, acknowledge]].forEach(([i, f]) => { if (pressed(i) && !padPrev[i]) f(); });
  padPrev = p.buttons.map((b) => b.pressed);
  return [-ax(1), ax(0), bt(7) - bt(6), -ax(3), bt(5) - bt(4), -ax(2)];
}

// Camera-relative axes → base frame [vx, vy, vz, wx, wy, wz] (unit scale).
function toBase(a) {
  const f = camera.getWorldDirection(new THREE.Vector3()); f.z = 0;
  if (f.length() < 1e-6) f.set(1, 0, 0); f.normalize();
  const r = new THREE.Vector3(f.y, -f.x, 0);  // right = forward × up
  const z = new THREE.Vector3(0, 0, 1);
  const v = f.clone().multiplyScalar(a[0]).addScaledVector(r, a[1]).addScaledVector(z, a[2]);
  // tip away (about right: +), roll right (about forward), turn left (about +z).
  const w = r.clone().multiplyScalar(a[3]).addScaledVector(f, a[4]).addScaledVector(z, a[5]);
  return [v.x, v.y, v.z, w.x, w.y, w.z];
}

let lastSentZero = true, lastSend = 0;
function inputTick(now) {
  if (replay || !hl.scene || !hl.state) return;
  const sc = hl.scene.scene.input_scale;
  let a = keyAxes();
  const pad = padAxes();
  if (pad) a = a.map((v, i) => Math.max(-1, Math.min(1, v + pad[i])));
  const b = toBase(a);
  const insertion = hl.state.mode_requested === "insertion";
  let msg = null, nonzero = a.some((v) => v !== 0);
  if (grab && payloadGroup) {
    // Mouse force handle: a spring from the grabbed point (moving with the payload) to the cursor.
    const gp = grab.local.clone().applyMatrix4(payloadGroup.matrix);
    dragLine.geometry.setFromPoints([gp, grab.cursor]); dragLine.computeLineDistances(); dragLine.visible = true;
    const F = grab.cursor.clone().sub(gp).multiplyScalar(sc.drag_n_per_m);
    const fmax = 2 * sc.force_n; if (F.length() > fmax) F.setLength(fmax);
    const hp = new THREE.Vector3().setFromMatrixPosition(matrix16(hl.state.handle_pose));
    const T = gp.clone().sub(hp).cross(F);
    const tmax = 2 * sc.torque_nm; if (T.length() > tmax) T.setLength(tmax);
    setArrow(arrows.drag, gp.toArray(), F.toArray(), 0.5 * L / Math.max(1e-9, 5 * sc.force_n) * 5);
    dirty = true;
    msg = { handle: { force_n: F.toArray(), torque_nm: T.toArray(), frame: "base" } };
    nonzero = true;
    $("hint").textContent = insertion ? "" : "The force handle acts in insertion mode (press M).";
  } else if (nonzero) {
    if (insertion) msg = { handle: { force_n: b.slice(0, 3).map((v) => v * sc.force_n), torque_nm: b.slice(3).map((v) => v * sc.torque_nm), frame: "base" } };
    else msg = { joystick: { twist_base: [...b.slice(0, 3).map((v) => v * sc.speed_m_s), ...b.slice(3).map((v) => v * sc.rate_rad_s)] } };
    $("hint").textContent = "";
  }
  if (msg && now - lastSend > 30) { sendInput(msg); lastSend = now; lastSentZero = false; }
  else if (!nonzero && !lastSentZero) {
    sendInput({ joystick: { twist_base: [0, 0, 0, 0, 0, 0] }, handle: { force_n: [0, 0, 0], torque_nm: [0, 0, 0] } });
    lastSentZero = true;
  }
}

// ---------------------------------------------------------------- buttons
function estop() { sendInput({ estop: true }); }
function acknowledge() { sendInput({ acknowledge: true }); }
function setMode(m) { sendInput({ mode: m }); }
function toggleMode() { if (hl.state) setMode(hl.state.mode_requested === "insertion" ? "position" : "insertion"); }
function togglePause() { if (hl.state) sendInput({ pause: !hl.state.timing.paused }); }
$("b-position").onclick = () => setMode("position");
$("b-insertion").onclick = () => setMode("insertion");
$("b-tare").onclick = () => sendInput({ tare: true });
$("b-ack").onclick = acknowledge;
$("b-estop").onclick = estop;
$("b-stop1").onclick = () => sendInput({ stop: "category1" });
$("b-stop2").onclick = () => sendInput({ stop: "category2" });
$("b-release").onclick = () => sendInput({ stop: "release" });
$("b-pause").onclick = togglePause;
$("reset").onclick = async () => {
  const body = { name: $("scenario").value, start: $("start").value };
  if ($("seed").value !== "") body.seed = Number($("seed").value);
  try { await post("/api/scenario", body); $("warning").textContent = ""; } catch (e) { showError({ error: e.message }); }
};

// ---------------------------------------------------------------- charts
const WINDOW_S = 20;
function makeChart(id, title, unit, series) { return { canvas: $(id), title, unit, series: series.map((s) => ({ ...s, t: [], v: [] })) }; }
hl.charts = {
  contact: makeChart("c-contact", "contact force", "N", [{ name: "contact", color: "#c0392b" }, { name: "k_U × push", color: "#999", dash: [4, 3] }]),
  handle: makeChart("c-handle", "handle force |F|", "N", [{ name: "handle", color: "#1f5fa8" }]),
  track: makeChart("c-track", "tracking error", "mm", [{ name: "error", color: "#6b21a8" }]),
};
function pushChart(c, t, values) {
  c.series.forEach((s, i) => {
    if (s.t.length && t < s.t[s.t.length - 1]) { s.t.length = 0; s.v.length = 0; }
    s.t.push(t); s.v.push(values[i]);
    while (s.t.length && s.t[0] < t - WINDOW_S) { s.t.shift(); s.v.shift(); }
  });
}
function drawChart(c, tNow) {
  const cv = c.canvas, g = cv.getContext("2d");
  const W = (cv.width = cv.clientWidth * (window.devicePixelRatio || 1)), H = (cv.height = cv.clientHeight * (window.devicePixelRatio || 1));
  const px = window.devicePixelRatio || 1;
  g.clearRect(0, 0, W, H);
  let lo = 0, hi = 1e-9;
  c.series.forEach((s) => s.v.forEach((v) => { if (v !== null && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); } }));
  if (hi - lo < 1e-9) hi = lo + 1;
  const pad = 4 * px, left = 4 * px, top = 16 * px, bottom = H - 4 * px;
  const x = (t) => left + ((t - (tNow - WINDOW_S)) / WINDOW_S) * (W - left - pad);
  const y = (v) => bottom - ((v - lo) / (hi - lo)) * (bottom - top);
  g.strokeStyle = "#e3e8ed"; g.lineWidth = px; g.beginPath(); g.moveTo(left, y(0)); g.lineTo(W - pad, y(0)); g.stroke();
  c.series.forEach((s) => {
    g.strokeStyle = s.color; g.lineWidth = 1.5 * px; g.setLineDash((s.dash || []).map((d) => d * px)); g.beginPath();
    let pen = false;
    s.t.forEach((t, i) => { const v = s.v[i]; if (v === null || !isFinite(v)) { pen = false; return; } if (pen) g.lineTo(x(t), y(v)); else { g.moveTo(x(t), y(v)); pen = true; } });
    g.stroke(); g.setLineDash([]);
  });
  const cur = c.series[0].v[c.series[0].v.length - 1];
  g.fillStyle = "#1c232b"; g.font = `${11 * px}px system-ui`;
  g.fillText(`${c.title}: ${cur === undefined || cur === null ? "—" : cur.toFixed(c.unit === "mm" ? 1 : 0)} ${c.unit}   (max ${hi.toFixed(c.unit === "mm" ? 1 : 0)})`, left, 12 * px);
}

// ---------------------------------------------------------------- replay
let series = null;
async function loadSeries() {
  series = await fetch("/api/replay/series").then((r) => r.json());
}
function replayCharts(t) {
  if (!series) return;
  const c = hl.charts;
  for (const ch of Object.values(c)) ch.series.forEach((s) => { s.t.length = 0; s.v.length = 0; });
  series.t_s.forEach((ti, i) => {
    if (ti < t - WINDOW_S || ti > t) return;
    pushChart(c.contact, ti, [series.contact_force_n[i], series.contact_target_n[i]]);
    pushChart(c.handle, ti, [series.handle_force_n[i]]);
    pushChart(c.track, ti, [1000 * series.tracking_error_m[i]]);
  });
}
let sliding = false;
$("slider").addEventListener("input", () => { sliding = true; post("/api/replay", { t_s: Number($("slider").value) }).catch(() => {}); });
$("slider").addEventListener("change", () => { sliding = false; });
$("play").onclick = () => { if (hl.state) post("/api/replay", { playing: !!hl.state.timing.paused }).catch(() => {}); };
$("rspeed").onchange = () => post("/api/replay", { speed: Number($("rspeed").value) }).catch(() => {});

// ---------------------------------------------------------------- live parameters
function buildParams(info) {
  const box = $("params"); box.innerHTML = "";
  for (const p of info.live_params) {
    const row = document.createElement("div"); row.className = "param";
    const lab = document.createElement("label"); lab.textContent = `${p.label}${p.unit ? " [" + p.unit + "]" : ""}`; lab.title = p.key;
    const val = document.createElement("span"); val.className = "val"; val.id = "pv-" + p.key;
    row.append(lab, val);
    if (p.kind === "switch") {
      const cb = document.createElement("input"); cb.type = "checkbox"; cb.id = "pi-" + p.key;
      cb.onchange = () => setParam(p.key, cb.checked);
      lab.prepend(cb);
    } else {
      const sl = document.createElement("input"); sl.type = "range"; sl.min = 0; sl.max = 1000; sl.step = 1; sl.id = "pi-" + p.key;
      const toV = (u) => (p.log ? p.min * Math.pow(p.max / p.min, u / 1000) : p.min + (p.max - p.min) * (u / 1000));
      sl.oninput = () => { val.textContent = fmt(toV(Number(sl.value))); };
      sl.onchange = () => { const v = toV(Number(sl.value)); setParam(p.key, p.kind === "vector3" ? [v, v, v] : v); };
      sl.dataset.log = p.log ? "1" : ""; sl.dataset.min = p.min; sl.dataset.max = p.max;
      row.append(sl);
    }
    box.append(row);
  }
}
const fmt = (v) => (Math.abs(v) >= 0.01 && Math.abs(v) < 1000 ? Number(v.toPrecision(3)).toString() : v.toExponential(2));
async function setParam(key, value) {
  try { await post("/api/params", { [key]: value }); $("paramerr").textContent = ""; }
  catch (e) { $("paramerr").textContent = e.message; }
}
function showParams(values) {
  if (!hl.scene) return;
  for (const p of hl.scene.live_params) {
    const v = values[p.key]; if (v === undefined) continue;
    const val = $("pv-" + p.key), inp = $("pi-" + p.key);
    if (p.kind === "switch") { if (inp) inp.checked = !!v; if (val) val.textContent = v ? "on" : "off"; continue; }
    const x = Array.isArray(v) ? v[0] : v;
    if (val && document.activeElement !== inp) val.textContent = Array.isArray(v) ? v.map(fmt).join(", ") : fmt(x);
    if (inp && document.activeElement !== inp) {
      const u = p.log ? (1000 * Math.log(Math.max(x, p.min) / p.min)) / Math.log(p.max / p.min) : (1000 * (x - p.min)) / (p.max - p.min);
      inp.value = Math.max(0, Math.min(1000, u));
    }
  }
}

// ---------------------------------------------------------------- messages
function onScene(m) {
  hl.scene = m;
  replay = m.source === "replay";
  $("source").textContent = replay ? "REPLAY" : "LIVE"; $("source").className = replay ? "badge replay" : "badge";
  $("replaybar").hidden = !replay;
  ["controls", "paramscard"].forEach((id) => { $(id).style.display = replay ? "none" : ""; });
  $("reset").disabled = replay;
  const sel = $("scenario"); sel.innerHTML = "";
  for (const s of m.scenarios) { const o = document.createElement("option"); o.value = s.name; o.textContent = s.name; o.title = s.title; sel.append(o); }
  sel.value = m.scene.scenario; sel.disabled = replay;
  $("start").value = m.scene.start;
  $("title").textContent = `${m.scene.title} — ${m.scene.robot}, seed ${m.scene.seed}, ${m.scene.start} start`;
  $("successdef").textContent = `Success (the experiment ${m.scene.experiment}'s definition): ${m.scene.success}.`;
  $("t-steps").textContent = `${(1000 * m.scene.control_period_s).toFixed(1)} ms / ${(1000 * m.scene.physics_dt_s).toFixed(2)} ms`;
  $("recording").textContent = m.recording ? `recording: ${m.recording}` : "";
  if (replay) { $("slider").max = m.replay.duration_s; loadSeries(); }
  for (const ch of Object.values(hl.charts)) ch.series.forEach((s) => { s.t.length = 0; s.v.length = 0; });
  buildScene(m); buildParams(m);
}
const v3s = (v, d = 1) => v.map((x) => x.toFixed(d)).join(", ");
function onState(s) {
  hl.state = s; hl.received += 1; dirty = true;
  updateScene3(s);
  const sup = s.supervisor, st = s.status;
  $("words").textContent = sup.words;
  const bad = sup.estop || sup.safe_action === "brake" || sup.safe_state === "braked" || s.error;
  const warn = sup.stop || (sup.safe_state && sup.safe_state !== "normal") || sup.safety_event ||
    sup.safe_action === "hold" || sup.watchdog || s.mode_refused || sup.warning;
  $("supervisor").className = "card " + (bad ? "state-bad" : warn ? "state-warn" : "state-ok");
  $("mode").textContent = s.mode + (s.mode !== s.mode_requested ? ` (requested ${s.mode_requested})` : "");
  $("refused").textContent = s.mode_refused ? `refused: ${s.mode_refused}` : "";
  $("safe-state").textContent = (sup.safe_state || "—") + (sup.safety_event ? ` · ${sup.safety_event}` : "");
  const sf = sup.safety;
  $("sup-force").textContent = sf ? `contact ${sf.contact_force_n.toFixed(0)} N · joint side ` +
    (sf.joint_channel_valid ? `${sf.joint_force_n.toFixed(0)} ± ${sf.joint_force_bound_n.toFixed(0)} N` : "—") +
    ` · limit ${sf.force_limit_n.toFixed(0)} N` : "—";
  $("fault").textContent = sup.fault || "none";
  $("watchdog").textContent = sup.watchdog || "none";
  $("limits").textContent = s.limits.length ? s.limits.join(", ") : "none";
  $("warning").textContent = s.error || sup.warning || hl.lastError || "";
  $("b-position").classList.toggle("active", s.mode_requested === "position");
  $("b-insertion").classList.toggle("active", s.mode_requested === "insertion");
  $("b-pause").textContent = s.timing.paused ? "Resume" : "Pause";
  $("phase").textContent = st.phase;
  $("score").textContent = st.score;
  $("elapsed").textContent = st.elapsed_s == null ? "— (starts at your first input)" : `${st.elapsed_s.toFixed(1)} s`;
  $("tts").textContent = st.time_to_success_s == null ? "—" : `${st.time_to_success_s.toFixed(1)} s`;
  $("peak").textContent = `${st.peak_contact_force_n.toFixed(1)} N`;
  $("success").textContent = st.success ? "YES" : st.inserted ? "holding…" : "no";
  $("clock").textContent = `t = ${s.t_s.toFixed(2)} s`;
  $("in-joy").textContent = v3s(s.joystick_twist_base.slice(0, 3), 3) + " m/s";
  $("in-handle").textContent = v3s(s.handle_force_base_n) + " N";
  $("in-contact").textContent = v3s(s.contact_force_base_n) + " N";
  const tm = s.timing;
  $("t-speed").textContent = `${tm.speed}× / ${tm.achieved_speed.toFixed(2)}×${tm.paused ? " (paused)" : ""}`;
  $("t-jitter").textContent = `${tm.jitter_mean_us.toFixed(0)} / ${tm.jitter_max_us.toFixed(0)} µs`;
  $("t-worst").textContent = `${tm.jitter_worst_us.toFixed(0)} µs`;
  $("t-over").textContent = `${tm.overruns} / ${tm.resyncs} of ${tm.periods} periods`;
  $("t-update").textContent = `${tm.worst_update_us.toFixed(0)} / ${tm.worst_period_us.toFixed(0)} µs`;
  showParams(s.params);
  if (replay) {
    if (!sliding) $("slider").value = s.t_s;
    $("replaytime").textContent = `${s.t_s.toFixed(2)} / ${hl.scene.replay.duration_s.toFixed(2)} s`;
    $("play").textContent = tm.paused ? "▶ play" : "❚❚ pause";
    replayCharts(s.t_s);
  } else {
    const c = hl.charts;
    pushChart(c.contact, s.t_s, [st.contact_force_n, st.contact_target_n]);
    pushChart(c.handle, s.t_s, [Math.hypot(...s.handle_wrench.force_n)]);
    pushChart(c.track, s.t_s, [1000 * st.tracking_error_m]);
  }
}

// ---------------------------------------------------------------- frame loop
// Render only when something changed (a state, the camera, the window): the page then
// costs little even with software WebGL.
let dirty = true;
function frame() {
  resize();
  if (dirty) {
    dirty = false;
    hl.frames = (hl.frames || 0) + 1;
    if (hl.state) for (const c of Object.values(hl.charts)) drawChart(c, hl.state.t_s);
    renderer.render(scene3, camera);
  }
  requestAnimationFrame(frame);
}
connect();
requestAnimationFrame(frame);
// Inputs at 30 Hz, independent of the frame rate (a slow renderer must not slow the inputs).
setInterval(() => inputTick(performance.now()), 33);
