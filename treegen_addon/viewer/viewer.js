// The `treegen view` page: plays an exported TreeGen tree with three.js - its skeletal
// clips (AnimationMixer: Wind, or Calm / Breeze / Storm / Grow, cross-faded) or the shader
// wind from the vertex data (TEXCOORD_1..3; docs/export.md, "Shader wind (vertex data)",
// whose three.js snippet this is),
// an orbit camera, a ground, and a switch between the levels of detail Tree_LOD0...
// With config.check (treegen view --check DIR) it also runs its self-checks and posts them,
// with a screenshot per case, to /report (tests/cli/test_viewer.py reads them).
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const statusBox = document.getElementById('status');
const say = (text, error = false) => {
  statusBox.textContent = text;
  statusBox.className = error ? 'error' : '';
};

// --- shader wind: the docs/export.md snippet, with uWind (0 off, 1 on) as the switch ----
const uniforms = { uTime: { value: 0 }, uWind: { value: 0 } };

function patchWind(material, onCompile) {
  material.onBeforeCompile = (shader) => {
    shader.uniforms.uTime = uniforms.uTime;       // update uniforms.uTime.value each frame
    shader.uniforms.uWind = uniforms.uWind;       // 0: no shader wind, 1: full
    shader.vertexShader = shader.vertexShader
      .replace('#include <common>', `#include <common>
        attribute vec2 uv1, uv2, uv3; uniform float uTime; uniform float uWind;`)
      .replace('#include <begin_vertex>', `#include <begin_vertex>
        vec3 dir = vec3(0.0, 0.0, -1.0);
        float phase = 6.2831 * uv2.y;
        vec3 sway = vec3(0.0);
        sway.xz += dir.xz * uv1.x * uv1.x * 0.4 * (0.75 + 0.25 * sin(uTime * 0.6));
        sway += dir * uv3.x * 0.15 * sin(uTime * 1.7 + phase);
        sway += objectNormal * uv2.x * 0.03 * sin(uTime * 9.0 + phase);
        transformed += uWind * sway;`);
    if (onCompile) onCompile(material);
  };
  material.customProgramCacheKey = () => 'treegen-shader-wind';
  material.needsUpdate = true;
}

// The same offset on the CPU (for the checks): vertex i of a geometry at time t.
function windOffset(geometry, i, t, out) {
  const { uv1, uv2, uv3, normal } = geometry.attributes;
  const phase = 6.2831 * uv2.getY(i);
  const u = uv1.getX(i);
  out.set(0, 0, 0);
  out.z -= u * u * 0.4 * (0.75 + 0.25 * Math.sin(t * 0.6));
  out.z -= uv3.getX(i) * 0.15 * Math.sin(t * 1.7 + phase);
  const f = uv2.getX(i) * 0.03 * Math.sin(t * 9.0 + phase);
  out.x += normal.getX(i) * f; out.y += normal.getY(i) * f; out.z += normal.getZ(i) * f;
  return out;
}

// --- scene ------------------------------------------------------------------------------
const config = await (await fetch('config.json')).json();
document.title = `${config.name} - TreeGen viewer`;
document.getElementById('title').textContent = config.name;

const canvas = document.getElementById('view');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true,
                                           preserveDrawingBuffer: config.check });
renderer.setPixelRatio(config.check ? 1 : window.devicePixelRatio);
renderer.setSize(window.innerWidth, window.innerHeight, false);
const BACKGROUND = new THREE.Color(0x9fb4c8);
const scene = new THREE.Scene();
scene.background = BACKGROUND;
scene.add(new THREE.HemisphereLight(0xdde8ff, 0x4a3f2a, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 2.4);
sun.position.set(3, 6, 4);
scene.add(sun);

const camera = new THREE.PerspectiveCamera(35, window.innerWidth / window.innerHeight,
                                           0.05, 1000);
const controls = new OrbitControls(camera, canvas);
controls.enableDamping = true;
window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight, false);
});

// MSFT_lod (formats/gltf_lod.py): the lighter levels hang on Tree_LOD0 as the extension's
// node ids, outside the scene, so a plain GLTFLoader (three.js ignores MSFT_lod) loads LOD0
// alone. This plugin loads them too, as LOD0's siblings, for the level switch below.
class MsftLodLevels {
  constructor(parser) { this.parser = parser; this.name = 'MSFT_lod'; }

