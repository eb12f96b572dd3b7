// The probefield viewer: the field's scene in 3-D (three.js, orbit controls) beside a table of its
// lights and the probe a field predicts at a marker the user drags over the stage. The document is
// written by src/view/scene_document.cpp and src/view/viewer_page.cpp; positions are world
// coordinates in the capture's units, +Z up. Probe images come from a grid of precomputed
// predictions (a static page) or from the server that served the page (`probefield serve`).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const doc = JSON.parse(document.getElementById('scene-data').textContent);
const v3 = (a) => new THREE.Vector3(a[0], a[1], a[2]);
const plane = { origin: v3(doc.plane.origin), normal: v3(doc.plane.normal), e1: v3(doc.plane.e1), e2: v3(doc.plane.e2) };
const stage = { u: doc.stage.u, v: doc.stage.v };
const stageSize = Math.max(stage.u[1] - stage.u[0], stage.v[1] - stage.v[0], 1e-6);
const view = doc.probe_view;
const state = { selected: -1, exposure: doc.exposure, u: 0, v: 0, h: 0, panoramaUpdates: 0 };

function fromPlane(u, v, h) {
  return plane.origin.clone().addScaledVector(plane.e1, u).addScaledVector(plane.e2, v).addScaledVector(plane.normal, h);
}
function toPlane(p) {
  const d = p.clone().sub(plane.origin);
  return { u: d.dot(plane.e1), v: d.dot(plane.e2), h: d.dot(plane.normal) };
}
function planeMatrix(origin) {
  return new THREE.Matrix4().makeBasis(plane.e1, plane.e2, plane.normal).setPosition(origin);
}
function base64Bytes(text) {
  const bin = atob(text);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; ++i) out[i] = bin.charCodeAt(i);
  return out;
}
// Shared-exponent RGB9E5 words, little-endian (src/indirect/mesh_texture.h's encoding).
function rgb9e5Words(text) {
  const b = base64Bytes(text);
  return new Uint32Array(b.buffer, b.byteOffset, b.length >> 2);
}
function decode9e5(w, out, k) {
  const s = Math.pow(2, (w >>> 27) - 15 - 9);
  out[k] = (w & 511) * s; out[k + 1] = ((w >>> 9) & 511) * s; out[k + 2] = ((w >>> 18) & 511) * s;
}
function srgb8(x) {
  x = Math.min(Math.max(x, 0), 1);
  return Math.round((x <= 0.0031308 ? 12.92 * x : 1.055 * Math.pow(x, 1 / 2.4) - 0.055) * 255);
}

// ---- renderer, camera, controls ----
const container = document.getElementById('view3d');
const canvas = document.getElementById('scene');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x1b1d22);
const lightHeights = doc.lights.map((l) => l.height);
const sceneSize = Math.max(stageSize, ...lightHeights.map((h) => 1.5 * h));
const camera = new THREE.PerspectiveCamera(45, 1, sceneSize * 1e-3, sceneSize * 50);
camera.up.copy(plane.normal);
const target = fromPlane(0.5 * (stage.u[0] + stage.u[1]), 0.5 * (stage.v[0] + stage.v[1]), 0.3 * Math.max(0, ...lightHeights));
camera.position.copy(target).addScaledVector(plane.e1, 0.9 * sceneSize).addScaledVector(plane.e2, -1.6 * sceneSize)
  .addScaledVector(plane.normal, 0.9 * sceneSize);
const controls = new OrbitControls(camera, canvas);
controls.target.copy(target);
controls.update();

let renderQueued = false;
function render() {
  if (renderQueued) return;
  renderQueued = true;
  requestAnimationFrame(() => { renderQueued = false; renderer.render(scene, camera); });
}
controls.addEventListener('change', render);
function resize() {
  const w = container.clientWidth, h = container.clientHeight;
  renderer.setSize(w, h, false);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
  render();
}
window.addEventListener('resize', resize);

