// speclink view's page: draws the scene of GET /api/scene and, whenever the start point or the
// target moves, the solutions of POST /api/solve (docs/view.md). The drawn state is kept in
// window.speclinkView for tests.
import * as THREE from '/three/build/three.module.js';
import { OrbitControls } from '/three/examples/jsm/controls/OrbitControls.js';

const canvas = document.getElementById('view');
const statusLine = document.getElementById('status');
const solutionList = document.getElementById('solutions');

const EVENT_COLOURS = {
  'reflect': 0xffa040, 'refract-in': 0x40d0ff, 'refract-out': 0x40d0ff, 'tir': 0xff60ff,
  'fresnel-reflect': 0xffff60,
};
const PATH_COLOURS = [0xffffff, 0xff8080, 0x80ff80, 0x8080ff, 0xffff80, 0xff80ff, 0x80ffff];

// The state a test reads: what is drawn, the last answer, and how to find a handle on screen.
const view = {
  ready: false, error: null, scene: null, objects: [], from: null, to: null,
  solveCount: 0, pending: false, solved: null, solutions: [], paths: [], iterateLines: 0,
  stats: null, screenOf: null,
};
window.speclinkView = view;

const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
const scene3 = new THREE.Scene();
scene3.background = new THREE.Color(0x1b1d22);
scene3.add(new THREE.AmbientLight(0xffffff, 0.45));
const sun = new THREE.DirectionalLight(0xffffff, 0.7);
scene3.add(sun);
const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 1000);
const controls = new OrbitControls(camera, canvas);
const pathGroup = new THREE.Group();
scene3.add(pathGroup);

function setStatus(text, isError) {
  statusLine.textContent = text;
  statusLine.className = isError ? 'error' : '';
}

function vec(a) { return new THREE.Vector3(a[0], a[1], a[2]); }
function arr(v) { return [v.x, v.y, v.z]; }
function fmt(x) { return Number(x).toExponential(2); }
function pointText(v) { return v.map((x) => +x.toPrecision(12)).join(', '); }

function resize() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== Math.floor(w * window.devicePixelRatio) ||
      canvas.height !== Math.floor(h * window.devicePixelRatio)) {
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
  }
}

function draw() {
  resize();
  renderer.render(scene3, camera);
}

function materialFor(m) {
  if (m.kind === 'mirror')
    return new THREE.MeshPhongMaterial({ color: 0xd8dde6, specular: 0xffffff, shininess: 80,
                                         side: THREE.DoubleSide });
  if (m.kind === 'dielectric')
    return new THREE.MeshPhongMaterial({ color: 0x88c8ff, transparent: true, opacity: 0.3,
                                         specular: 0xffffff, shininess: 90,
                                         side: THREE.DoubleSide, depthWrite: false });
  const a = m.albedo || [0.7, 0.7, 0.7];
  return new THREE.MeshLambertMaterial({ color: new THREE.Color(a[0], a[1], a[2]),
                                         side: THREE.DoubleSide });
}

function addObject(o, scale) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(o.positions, 3));
  let drawn;
  if (o.triangles) {
    geometry.setIndex(o.triangles);
    geometry.computeVertexNormals();
    drawn = new THREE.Mesh(geometry, materialFor(o.material));
    view.objects.push({ name: o.name, kind: 'mesh', count: o.triangles.length / 3 });
  } else {
    const colour = o.material.kind === 'dielectric' ? 0x88c8ff
                 : o.material.kind === 'mirror' ? 0xd8dde6 : 0x999999;
    drawn = new THREE.Points(geometry, new THREE.PointsMaterial({
      color: colour, size: 0.004 * scale, sizeAttenuation: true }));
    view.objects.push({ name: o.name, kind: 'points', count: o.positions.length / 3 });
  }
  drawn.name = o.name;
  scene3.add(drawn);
}

function addLight(l, scale) {
  const yellow = new THREE.MeshBasicMaterial({ color: 0xffee88, wireframe: true });
  if (l.kind === 'sphere') {
    const m = new THREE.Mesh(new THREE.SphereBufferGeometry(l.radius, 16, 8), yellow);
    m.position.copy(vec(l.position));
    scene3.add(m);
  } else if (l.kind === 'quad') {
    const p = vec(l.position), e1 = vec(l.e1), e2 = vec(l.e2);
    const corners = [p, p.clone().add(e1), p.clone().add(e1).add(e2), p.clone().add(e2), p];
    scene3.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(corners),
                              new THREE.LineBasicMaterial({ color: 0xffee88 })));
  } else {
    const m = new THREE.Mesh(new THREE.SphereBufferGeometry(0.004 * scale, 8, 4), yellow);
    m.position.copy(vec(l.position));
    scene3.add(m);
  }
}