  async afterRoot(result) {
    const nodes = this.parser.json.nodes || [];
    for (let i = 0; i < nodes.length; i++) {
      const ids = nodes[i].extensions?.MSFT_lod?.ids;
      if (!ids) continue;
      const top = await this.parser.getDependency('node', i);
      for (const id of ids) {
        (top.parent || result.scene).add(await this.parser.getDependency('node', id));
      }
    }
  }
}

// What a viewer without MSFT_lod shows: the levels (objects named Tree_LOD<n>) a plain
// GLTFLoader puts in the scene (for the checks).
async function plainLevelNames(url) {
  const plain = await new GLTFLoader().loadAsync(url);
  const names = [];
  plain.scene.traverse((o) => { if (/^Tree_LOD\d+$/.test(o.name)) names.push(o.name); });
  return names.sort();
}

let gltf;
try {
  gltf = await new GLTFLoader().register((parser) => new MsftLodLevels(parser))
    .loadAsync(config.model);
} catch (err) {
  say(`could not load ${config.name}: ${err.message || err}`, true);
  if (config.check) await postReport({ loaded: false, errors: [`load: ${err.message || err}`] });
  throw err;
}
const tree = gltf.scene;
scene.add(tree);

// Levels of detail: the outermost objects named Tree_LOD<n> (a single mesh without LODs
// is level "all").
const levels = [];
tree.traverse((o) => {
  const m = /^Tree_LOD(\d+)$/.exec(o.name);
  if (m && !levels.some((l) => isAncestor(l.object, o))) levels.push({ object: o, n: +m[1] });
});
levels.sort((a, b) => a.n - b.n);
if (!levels.length) levels.push({ object: tree, n: 0, all: true });
function isAncestor(a, o) {
  for (let p = o.parent; p; p = p.parent) if (p === a) return true;
  return false;
}
for (const level of levels) {
  level.meshes = [];
  level.object.traverse((o) => { if (o.isMesh) level.meshes.push(o); });
  level.impostor = level.meshes.some((m) => m.material.name === 'Impostor');
  level.label = level.all ? 'all' : `LOD${level.n}${level.impostor ? ' (impostor)' : ''}`;
}

// Materials: meshes with the wind data (uv1..uv3) get the shader wind; no vertex-colour
// tint. Leaves keep GLTFLoader's alphaTest (alphaMode MASK) and DoubleSide.
const patched = new Set();
const compiled = new Set();
let windData = false;
tree.traverse((o) => {
  if (!o.isMesh) return;
  const g = o.geometry.attributes;
  for (const mat of [].concat(o.material)) {
    mat.vertexColors = false;
    if (g.uv1 && g.uv2 && g.uv3 && !patched.has(mat)) {
      patchWind(mat, (m) => compiled.add(m.name));
      patched.add(mat);
    }
  }
  if (g.uv1 && g.uv2 && g.uv3) windData = true;
});

// Clips: every animation of the file (Wind for a tree with today's one loop; Calm,
// Breeze, Storm, Grow for a tree with several: docs/export.md). Choosing one cross-fades
// to it (AnimationAction.crossFadeTo); the wind clips loop, Grow plays once and holds.
const mixer = new THREE.AnimationMixer(tree);
const clips = gltf.animations.slice();
const actions = new Map(clips.map((c) => [c.name, mixer.clipAction(c)]));
const FADE_SECONDS = 1.5;
for (const [name, a] of actions) {
  if (name === 'Grow') { a.setLoop(THREE.LoopOnce, 1); a.clampWhenFinished = true; }
}
// The clip the checks below look at first: Wind, else the first of the file.
const clip = THREE.AnimationClip.findByName(clips, 'Wind') || clips[0] || null;
let action = clip ? actions.get(clip.name) : null;

// Switch the playing clip to ``name``, fading over ``seconds`` (0: at once), the new clip
// from ``from`` seconds into it.
function playClip(name, seconds = FADE_SECONDS, from = 0) {
  const next = actions.get(name);
  if (!next || next === action) return;
  next.reset();
  next.time = from;
  next.enabled = true;
  next.setEffectiveWeight(1);
  next.play();
  if (action && seconds > 0 && action.isRunning()) action.crossFadeTo(next, seconds, false);
  else if (action) action.stop();
  action = next;
  for (const input of document.querySelectorAll('input[name=clip]')) {
    input.checked = input.value === name;
  }
}