// ---- capture plane, stage, probes ----
const groups = {};
function group(name) { groups[name] = new THREE.Group(); scene.add(groups[name]); return groups[name]; }
{
  const g = group('plane');
  const uc = 0.5 * (stage.u[0] + stage.u[1]), vc = 0.5 * (stage.v[0] + stage.v[1]);
  const quad = new THREE.Mesh(new THREE.PlaneGeometry(3 * stageSize, 3 * stageSize),
    new THREE.MeshBasicMaterial({ color: 0x6f8fb8, transparent: true, opacity: 0.22, side: THREE.DoubleSide, depthWrite: false }));
  quad.applyMatrix4(planeMatrix(fromPlane(uc, vc, 0)));
  g.add(quad);
  const grid = new THREE.GridHelper(3 * stageSize, 12, 0x8aa0c0, 0x51627a);
  grid.rotation.x = Math.PI / 2;  // GridHelper lies in its XZ plane; the capture plane's frame is e1, e2
  const holder = new THREE.Group();
  holder.add(grid);
  holder.applyMatrix4(planeMatrix(fromPlane(uc, vc, 0)));
  g.add(holder);
  const corners = [[stage.u[0], stage.v[0]], [stage.u[1], stage.v[0]], [stage.u[1], stage.v[1]], [stage.u[0], stage.v[1]]]
    .map(([u, v]) => fromPlane(u, v, 0));
  g.add(new THREE.LineLoop(new THREE.BufferGeometry().setFromPoints(corners), new THREE.LineBasicMaterial({ color: 0xffffff })));
}
function probeMarkers(list, geometry, color, name) {
  const g = group(name);
  if (!list.length) return;
  const mesh = new THREE.InstancedMesh(geometry, new THREE.MeshBasicMaterial({ color }), list.length);
  const m = new THREE.Matrix4();
  list.forEach((p, i) => mesh.setMatrixAt(i, m.makeTranslation(p.position[0], p.position[1], p.position[2])));
  g.add(mesh);
}
probeMarkers(doc.probes, new THREE.SphereGeometry(0.012 * stageSize, 10, 6), 0x3d8bff, 'probes');
probeMarkers(doc.heldout, new THREE.OctahedronGeometry(0.02 * stageSize), 0xff8c1a, 'heldout');