// The two handles, drawn over everything.
function handle(colour, radius) {
  const m = new THREE.Mesh(new THREE.SphereBufferGeometry(radius, 20, 12),
                           new THREE.MeshBasicMaterial({ color: colour, depthTest: false }));
  m.renderOrder = 10;
  scene3.add(m);
  return m;
}
let fromHandle, toHandle;

function setHandle(which, p) {
  (which === 'from' ? fromHandle : toHandle).position.copy(vec(p));
  view[which] = p.slice();
  document.getElementById(which).value = pointText(p);
}

// Where a handle is on screen, in CSS pixels from the canvas's top-left corner.
view.screenOf = (which) => {
  const p = (which === 'from' ? fromHandle : toHandle).position.clone().project(camera);
  return { x: (p.x + 1) / 2 * canvas.clientWidth, y: (1 - p.y) / 2 * canvas.clientHeight };
};

function line(points, colour, opacity) {
  const material = new THREE.LineBasicMaterial({ color: colour, transparent: opacity < 1,
                                                 opacity, depthTest: opacity >= 1 });
  return new THREE.Line(new THREE.BufferGeometry().setFromPoints(points), material);
}

function clearPaths() {
  while (pathGroup.children.length) {
    const c = pathGroup.children.pop();
    c.geometry.dispose();
    c.material.dispose();
  }
}

function showSolutions(answer) {
  clearPaths();
  view.paths = [];
  view.iterateLines = 0;
  const scale = view.scene.scale;
  const showIterates = document.getElementById('show-iterates').checked;
  const vertexGeometry = new THREE.SphereBufferGeometry(0.004 * scale, 10, 6);
  solutionList.textContent = '';
  answer.solutions.forEach((s, i) => {
    const colour = PATH_COLOURS[i % PATH_COLOURS.length];
    if (showIterates) {
      for (const it of s.iterates) {
        pathGroup.add(line(it.map(vec), colour, 0.22));
        ++view.iterateLines;
      }
    }
    const points = [vec(answer.from), ...s.vertices.map((v) => vec(v.position)), vec(answer.to)];
    const path = line(points, colour, 1);
    path.name = 'solution ' + (i + 1);
    pathGroup.add(path);
    // What was drawn, read back from the line's own buffer.
    const a = path.geometry.getAttribute('position');
    const drawn = [];
    for (let k = 0; k < a.count; ++k) drawn.push([a.getX(k), a.getY(k), a.getZ(k)]);
    view.paths.push(drawn);
    for (const v of s.vertices) {
      const dot = new THREE.Mesh(vertexGeometry.clone(),
                                 new THREE.MeshBasicMaterial({ color: EVENT_COLOURS[v.event] || 0xffffff }));
      dot.position.copy(vec(v.position));
      pathGroup.add(dot);
      const n = vec(v.normal).multiplyScalar(0.04 * scale);
      pathGroup.add(line([vec(v.position), vec(v.position).add(n)], 0x80ff80, 1));
    }
    const li = document.createElement('li');
    li.style.color = '#' + new THREE.Color(colour).getHexString();
    li.textContent = s.signature;
    const numbers = document.createElement('div');
    numbers.className = 'num';
    numbers.textContent = 'residual ' + fmt(s.residual) + ' (' + fmt(s.residual_relative) +
        ' of the scene), ' + s.iterations + ' iterations, ' + s.evaluations + ' traces, found ' +
        s.found + 'x';
    li.appendChild(numbers);
    solutionList.appendChild(li);
  });
  vertexGeometry.dispose();
  const st = answer.stats;
  setStatus(answer.solutions.length + ' solution' + (answer.solutions.length === 1 ? '' : 's') +
            ' from ' + st.seeds + ' seeds (' + st.failed + ' failed, ' + st.converged +
            ' converged) in ' + (1e3 * st.seconds).toFixed(1) + ' ms' +
            (st.timed_out ? ' - stopped at the time limit' : ''), false);
  view.stats = st;
  view.solutions = answer.solutions;
  view.solved = { from: answer.from, to: answer.to };
  draw();
}

// One request in flight; a move while it runs asks again when it is answered.
let dirty = false;
async function solve() {
  if (view.pending) {
    dirty = true;
    return;
  }
  view.pending = true;
  dirty = false;
  const body = {
    from: view.from, to: view.to,
    bounces: Number(document.getElementById('bounces').value),
    seeds: Number(document.getElementById('seeds').value),
    solver: document.getElementById('solver').value,
  };
  try {
    const response = await fetch('/api/solve', { method: 'POST', body: JSON.stringify(body),
                                                 headers: { 'Content-Type': 'application/json' } });
    const answer = await response.json();
    if (!response.ok) throw new Error(answer.error || response.statusText);
    showSolutions(answer);
    view.error = null;
  } catch (e) {
    view.error = String(e.message || e);
    setStatus('solve failed: ' + view.error, true);
  }
  ++view.solveCount;
  view.pending = false;
  if (dirty) solve();
}