// Ground and camera, from the first level's bounds.
const box = new THREE.Box3().setFromObject(levels[0].object, true);
const size = box.getSize(new THREE.Vector3());
const centre = box.getCenter(new THREE.Vector3());
const height = Math.max(size.y, 1e-3);
const ground = new THREE.Mesh(new THREE.CircleGeometry(Math.max(size.x, size.z, height) * 3, 64),
                              new THREE.MeshStandardMaterial({ color: 0x6b7a4f, roughness: 1 }));
ground.rotation.x = -Math.PI / 2;
ground.position.y = box.min.y;
scene.add(ground);
const home = () => {
  const d = 1.15 * height / Math.tan(THREE.MathUtils.degToRad(camera.fov) / 2) / 2;
  camera.position.set(centre.x + d * 0.94, box.min.y + height * 0.62, centre.z + d * 0.34);
  controls.target.copy(centre);
  controls.update();
};
home();

// --- controls -----------------------------------------------------------------------------
let mode = 'skeletal';
function setMode(next) {
  mode = (next === 'skeletal' && !action) || (next === 'shader' && !windData) ? 'still' : next;
  if (action) {
    if (mode === 'skeletal') action.play(); else action.stop();   // stop: the rest pose
  }
  uniforms.uWind.value = mode === 'shader' ? 1 : 0;
  for (const input of document.querySelectorAll('input[name=wind]')) {
    input.checked = input.value === mode;
  }
}
for (const input of document.querySelectorAll('input[name=wind]')) {
  input.disabled = (input.value === 'skeletal' && !action) ||
                   (input.value === 'shader' && !windData);
  input.addEventListener('change', () => setMode(input.value));
}

const clipBox = document.getElementById('clips');
for (const c of clips) {
  const label = document.createElement('label');
  label.innerHTML = `<input type="radio" name="clip"> ${c.name} (${c.duration.toFixed(1)} s)`;
  const input = label.querySelector('input');
  input.value = c.name;
  input.checked = c === clip;
  input.addEventListener('change', () => { setMode('skeletal'); playClip(c.name); });
  clipBox.append(label, document.createElement('br'));
}
if (!clips.length) clipBox.hidden = true;

let shown = 0;
function setLevel(k) {
  shown = k;
  levels.forEach((level, i) => { level.object.visible = i === k; });
  document.querySelectorAll('input[name=lod]').forEach((input, i) => { input.checked = i === k; });
}
const lodBox = document.getElementById('lod');
levels.forEach((level, i) => {
  const label = document.createElement('label');
  label.innerHTML = `<input type="radio" name="lod" value="${i}"> ${level.label}`;
  label.querySelector('input').addEventListener('change', () => setLevel(i));
  lodBox.append(label, document.createElement('br'));
});
setLevel(0);
setMode('skeletal');

const bones = [];
tree.traverse((o) => {
  if (o.isSkinnedMesh) for (const b of o.skeleton.bones) if (!bones.includes(b)) bones.push(b);
});
say(`${bones.length} bones, ${levels.length} level(s)` +
    (clips.length ? `, clips ${clips.map((c) => `${c.name} ${c.duration.toFixed(2)} s`).join(', ')}`
                  : ', no clip') +
    (windData ? ', shader-wind data' : ', no shader-wind data'));

// --- self-checks (--check) ----------------------------------------------------------------
async function postReport(report) {
  const response = await fetch('report', { method: 'POST', body: JSON.stringify(report),
                                           headers: { 'Content-Type': 'application/json' } });
  if (!response.ok) console.error(`report not taken: ${response.status}`);
}

function pixels() {
  renderer.render(scene, camera);
  const gl = renderer.getContext();
  const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
  const data = new Uint8Array(w * h * 4);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, data);
  return { w, h, data };
}