// ---- lights: extent polygon (or a disc of the hull area facing the capture plane), normal, samples ----
const lums = doc.lights.map((l) => l.luminance);
const maxLum = Math.max(1e-30, ...lums), minLum = Math.max(1e-30, Math.min(maxLum, ...lums));
// Colour by power: an inferno-like ramp over log power, from the weakest light (deep red) to the
// strongest (pale yellow); a span under a decade is widened to one so similar lights look similar.
const RAMP = [[0.47, 0.11, 0.43], [0.80, 0.26, 0.30], [0.97, 0.55, 0.04], [0.99, 0.83, 0.25], [0.99, 1.0, 0.75]];
function powerColour(l) {
  const span = Math.max(1, Math.log10(maxLum / minLum));
  const t = Math.min(1, Math.max(0, 1 + Math.log10(Math.max(l.luminance, 1e-30) / maxLum) / span)) * (RAMP.length - 1);
  const i = Math.min(Math.floor(t), RAMP.length - 2), f = t - i;
  return new THREE.Color(...RAMP[i].map((a, k) => a + f * (RAMP[i + 1][k] - a)));
}
const lightObjects = [];
const pickables = [];
doc.lights.forEach((l, i) => {
  const g = group('light' + i);
  const colour = powerColour(l);
  const centre = v3(l.position);
  let outline;
  let geometry;
  const shape = Array.isArray(l.extent) && l.extent.length >= 3 ? 'extent' : 'disc';
  if (shape === 'extent') {
    const pts = l.extent.map(v3);
    const pos = [];
    for (let k = 1; k + 1 < pts.length; ++k) pos.push(...pts[0].toArray(), ...pts[k].toArray(), ...pts[k + 1].toArray());
    geometry = new THREE.BufferGeometry().setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
    outline = pts;
  } else {
    const r = Math.max(Math.sqrt(Math.max(l.hull_area, 0) / Math.PI), 0.01 * stageSize);
    geometry = new THREE.CircleGeometry(r, 40);
    geometry.applyMatrix4(planeMatrix(centre));
    outline = [];
    for (let k = 0; k < 40; ++k) {
      const a = 2 * Math.PI * k / 40;
      outline.push(centre.clone().addScaledVector(plane.e1, r * Math.cos(a)).addScaledVector(plane.e2, r * Math.sin(a)));
    }
  }
  const material = new THREE.MeshBasicMaterial({ color: colour, side: THREE.DoubleSide, transparent: true, opacity: 0.85 });
  const poly = new THREE.Mesh(geometry, material);
  const edge = new THREE.LineLoop(new THREE.BufferGeometry().setFromPoints(outline), new THREE.LineBasicMaterial({ color: colour }));
  // Size by power: a bead at the centre whose radius grows with the square root of the power share.
  const bead = new THREE.Mesh(new THREE.SphereGeometry(0.012 * stageSize * (1 + 2 * Math.sqrt(l.luminance / maxLum)), 16, 10),
    new THREE.MeshBasicMaterial({ color: colour }));
  bead.position.copy(centre);
  // The arrow shows the side the light shines on: a given normal is turned toward the stage (its sign
  // convention does not matter to the picture); without one, the light faces the capture plane.
  let n = Array.isArray(l.normal) ? v3(l.normal).normalize() : plane.normal.clone().negate();
  if (n.dot(fromPlane(0, 0, 0).sub(centre)) < 0) n.negate();
  const arrow = new THREE.ArrowHelper(n, centre, 0.35 * stageSize, colour.getHex(), 0.08 * stageSize, 0.04 * stageSize);
  const samples = new THREE.Points(new THREE.BufferGeometry().setFromPoints((l.samples || []).map(v3)),
    new THREE.PointsMaterial({ color: 0xffffff, size: 2, sizeAttenuation: false }));
  samples.visible = false;
  g.add(poly, edge, bead, arrow, samples);
  poly.userData.light = bead.userData.light = i;
  pickables.push(poly, bead);
  lightObjects.push({ colour, material, edge, bead, samples, centre, shape, normal: n });
});

// ---- the bounding mesh, its HDR texture tone-mapped in the shader (exposure uniform) ----
let meshMaterial = null;
if (doc.mesh) {
  const m = doc.mesh, t = m.texture;
  const words = rgb9e5Words(t.rgb9e5);
  const rgb = new Float32Array(3);
  const half = new Uint16Array(t.width * t.height * 4);
  for (let i = 0; i < words.length; ++i) {
    decode9e5(words[i], rgb, 0);
    for (let k = 0; k < 3; ++k) half[4 * i + k] = THREE.DataUtils.toHalfFloat(rgb[k]);
    half[4 * i + 3] = THREE.DataUtils.toHalfFloat(1);
  }
  const tex = new THREE.DataTexture(half, t.width, t.height, THREE.RGBAFormat, THREE.HalfFloatType);
  tex.wrapS = THREE.RepeatWrapping;
  tex.magFilter = tex.minFilter = THREE.LinearFilter;
  tex.needsUpdate = true;
  // The texture is an equirect image around the mesh centre (row 0 = +Z, centre column = +X, the
  // project's convention): the fragment looks it up by its direction from the centre, so triangles
  // across the seam need no UVs.
  meshMaterial = new THREE.ShaderMaterial({
    uniforms: { tex: { value: tex }, centre: { value: v3(m.centre) }, scale: { value: Math.pow(2, state.exposure) } },
    vertexShader: 'varying vec3 vWorld;\nvoid main() { vec4 w = modelMatrix * vec4(position, 1.0); vWorld = w.xyz;\n' +
      '  gl_Position = projectionMatrix * viewMatrix * w; }',
    fragmentShader: 'uniform sampler2D tex; uniform vec3 centre; uniform float scale; varying vec3 vWorld;\n' +
      'float srgb(float x) { x = clamp(x, 0.0, 1.0); return x <= 0.0031308 ? 12.92 * x : 1.055 * pow(x, 1.0 / 2.4) - 0.055; }\n' +
      'void main() { vec3 d = normalize(vWorld - centre); float th = acos(clamp(d.z, -1.0, 1.0)); float ph = atan(d.y, d.x);\n' +
      '  vec3 c = texture2D(tex, vec2(0.5 * (1.0 - ph / 3.14159265), th / 3.14159265)).rgb * scale;\n' +
      '  gl_FragColor = vec4(srgb(c.r), srgb(c.g), srgb(c.b), 1.0); }',
    side: THREE.BackSide,  // seen from outside, the near walls drop away and the room's inside shows
  });
  const geo = new THREE.BufferGeometry();
  geo.setAttribute('position', new THREE.Float32BufferAttribute(m.vertices, 3));
  geo.setIndex(m.triangles);
  group('mesh').add(new THREE.Mesh(geo, meshMaterial));
}

