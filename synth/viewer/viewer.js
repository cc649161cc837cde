// The synthesis viewer (docs/formats/viewer.md): face.glb, the speech, the phones and the most
// active weight curves, all embedded in the one HTML page facemo-synth writes beside face.glb.
// Bundled with three.js by esbuild at build time (synth/CMakeLists.txt), so the page opens from
// disk with no server and no network. window.facemo is the page's interface for tests and for
// users' scripts: ready, error, duration, seek(t), influences(), pixels().
import * as THREE from 'three';
import {GLTFLoader} from 'three/addons/loaders/GLTFLoader.js';
import {KTX2Loader} from 'three/addons/loaders/KTX2Loader.js';
import {OrbitControls} from 'three/addons/controls/OrbitControls.js';
import {RoomEnvironment} from 'three/addons/environments/RoomEnvironment.js';

const api = {ready: false, error: null, duration: 0, time: 0};
window.facemo = api;

function base64Bytes(text) {
  const s = atob(text.replace(/\s+/g, ''));
  const bytes = new Uint8Array(s.length);
  for (let i = 0; i < s.length; ++i) bytes[i] = s.charCodeAt(i);
  return bytes;
}

function fail(message) {
  api.error = String(message);
  const box = document.getElementById('message');
  box.textContent = 'The viewer cannot show this synthesis: ' + api.error;
  box.hidden = false;
  console.error('facemo viewer: ' + api.error);
}

const data = JSON.parse(document.getElementById('facemo-data').textContent);
const audio = document.getElementById('speech');
const stage = document.getElementById('stage');
const scrub = document.getElementById('scrub');
const clock = document.getElementById('clock');
const play = document.getElementById('play');
const timeline = document.getElementById('timeline');
document.getElementById('title').textContent = data.title;
api.duration = data.duration_s;
scrub.max = String(data.duration_s);
if (!data.has_audio) audio.remove();

const renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
renderer.setPixelRatio(1);
renderer.outputColorSpace = THREE.SRGBColorSpace;
renderer.toneMapping = THREE.NeutralToneMapping;
stage.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x1e2228);
const pmrem = new THREE.PMREMGenerator(renderer);
scene.environment = pmrem.fromScene(new RoomEnvironment(), 0.04).texture;
const key = new THREE.DirectionalLight(0xffffff, 1.2);
key.position.set(0.4, 0.6, 1.0);
scene.add(key);
const camera = new THREE.PerspectiveCamera(25, 1, 0.001, 100);
const controls = new OrbitControls(camera, renderer.domElement);
// Still frames are drawn when something changes (the camera here, the time in show()).
controls.addEventListener('change', () => renderer.render(scene, camera));
let mixer = null, action = null;
let meshes = [];

function resize() {
  const w = stage.clientWidth, h = stage.clientHeight;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  timeline.width = timeline.clientWidth;
  timeline.height = timeline.clientHeight;
}

// The region the animation moves: the vertices any morph target displaces, in world space (a
// head on a whole body is framed by its face, not by the body).
function movingBox(object) {
  const box = new THREE.Box3();
  const v = new THREE.Vector3();
  object.updateMatrixWorld(true);
  object.traverse((m) => {
    if (!m.isMesh || !m.geometry.morphAttributes.position) return;
    const targets = m.geometry.morphAttributes.position;
    const relative = m.geometry.morphTargetsRelative;
    const base = m.geometry.attributes.position;
    for (let i = 0; i < base.count; ++i) {
      let moved = false;
      for (const t of targets) {
        const dx = t.getX(i) - (relative ? 0 : base.getX(i));
        const dy = t.getY(i) - (relative ? 0 : base.getY(i));
        const dz = t.getZ(i) - (relative ? 0 : base.getZ(i));
        if (dx * dx + dy * dy + dz * dz > 1e-12) { moved = true; break; }
      }
      if (!moved) continue;
      v.fromBufferAttribute(base, i);
      if (m.isSkinnedMesh) m.applyBoneTransform(i, v);
      box.expandByPoint(v.applyMatrix4(m.matrixWorld));
    }
  });
  return box;
}