// Pixels where two frames differ, and the rows (top = 0) they span.
function differ(a, b, threshold = 12) {
  const mask = new Uint8Array(a.w * a.h);
  let count = 0, top = a.h, bottom = -1;
  for (let i = 0; i < mask.length; i++) {
    const j = 4 * i;
    if (Math.abs(a.data[j] - b.data[j]) > threshold ||
        Math.abs(a.data[j + 1] - b.data[j + 1]) > threshold ||
        Math.abs(a.data[j + 2] - b.data[j + 2]) > threshold) {
      mask[i] = 1; count++;
      const row = a.h - 1 - Math.floor(i / a.w);      // readPixels starts at the bottom
      top = Math.min(top, row); bottom = Math.max(bottom, row);
    }
  }
  return { mask, count, top, bottom, w: a.w, h: a.h };
}
const countRows = (d, from, to) => {
  let n = 0;
  for (let row = Math.max(from, 0); row <= Math.min(to, d.h - 1); row++) {
    const base = (d.h - 1 - row) * d.w;
    for (let x = 0; x < d.w; x++) n += d.mask[base + x];
  }
  return n;
};

const shot = () => canvas.toDataURL('image/png');
const poseOf = () => bones.map((b) => b.quaternion.clone());
// The rotation angle between two unit quaternions from their chord (acos of the dot
// product, as Quaternion.angleTo, turns a float32 rounding into 1e-3 rad).
function angleBetween(a, b) {
  const s = a.dot(b) < 0 ? -1 : 1;
  const chord = Math.hypot(a.x - s * b.x, a.y - s * b.y, a.z - s * b.z, a.w - s * b.w);
  return 4 * Math.asin(Math.min(1, chord / 2));
}
const maxAngle = (p, q) => p.reduce((m, a, i) => Math.max(m, angleBetween(a, q[i])), 0);

function restPose() {
  if (action) action.stop();
  for (const o of levels.flatMap((l) => l.meshes)) if (o.isSkinnedMesh) o.skeleton.pose();
  tree.updateMatrixWorld(true);
}

// The tips of the crown: the 5% of bones farthest from the root at rest (at least 3).
function crownBones() {
  restPose();
  const root = new THREE.Vector3(centre.x, box.min.y, centre.z);
  const at = bones.map((b) => b.getWorldPosition(new THREE.Vector3()).distanceTo(root));
  const order = bones.map((b, i) => i).sort((i, j) => at[j] - at[i]);
  return order.slice(0, Math.max(3, Math.floor(bones.length / 20))).map((i) => bones[i]);
}
const positions = (list) => {
  tree.updateMatrixWorld(true);
  return list.map((b) => b.getWorldPosition(new THREE.Vector3()));
};
const largestStep = (a, b) => a.reduce((m, p, i) => Math.max(m, p.distanceTo(b[i])), 0);

function clipChecks() {
  const out = [];
  for (const c of clips) {
    for (const a of actions.values()) a.stop();
    restPose();
    const a = actions.get(c.name);
    a.reset().play();
    mixer.setTime(0);
    const quat0 = poseOf(), scale0 = bones.map((b) => b.scale.x);
    let angle = 0, scale = 0;
    for (let k = 1; k <= 12; k++) {
      mixer.setTime(c.duration * k / 12.5);
      angle = Math.max(angle, maxAngle(quat0, poseOf()));
      scale = Math.max(scale, ...bones.map((b, i) => Math.abs(b.scale.x - scale0[i])));
    }
    const paths = [...new Set(c.tracks.map((t) => t.name.split('.').pop()))].sort();
    out.push({ name: c.name, duration: c.duration, tracks: c.tracks.length, paths,
               max_angle: angle, max_scale_change: scale });
    a.stop();
  }
  return out;
}