// Dragging a handle: on the plane through it that faces the camera.
const raycaster = new THREE.Raycaster();
let dragging = null;
const dragPlane = new THREE.Plane();
const grabOffset = new THREE.Vector3();
function pointerRay(event) {
  const r = canvas.getBoundingClientRect();
  const ndc = new THREE.Vector2((event.clientX - r.left) / r.width * 2 - 1,
                                -((event.clientY - r.top) / r.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
}
canvas.addEventListener('pointerdown', (event) => {
  if (!view.ready || event.button !== 0) return;
  pointerRay(event);
  const hit = raycaster.intersectObjects([fromHandle, toHandle])[0];
  if (!hit) return;
  dragging = hit.object === fromHandle ? 'from' : 'to';
  controls.enabled = false;
  // On the horizontal plane through the handle (it keeps its height: a start point stays on the
  // floor), or with Shift, or when the camera looks along the horizon, on the plane facing the
  // camera.
  const facing = camera.getWorldDirection(new THREE.Vector3());
  const up = camera.up.clone().normalize();
  const normal = event.shiftKey || Math.abs(facing.dot(up)) < 0.15 ? facing : up;
  dragPlane.setFromNormalAndCoplanarPoint(normal, hit.object.position);
  // Where on the handle it was taken, so that it does not jump to the pointer.
  const grabbed = raycaster.ray.intersectPlane(dragPlane, new THREE.Vector3());
  grabOffset.copy(hit.object.position);
  if (grabbed) grabOffset.sub(grabbed);
  else grabOffset.set(0, 0, 0);
  try { canvas.setPointerCapture(event.pointerId); } catch (e) { /* moves still reach it */ }
  event.stopImmediatePropagation();
}, { capture: true });
canvas.addEventListener('pointermove', (event) => {
  if (!dragging) return;
  pointerRay(event);
  const p = raycaster.ray.intersectPlane(dragPlane, new THREE.Vector3());
  if (!p) return;
  setHandle(dragging, arr(p.add(grabOffset)));
  draw();
  solve();
});
canvas.addEventListener('pointerup', (event) => {
  if (!dragging) return;
  dragging = null;
  controls.enabled = true;
  try { canvas.releasePointerCapture(event.pointerId); } catch (e) { /* not captured */ }
  solve();
});

function parsePoint(text) {
  const v = text.split(',').map(Number);
  if (v.length !== 3 || !v.every(Number.isFinite)) return null;
  return v;
}
document.getElementById('controls').addEventListener('submit', (event) => {
  event.preventDefault();
  for (const which of ['from', 'to']) {
    const p = parsePoint(document.getElementById(which).value);
    if (!p) {
      setStatus(which + ': expected x, y, z', true);
      return;
    }
    setHandle(which, p);
  }
  solve();
});

async function start() {
  const response = await fetch('/api/scene');
  const s = await response.json();
  if (!response.ok) throw new Error(s.error || response.statusText);
  view.scene = s;
  document.getElementById('scene-name').textContent = s.name;
  const scale = s.scale;
  for (const o of s.objects) addObject(o, scale);
  for (const l of s.lights) addLight(l, scale);
  fromHandle = handle(0x40ff60, 0.007 * scale);
  toHandle = handle(0xffdd30, 0.007 * scale);
  const bmin = vec(s.bounds.min), bmax = vec(s.bounds.max);
  const centre = bmin.clone().add(bmax).multiplyScalar(0.5);
  if (s.camera) {
    camera.position.copy(vec(s.camera.eye));
    camera.up.copy(vec(s.camera.up));
    camera.fov = s.camera.fov;
    controls.target.copy(vec(s.camera.look_at));
  } else {
    camera.up.set(0, 0, 1);
    camera.position.copy(centre).add(new THREE.Vector3(0, -1.2 * scale, 0.6 * scale));
    controls.target.copy(centre);
  }
  camera.near = 1e-3 * scale;
  camera.far = 100 * scale;
  camera.updateProjectionMatrix();
  controls.update();
  sun.position.copy(camera.position).add(new THREE.Vector3(0, 0, scale));
  controls.addEventListener('change', draw);
  window.addEventListener('resize', draw);
  document.getElementById('bounces').value = s.defaults.bounces;
  document.getElementById('bounces').max = s.limits.max_bounces;
  document.getElementById('seeds').value = s.defaults.seeds;
  document.getElementById('seeds').max = s.limits.max_seeds;
  setHandle('from', s.defaults.from);
  setHandle('to', s.defaults.to);
  draw();
  view.ready = true;
  await solve();
}

start().catch((e) => {
  view.error = String(e.message || e);
  setStatus('cannot load the scene: ' + view.error, true);
});