// ---- occluders (issue [8]): drawn whenever the document lists them ----
{
  const g = group('occluders');
  for (const o of doc.occluders || []) {
    const geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.Float32BufferAttribute(o.vertices, 3));
    geo.setIndex(o.triangles);
    g.add(new THREE.Mesh(geo, new THREE.MeshBasicMaterial({ color: 0x9a9a9a, transparent: true, opacity: 0.6, side: THREE.DoubleSide })));
    g.add(new THREE.LineSegments(new THREE.WireframeGeometry(geo), new THREE.LineBasicMaterial({ color: 0xdddddd })));
  }
}

// ---- the light table and selection ----
const tbody = document.querySelector('#lights-table tbody');
doc.lights.forEach((l, i) => {
  const tr = document.createElement('tr');
  tr.dataset.light = i;
  const share = 100 * l.luminance / doc.lights.reduce((s, x) => s + x.luminance, 0);
  const cells = [`<span class="swatch" style="background:#${lightObjects[i].colour.getHexString()}"></span> ${i}`,
    l.position.map((x) => x.toFixed(0)).join(', '), l.height.toFixed(0), l.hull_area.toPrecision(3),
    l.power.map((x) => x.toPrecision(3)).join(', '), share.toFixed(1) + '%', l.rays, l.points, l.probes,
    Array.isArray(l.normal) ? l.normal.map((x) => x.toFixed(2)).join(', ') : '&mdash;'];
  tr.innerHTML = cells.map((c) => `<td>${c}</td>`).join('');
  tr.addEventListener('click', () => select(i));
  tbody.appendChild(tr);
});
function select(i) {
  state.selected = i;
  lightObjects.forEach((o, k) => {
    const on = k === i;
    o.edge.material.color.set(on ? 0xffffff : o.colour);
    o.material.color.set(on ? new THREE.Color(o.colour).lerp(new THREE.Color(1, 1, 1), 0.5) : o.colour);
    o.bead.scale.setScalar(on ? 1.8 : 1);
    o.samples.visible = on || document.getElementById('show-samples').checked;
  });
  for (const tr of tbody.querySelectorAll('tr')) tr.classList.toggle('selected', Number(tr.dataset.light) === i);
  const row = tbody.querySelector('tr.selected');
  if (row) row.scrollIntoView({ block: 'nearest' });
  render();
}

// ---- the probe marker ----
const marker = new THREE.Mesh(new THREE.SphereGeometry(0.03 * stageSize, 24, 16), new THREE.MeshBasicMaterial({ color: 0xff3df2 }));
const stem = new THREE.Line(new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), new THREE.Vector3()]),
  new THREE.LineBasicMaterial({ color: 0xff3df2 }));