function crossFadeCheck() {
  const crown = crownBones();
  const dt = 1 / 60;
  const calm = actions.get('Calm'), storm = actions.get('Storm');
  // A frame's motion: the largest step of the crown tips while each clip plays alone.
  let frameMotion = 0;
  for (const a of [calm, storm]) {
    for (const b of actions.values()) b.stop();
    a.reset().play();
    mixer.setTime(0);
    let last = positions(crown);
    const steps = Math.ceil(a.getClip().duration / dt);
    for (let k = 0; k < steps; k++) {
      mixer.update(dt);
      const now = positions(crown);
      frameMotion = Math.max(frameMotion, largestStep(last, now));
      last = now;
    }
  }
  // The fade: Calm plays a while, then crossFadeTo(Storm) over FADE_SECONDS, into the
  // storm's gust (its mid-loop, where its pose is farthest from Calm's).
  const into = storm.getClip().duration / 2;
  for (const b of actions.values()) b.stop();
  calm.reset().play();
  mixer.setTime(0);
  mixer.update(1.3);
  action = calm;
  let last = positions(crown);
  playClip('Storm', FADE_SECONDS, into);
  let fadeStep = 0, stormWeight = 0;
  const steps = Math.ceil((FADE_SECONDS + 0.5) / dt);
  for (let k = 0; k < steps; k++) {
    mixer.update(dt);
    const now = positions(crown);
    fadeStep = Math.max(fadeStep, largestStep(last, now));
    last = now;
  }
  stormWeight = storm.getEffectiveWeight();
  const calmWeight = calm.isRunning() ? calm.getEffectiveWeight() : 0;
  // The same moment switched without a fade: the jump the fade avoids.
  for (const b of actions.values()) b.stop();
  calm.reset().play();
  mixer.setTime(0);
  mixer.update(1.3);
  const before = positions(crown);
  calm.stop();
  storm.reset().play();
  storm.time = into;
  mixer.update(0);
  const switchJump = largestStep(before, positions(crown));
  return { crown_bones: crown.length, frame_motion: frameMotion, fade_max_step: fadeStep,
           switch_jump: switchJump, fade_seconds: FADE_SECONDS, storm_weight: stormWeight,
           calm_weight: calmWeight };
}