// Front view of the face: glTF faces +Z, the camera looks down -Z at the moving region with room
// around it (the whole head), or at the whole scene when nothing moves.
function frame(object) {
  let box = movingBox(object);
  let margin = 1.4;
  if (box.isEmpty()) {
    box = new THREE.Box3().setFromObject(object);
    margin = 1.15;
  }
  const size = box.getSize(new THREE.Vector3());
  const centre = box.getCenter(new THREE.Vector3());
  const radius = 0.5 * Math.max(size.x, size.y) * margin;
  const distance = radius / Math.tan(THREE.MathUtils.degToRad(camera.fov / 2));
  camera.position.set(centre.x, centre.y, box.max.z + distance);
  camera.near = distance / 100;
  camera.far = distance * 100;
  camera.updateProjectionMatrix();
  controls.target.copy(centre);
  controls.update();
}

// The phones along the top, the curves below them, the cursor at the current time.
const colours = ['#e6194b', '#3cb44b', '#ffe119', '#4363d8', '#f58231', '#911eb4', '#46f0f0',
  '#f032e6'];
function drawTimeline() {
  const g = timeline.getContext('2d');
  const w = timeline.width, h = timeline.height, d = data.duration_s;
  const x = (t) => (t / d) * w;
  g.fillStyle = '#15181c';
  g.fillRect(0, 0, w, h);
  const band = 22;
  g.font = '12px sans-serif';
  g.textAlign = 'center';
  g.textBaseline = 'middle';
  for (const [start, end, label] of data.phones) {
    g.fillStyle = data.pauses.includes(label) ? '#22262c' : '#2f3640';
    g.fillRect(x(start) + 0.5, 2, Math.max(1, x(end) - x(start) - 1), band - 4);
    g.fillStyle = '#d8dde3';
    if (x(end) - x(start) > 14) g.fillText(label, (x(start) + x(end)) / 2, band / 2);
  }
  const top = band + 4, bottom = h - 4;
  const y = (v) => bottom - v * (bottom - top);
  data.curves.names.forEach((name, k) => {
    const values = data.curves.values[k];
    g.strokeStyle = colours[k % colours.length];
    g.lineWidth = 1.5;
    g.beginPath();
    values.forEach((v, i) => {
      const px = x(i / data.curves.rate_hz), py = y(v);
      if (i === 0) g.moveTo(px, py); else g.lineTo(px, py);
    });
    g.stroke();
    g.fillStyle = colours[k % colours.length];
    g.textAlign = 'left';
    g.fillText(name, 6 + (k % 4) * 130, top + 10 + Math.floor(k / 4) * 14);
  });
  g.strokeStyle = '#ffffff';
  g.lineWidth = 1;
  g.beginPath();
  g.moveTo(x(api.time), 0);
  g.lineTo(x(api.time), h);
  g.stroke();
}

function show(t) {
  api.time = Math.min(Math.max(t, 0), data.duration_s);
  if (mixer) {
    // A LoopOnce action pauses itself at the end; seeking back must start it again.
    action.paused = false;
    action.enabled = true;
    mixer.setTime(api.time);
  }
  renderer.render(scene, camera);
  scrub.value = String(api.time);
  clock.textContent = api.time.toFixed(2) + ' s';
  drawTimeline();
}

function seekTo(t) {
  if (audio.isConnected) audio.currentTime = t;
  show(t);
}

function loop() {
  if (audio.isConnected && !audio.paused) show(audio.currentTime);
  else if (playing) {
    const t = api.time + (performance.now() - last) / 1000;
    show(t);
    if (t >= data.duration_s) playing = false;
  }
  last = performance.now();
  play.textContent = (audio.isConnected ? !audio.paused : playing) ? 'pause' : 'play';
  requestAnimationFrame(loop);
}
let playing = false, last = performance.now();