scene.add(marker, stem);
const heightSlider = document.getElementById('height');
heightSlider.min = view.h[0];
heightSlider.max = view.h[1];
heightSlider.step = (view.h[1] - view.h[0]) / 200 || 1;
function clamp(x, lo, hi) { return Math.min(Math.max(x, lo), hi); }
function placeMarker(u, v, h) {
  state.u = clamp(u, view.u[0], view.u[1]);
  state.v = clamp(v, view.v[0], view.v[1]);
  state.h = clamp(h, view.h[0], view.h[1]);
  marker.position.copy(fromPlane(state.u, state.v, state.h));
  stem.geometry.setFromPoints([fromPlane(state.u, state.v, 0), marker.position]);
  heightSlider.value = state.h;
  const p = marker.position;
  document.getElementById('probe-info').textContent =
    `at (${p.x.toFixed(1)}, ${p.y.toFixed(1)}, ${p.z.toFixed(1)}) ${doc.units}, ${state.h.toFixed(1)} above the capture plane`;
  render();
  updatePanorama();
}
heightSlider.addEventListener('input', () => placeMarker(state.u, state.v, Number(heightSlider.value)));

const raycaster = new THREE.Raycaster();
function pointerRay(e) {
  const r = canvas.getBoundingClientRect();
  raycaster.setFromCamera(new THREE.Vector2(((e.clientX - r.left) / r.width) * 2 - 1, -((e.clientY - r.top) / r.height) * 2 + 1), camera);
  return raycaster;
}
let drag = null, down = null;
// Capture phase: this runs before OrbitControls' own listener, which stays off while the marker moves.
canvas.addEventListener('pointerdown', (e) => {
  down = { x: e.clientX, y: e.clientY };
  if (pointerRay(e).intersectObject(marker).length) {
    drag = new THREE.Plane().setFromNormalAndCoplanarPoint(plane.normal, marker.position);
    controls.enabled = false;
    canvas.setPointerCapture(e.pointerId);
  }
}, true);
canvas.addEventListener('pointermove', (e) => {
  if (!drag) return;
  const hit = pointerRay(e).ray.intersectPlane(drag, new THREE.Vector3());
  if (hit) { const q = toPlane(hit); placeMarker(q.u, q.v, state.h); }
});
canvas.addEventListener('pointerup', (e) => {
  const moved = down ? Math.hypot(e.clientX - down.x, e.clientY - down.y) : 0;
  if (drag) { drag = null; controls.enabled = true; return; }
  if (moved < 4) {
    // Of the lights under the pointer, the one whose centre is nearest to it on screen: a click on a
    // light's bead selects that light even where another's disc lies in front of it.
    let best = -1, bestDist = Infinity;
    for (const hit of pointerRay(e).intersectObjects(pickables)) {
      const i = hit.object.userData.light, c = screenOf(lightObjects[i].centre);
      const dist = Math.hypot(c.x - e.clientX, c.y - e.clientY);
      if (dist < bestDist) best = i, bestDist = dist;
    }
    if (best >= 0) select(best);
  }
});