async function runChecks() {
  const report = { loaded: true, errors: [], three: THREE.REVISION, screenshots: {} };
  const gl = renderer.getContext();
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  report.webgl = { version: gl.getParameter(gl.VERSION),
                   renderer: info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : null };
  report.canvas = [gl.drawingBufferWidth, gl.drawingBufferHeight];
  report.file_skins = (gltf.parser.json.skins || []).map((s) => s.joints.length);
  report.plain_loader_levels = await plainLevelNames(config.model);
  report.skinned_meshes = [];
  tree.traverse((o) => {
    if (o.isSkinnedMesh) report.skinned_meshes.push({ name: o.name,
                                                      bones: o.skeleton.bones.length });
  });
  report.bones = bones.length;
  report.levels = levels.map((l) => ({ name: l.object.name, label: l.label,
                                       impostor: l.impostor, meshes: l.meshes.length }));
  report.materials = [];
  tree.traverse((o) => {
    if (!o.isMesh) return;
    for (const m of [].concat(o.material)) {
      if (!report.materials.some((r) => r.name === m.name)) {
        report.materials.push({ name: m.name, alphaTest: m.alphaTest,
                                doubleSided: m.side === THREE.DoubleSide,
                                vertexColors: m.vertexColors, windPatched: patched.has(m) });
      }
    }
  });
  report.wind_data = windData;

  // The Wind clip: the first and last frames equal, the bones move in between, and
  // advancing the mixer by whole steps comes back at the loop's end.
  report.clip = clip ? { name: clip.name, duration: clip.duration, tracks: clip.tracks.length }
                     : null;
  if (clip) {
    // The keyframes themselves, as three.js interpolates them (cubic spline).
    const qa = new THREE.Quaternion(), qb = new THREE.Quaternion();
    let keyAngle = 0;
    for (const track of clip.tracks) {
      if (!track.name.endsWith('.quaternion')) continue;
      const interpolant = track.createInterpolant();
      qa.fromArray(interpolant.evaluate(0));
      qb.fromArray(interpolant.evaluate(clip.duration));
      keyAngle = Math.max(keyAngle, angleBetween(qa.normalize(), qb.normalize()));
    }
    // The mixer: a single play (clamped at the end), then looping.
    action.reset().setLoop(THREE.LoopOnce, 1);
    action.clampWhenFinished = true;
    action.play();
    mixer.setTime(0);
    const first = poseOf();
    let mid = 0;
    for (let k = 1; k < 12; k++) {
      mixer.setTime(clip.duration * k / 12);
      mid = Math.max(mid, maxAngle(first, poseOf()));
    }
    mixer.setTime(clip.duration);
    const last = poseOf();
    action.reset().setLoop(THREE.LoopRepeat, Infinity);
    action.play();
    mixer.setTime(0);
    const steps = 240;
    let during = 0;
    for (let k = 0; k < steps; k++) {
      mixer.update(clip.duration / steps);
      if (k < steps - 1) during = Math.max(during, maxAngle(first, poseOf()));
    }
    report.clip.first_last_angle = maxAngle(first, last);
    report.clip.first_last_key_angle = keyAngle;
    report.clip.max_angle_mid = mid;
    report.clip.max_angle_advancing = during;
    report.clip.loop_end_angle = maxAngle(first, poseOf());

    // Skinned vertices of the first level over the loop: branch tips (the 1% farthest
    // from the trunk's foot) against the trunk base (the lowest 2% of the height).
    const skinned = levels[0].meshes.filter((m) => m.isSkinnedMesh);
    const foot = new THREE.Vector3(centre.x, box.min.y, centre.z);
    const rest = [], moved = [];
    restPose();
    const v = new THREE.Vector3();
    const stride = (m) => Math.max(1, Math.floor(m.geometry.attributes.position.count / 20000));
    for (const m of skinned) {
      for (let i = 0; i < m.geometry.attributes.position.count; i += stride(m)) {
        m.getVertexPosition(i, v).applyMatrix4(m.matrixWorld);
        rest.push(v.clone()); moved.push(0);
      }
    }
    action.reset().setLoop(THREE.LoopRepeat, Infinity);
    action.play();
    for (let k = 0; k < 16; k++) {
      mixer.setTime(clip.duration * (k + 0.5) / 16);
      tree.updateMatrixWorld(true);
      let n = 0;
      for (const m of skinned) {
        for (let i = 0; i < m.geometry.attributes.position.count; i += stride(m)) {
          m.getVertexPosition(i, v).applyMatrix4(m.matrixWorld);
          moved[n] = Math.max(moved[n], v.distanceTo(rest[n])); n++;
        }
      }
    }
    const order = rest.map((p, i) => i).sort((a, b) => rest[b].distanceTo(foot) -
                                                       rest[a].distanceTo(foot));
    const tips = order.slice(0, Math.max(1, Math.floor(order.length / 100)));
    const base = rest.map((p, i) => i).filter((i) => rest[i].y < box.min.y + 0.02 * height);
    const mean = (ids) => ids.reduce((s, i) => s + moved[i], 0) / Math.max(ids.length, 1);
    report.skinned = { vertices: rest.length, tips: tips.length, base: base.length,
                       tip_motion: mean(tips), base_motion: mean(base), height };
  }

  // Shader wind on the CPU (the formula the shader runs) and on the GPU (frames with the
  // shader wind off and on, bones at rest): leaf tips move, the trunk base does not.
  restPose();
  setLevel(0);
  if (windData) {
    const off = new THREE.Vector3();
    const leafTip = [], trunkBase = [];
    for (const m of levels[0].meshes) {
      const g = m.geometry;
      for (let i = 0; i < g.attributes.position.count; i++) {
        const y = g.attributes.position.getY(i);
        const isTip = g.attributes.uv2.getX(i) > 0.9;
        const isBase = y < box.min.y + 0.02 * height;
        if (!isTip && !isBase) continue;
        let most = 0;
        for (let k = 0; k < 24; k++) most = Math.max(most, windOffset(g, i, k * 0.37, off).length());
        (isTip ? leafTip : trunkBase).push(most);
      }
    }
    const avg = (a) => a.reduce((s, x) => s + x, 0) / Math.max(a.length, 1);
    report.shader_cpu = { leaf_tips: leafTip.length, leaf_tip_motion: avg(leafTip),
                          trunk_base: trunkBase.length, trunk_base_motion: avg(trunkBase) };

    ground.visible = false;
    tree.visible = false;
    const empty = pixels();
    tree.visible = true;
    uniforms.uWind.value = 0;
    const still = pixels();
    const treeMask = differ(still, empty);
    uniforms.uWind.value = 1;
    const frames = [];
    for (const t of [0.4, 1.3, 2.9]) {
      uniforms.uTime.value = t;
      frames.push(pixels());
    }
    const treeRows = treeMask.bottom - treeMask.top + 1;
    const gpu = { tree_pixels: treeMask.count, tree_rows: [treeMask.top, treeMask.bottom],
                  base_band_rows: Math.max(2, Math.round(0.03 * treeRows)),
                  base_changed: 0, crown_changed: 0, changed: 0 };
    for (const frame of frames) {
      const d = differ(frame, still);
      gpu.changed = Math.max(gpu.changed, d.count);
      gpu.base_changed = Math.max(gpu.base_changed,
        countRows(d, treeMask.bottom - gpu.base_band_rows + 1, treeMask.bottom));
      gpu.crown_changed = Math.max(gpu.crown_changed,
        countRows(d, treeMask.top, treeMask.top + Math.round(0.6 * treeRows)));
    }
    report.shader_gpu = gpu;
    report.shader_compiled = [...compiled].sort();
    ground.visible = true;
    uniforms.uTime.value = 1.3;
    report.screenshots.shader = (pixels(), shot());
    uniforms.uWind.value = 0;
  }

  // Each level alone: exactly that level's meshes draw, and they cover pixels.
  ground.visible = false;
  tree.visible = false;
  const empty = pixels();
  tree.visible = true;
  const drawn = new Set();
  levels.forEach((level, i) => level.meshes.forEach((m) => {
    m.onAfterRender = () => drawn.add(i);
  }));
  report.lod = [];
  for (let k = 0; k < levels.length; k++) {
    setLevel(k);
    drawn.clear();
    renderer.info.reset();
    const frame = pixels();
    const d = differ(frame, empty);
    report.lod.push({ name: levels[k].object.name, label: levels[k].label,
                      visible: levels.filter((l) => l.object.visible).map((l) => l.object.name),
                      drawn: [...drawn].map((i) => levels[i].object.name),
                      pixels: d.count, triangles: renderer.info.render.triangles });
  }
  levels.forEach((level) => level.meshes.forEach((m) => { m.onAfterRender = () => {}; }));
  ground.visible = true;
  tree.visible = false;
  report.screenshots.empty = (pixels(), shot());   // the ground and sky alone
  tree.visible = true;
  for (let k = 0; k < levels.length; k++) {
    setLevel(k);
    report.screenshots[`lod${levels[k].n}`] = (pixels(), shot());
  }

  // Every clip plays (its bones move), and a cross-fade from Calm to Storm moves the crown
  // continuously: no step of the fade is bigger than a frame's motion of either clip.
  report.clips = clipChecks();
  if (actions.has('Calm') && actions.has('Storm')) report.crossfade = crossFadeCheck();
  for (const a of actions.values()) a.stop();
  action = clip ? actions.get(clip.name) : null;

  // The skeletal wind mid-clip, first level, with the ground.
  setLevel(0);
  if (clip) {
    action.reset().setLoop(THREE.LoopRepeat, Infinity);
    action.play();
    mixer.setTime(clip.duration * 0.3);
    report.screenshots.skeletal = (pixels(), shot());
    report.mixer_time = clip.duration * 0.3;
  }

  report.programs = renderer.info.programs.map((p) => ({
    name: p.name, runnable: p.diagnostics ? p.diagnostics.runnable : true }));
  report.console = window.treegenConsole.slice();
  if (report.console.some((c) => c.level === 'error')) report.errors.push('console errors');
  if (report.programs.some((p) => !p.runnable)) report.errors.push('shader errors');
  setMode('skeletal');
  await postReport(report);
  say(statusBox.textContent + '\nchecks reported');
}

// --- run ---------------------------------------------------------------------------------
if (config.check) {
  try {
    await runChecks();
  } catch (err) {
    await postReport({ loaded: true, errors: [`checks: ${err.stack || err}`],
                       console: window.treegenConsole });
  }
}

const timer = new THREE.Timer();
renderer.setAnimationLoop((timestamp) => {
  timer.update(timestamp);
  const dt = Math.min(timer.getDelta(), 0.1);
  if (mode === 'skeletal') mixer.update(dt);
  if (mode === 'shader') uniforms.uTime.value += dt;
  controls.update();
  renderer.render(scene, camera);
});