play.addEventListener('click', () => {
  if (audio.isConnected) {
    if (audio.paused) {
      if (audio.currentTime >= data.duration_s - 0.01) audio.currentTime = 0;
      audio.play();
    } else audio.pause();
  } else {
    if (!playing && api.time >= data.duration_s - 0.01) show(0);
    playing = !playing;
  }
});
scrub.addEventListener('input', () => seekTo(Number(scrub.value)));
timeline.addEventListener('pointerdown', (e) => {
  const r = timeline.getBoundingClientRect();
  seekTo(((e.clientX - r.left) / r.width) * data.duration_s);
});
window.addEventListener('resize', () => { resize(); show(api.time); });

// The morph weights three.js applies, by mesh and target name.
api.influences = () => {
  const out = {};
  for (const m of meshes) {
    const names = Object.keys(m.morphTargetDictionary || {});
    const w = out[m.name] || (out[m.name] = {});
    for (const n of names) w[n] = m.morphTargetInfluences[m.morphTargetDictionary[n]];
  }
  return out;
};
api.seek = (t) => { seekTo(t); return api.time; };
// The base colour textures three.js decoded (for tests): per mesh with one, whether it is a
// compressed (transcoded KTX2) texture and its size.
api.textures = () => {
  const out = [];
  scene.traverse((o) => {
    const m = o.isMesh && o.material && o.material.map;
    if (!m) return;
    const image = m.image || (m.mipmaps && m.mipmaps[0]) || {};
    out.push({mesh: o.name, compressed: !!m.isCompressedTexture, width: image.width || 0,
      height: image.height || 0});
  });
  return out;
};
// The rendered face as RGBA rows from the top (for tests; preserveDrawingBuffer keeps them).
api.pixels = () => {
  const c = document.createElement('canvas');
  c.width = renderer.domElement.width;
  c.height = renderer.domElement.height;
  const g = c.getContext('2d');
  g.drawImage(renderer.domElement, 0, 0);
  return {width: c.width, height: c.height, data: Array.from(g.getImageData(0, 0, c.width, c.height).data)};
};

try {
  resize();
  const glb = base64Bytes(document.getElementById('facemo-glb').textContent);
  const loader = new GLTFLoader();
  // KTX2 textures: the Basis transcoder embedded in the page, handed to KTX2Loader as blob URLs
  // (it fetches basis_transcoder.js and .wasm from its path; the manager maps them).
  const basisJs = document.getElementById('facemo-basis-js').textContent.trim();
  if (basisJs) {
    const wasm = base64Bytes(document.getElementById('facemo-basis-wasm').textContent);
    const urls = {
      'facemo-basis/basis_transcoder.js':
          URL.createObjectURL(new Blob([base64Bytes(basisJs)], {type: 'text/javascript'})),
      'facemo-basis/basis_transcoder.wasm':
          URL.createObjectURL(new Blob([wasm], {type: 'application/wasm'})),
    };
    const manager = new THREE.LoadingManager();
    manager.setURLModifier((url) => urls[url] || url);
    loader.setKTX2Loader(
        new KTX2Loader(manager).setTranscoderPath('facemo-basis/').detectSupport(renderer));
  }
  loader.parse(glb.buffer, '', (gltf) => {
    try {
      scene.add(gltf.scene);
      gltf.scene.traverse((o) => {
        if (o.isMesh && o.morphTargetInfluences) meshes.push(o);
      });
      frame(gltf.scene);
      const clip = gltf.animations.find((a) => a.name === data.animation) ||
                   gltf.animations[gltf.animations.length - 1];
      if (clip) {
        mixer = new THREE.AnimationMixer(gltf.scene);
        action = mixer.clipAction(clip);
        action.setLoop(THREE.LoopOnce, 1);
        action.clampWhenFinished = true;
        action.play();
      } else {
        fail('face.glb has no animation');
      }
      show(0);
      api.ready = true;
      requestAnimationFrame(loop);
    } catch (e) {
      fail(e && e.message ? e.message : e);
    }
  }, (e) => fail('face.glb: ' + (e && e.message ? e.message : e)));
} catch (e) {
  fail(e && e.message ? e.message : e);
}