// ---- what a probe would see ----
const pano = document.getElementById('panorama');
const pctx = pano.getContext('2d', { willReadFrequently: true });  // tests and users read it back
pano.width = view.width;
pano.height = view.height;
let grid = null;
if (view.mode === 'grid') {
  grid = { words: rgb9e5Words(view.grid.rgb9e5), px: view.width * view.height };
  if (grid.words.length !== grid.px * view.grid.nu * view.grid.nv * view.grid.nh) console.error('viewer: probe grid size mismatch');
}
function axis(x, range, n) {
  if (n < 2 || range[1] <= range[0]) return [0, 0, 0];
  const f = clamp((x - range[0]) / (range[1] - range[0]), 0, 1) * (n - 1);
  const i = Math.min(Math.floor(f), n - 2);
  return [i, i + 1, f - i];
}
// Trilinear in linear radiance between the eight grid nodes around the marker, then tone-mapped.
function gridPanorama() {
  const g = view.grid, [u0, u1, fu] = axis(state.u, g.u, g.nu), [v0, v1, fv] = axis(state.v, g.v, g.nv);
  const [h0, h1, fh] = axis(state.h, g.h, g.nh);
  const nodes = [];
  for (const [iu, wu] of [[u0, 1 - fu], [u1, fu]]) for (const [iv, wv] of [[v0, 1 - fv], [v1, fv]])
    for (const [ih, wh] of [[h0, 1 - fh], [h1, fh]]) {
      const w = wu * wv * wh;
      if (w > 0) nodes.push([((ih * g.nv + iv) * g.nu + iu) * grid.px, w]);
    }
  const scale = Math.pow(2, state.exposure), img = pctx.createImageData(view.width, view.height);
  const acc = new Float32Array(3), c = new Float32Array(3);
  for (let i = 0; i < grid.px; ++i) {
    acc[0] = acc[1] = acc[2] = 0;
    for (const [base, w] of nodes) {
      decode9e5(grid.words[base + i], c, 0);
      acc[0] += w * c[0]; acc[1] += w * c[1]; acc[2] += w * c[2];
    }
    img.data[4 * i] = srgb8(acc[0] * scale); img.data[4 * i + 1] = srgb8(acc[1] * scale);
    img.data[4 * i + 2] = srgb8(acc[2] * scale); img.data[4 * i + 3] = 255;
  }
  pctx.putImageData(img, 0, 0);
  panoramaDone();
}
let inFlight = false, again = false;
// Live: one request at a time; moves during a request ask once more for the latest position.
async function livePanorama() {
  if (inFlight) { again = true; return; }
  inFlight = true;
  try {
    do {
      again = false;
      const p = marker.position;
      const q = `/probe?x=${p.x}&y=${p.y}&z=${p.z}&w=${view.width}&exposure=${state.exposure}`;
      const r = await fetch(q);
      if (!r.ok) { console.error('viewer: ' + q + ': ' + (await r.text())); break; }
      const bmp = await createImageBitmap(await r.blob());
      pctx.drawImage(bmp, 0, 0, view.width, view.height);
      panoramaDone();
    } while (again);
  } finally { inFlight = false; }
}
function panoramaDone() {
  state.panoramaUpdates += 1;
  pano.dataset.updates = state.panoramaUpdates;
}
function updatePanorama() { if (view.mode === 'grid') gridPanorama(); else livePanorama(); }

// ---- controls in the side bar ----
const exposure = document.getElementById('exposure');
exposure.value = state.exposure;
const exposureText = document.getElementById('exposure-value');
function setExposure(e) {
  state.exposure = e;
  exposureText.textContent = e.toFixed(1);
  if (meshMaterial) meshMaterial.uniforms.scale.value = Math.pow(2, e);
  render();
  updatePanorama();
}
exposure.addEventListener('input', () => setExposure(Number(exposure.value)));
for (const [id, names] of [['show-mesh', ['mesh']], ['show-plane', ['plane']], ['show-probes', ['probes', 'heldout']],
  ['show-occluders', ['occluders']]]) {
  const box = document.getElementById(id);
  box.addEventListener('change', () => { names.forEach((n) => { if (groups[n]) groups[n].visible = box.checked; }); render(); });
}
document.getElementById('show-samples').addEventListener('change', () => select(state.selected));

// ---- for scripts and tests: where things are on screen, what is selected ----
function screenOf(p) {
  const r = canvas.getBoundingClientRect(), s = p.clone().project(camera);
  return { x: r.left + (s.x + 1) / 2 * r.width, y: r.top + (1 - s.y) / 2 * r.height };
}
window.probefieldViewer = {
  selectedLight: () => state.selected,
  select,
  lightScreenPosition: (i) => screenOf(lightObjects[i].centre),
  lightShapes: () => lightObjects.map((o) => ({ shape: o.shape, normal: o.normal.toArray() })),
  markerScreenPosition: () => screenOf(marker.position),
  marker: () => ({ x: marker.position.x, y: marker.position.y, z: marker.position.z, u: state.u, v: state.v, h: state.h }),
  placeMarker,
  mode: view.mode,
};

resize();
setExposure(state.exposure);
placeMarker(0.5 * (view.u[0] + view.u[1]), 0.5 * (view.v[0] + view.v[1]), view.h[0] + 0.25 * (view.h[1] - view.h[0]));
requestAnimationFrame(() => { renderer.render(scene, camera); document.body.dataset.viewer = 'ready'; });
