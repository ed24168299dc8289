// The rig viewer's script (index.html): loads the .glb, frames the face from
// the front (glTF faces look along +z), and gives every morph target a
// slider. When the first frame with the URL's weights is drawn, the page
// sets <body data-ready="1"> and its title to "ready" (the headless tests
// wait for it).
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { MeshoptDecoder } from 'three/addons/libs/meshopt_decoder.module.js';

const params = new URLSearchParams(location.search);
const status = document.getElementById('status');
const view = document.getElementById('view');
const panel = document.getElementById('panel');
if (params.get('ui') === '0') {
  panel.remove();
  document.body.classList.add('bare');
}

const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
renderer.setSize(view.clientWidth, view.clientHeight);
view.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x20242a);
scene.add(new THREE.HemisphereLight(0xffffff, 0x303040, 1.2));
const key = new THREE.DirectionalLight(0xffffff, 2.0);
key.position.set(0.3, 0.4, 1.0);
scene.add(key);
const camera = new THREE.PerspectiveCamera(30, view.clientWidth / view.clientHeight, 0.01, 10);
const draw = () => renderer.render(scene, camera);
// The canvas follows its box (headless windows get their size late).
function fit() {
  renderer.setSize(view.clientWidth, view.clientHeight);
  camera.aspect = view.clientWidth / view.clientHeight;
  camera.updateProjectionMatrix();
  draw();
}
window.addEventListener('resize', fit);

function parseWeights(text) {
  const w = {};
  for (const item of (text ?? '').split(',').filter(Boolean)) {
    const [name, value] = item.split(':');
    w[name] = Number(value ?? 1);
  }
  return w;
}

function addSlider(mesh, name, index) {
  const label = document.createElement('label');
  const input = document.createElement('input');
  Object.assign(input, { type: 'range', min: 0, max: 1, step: 0.01,
                         value: mesh.morphTargetInfluences[index] });
  input.dataset.target = name;
  input.addEventListener('input', () => {
    mesh.morphTargetInfluences[index] = Number(input.value);
    draw();
  });
  label.append(name, input);
  panel.appendChild(label);
}

// Rigs written with --meshopt (EXT_meshopt_compression) decode through
// meshoptimizer's decoder.
await MeshoptDecoder.ready;
new GLTFLoader().setMeshoptDecoder(MeshoptDecoder).load(params.get('glb') ?? 'rig.glb', (gltf) => {
  scene.add(gltf.scene);
  let mesh = null;
  gltf.scene.traverse((o) => { if (o.isMesh) mesh = o; });
  mesh.material = new THREE.MeshStandardMaterial({ color: 0xd9a88f, roughness: 0.6 });
  const box = new THREE.Box3().setFromObject(gltf.scene);
  const centre = box.getCenter(new THREE.Vector3());
  const size = box.getSize(new THREE.Vector3());
  const distance = 0.75 * Math.max(size.x, size.y) / (2 * Math.tan(THREE.MathUtils.degToRad(15)));
  camera.position.set(centre.x, centre.y, box.max.z + distance);
  camera.lookAt(centre);
  const weights = parseWeights(params.get('weights'));
  const dict = mesh.morphTargetDictionary ?? {};
  for (const [name, index] of Object.entries(dict)) {
    if (name in weights) mesh.morphTargetInfluences[index] = weights[name];
    if (panel.isConnected) addSlider(mesh, name, index);
  }
  const unknown = Object.keys(weights).filter((n) => !(n in dict));
  status.textContent = `${Object.keys(dict).length} shapes` +
      (unknown.length ? `; unknown: ${unknown.join(', ')}` : '');
  fit();
  requestAnimationFrame(() => {
    document.body.dataset.ready = '1';
    document.title = 'ready';
  });
}, undefined, (error) => {
  status.textContent = `could not load the rig: ${error}`;
  document.title = 'error';
});
