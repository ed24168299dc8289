// Loads a .glb rig with three.js's GLTFLoader in Node, as a web avatar
// platform does, and checks it against meshes of the same rig:
//   --names a,b,...       morphTargetDictionary holds exactly these names
//   --base FILE.obj       every weight 0 gives this mesh
//   --shape NAME=FILE.obj weight 1 on NAME (0 elsewhere) gives this mesh
//   --left NAME           NAME moves the subject's left side (+x) ...
//   --right NAME          ... or right side (-x) (a left/right swap check;
//                         both may repeat)
//   --tolerance-mm T      largest vertex distance allowed (default 0.01)
//   --uvs FILE.obj        the file's UVs are the glb's TEXCOORD_0 at every
//                         triangle corner (glTF's v = 1 - OBJ's), its
//                         vertices split at seams with the copies moving
//                         alike; the mesh checks above then compare by this
//                         file's vertices
// Meshes are compared in millimetres (OBJ files in mm, glTF in metres), with
// the node's transform applied (KHR_mesh_quantization's dequantization);
// EXT_meshopt_compression is decoded by three.js's MeshoptDecoder.
//
//   node tests/js/three_rig.mjs RIG.glb [checks...]
import { readFileSync } from 'node:fs';
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { MeshoptDecoder } from 'three/addons/libs/meshopt_decoder.module.js';

function fail(msg) {
  console.error(`FAIL: ${msg}`);
  process.exit(1);
}

function readObj(path) {
  const v = [];
  for (const line of readFileSync(path, 'utf8').split('\n')) {
    if (line.startsWith('v ')) v.push(line.split(/\s+/).slice(1, 4).map(Number));
  }
  return v;
}

const args = process.argv.slice(2);
const file = args.shift();
const checks = { shapes: [], sides: [], tolerance: 0.01 };
while (args.length > 0) {
  const flag = args.shift();
  const value = args.shift();
  if (value === undefined) fail(`${flag} needs a value`);
  if (flag === '--names') checks.names = value.split(',').filter(Boolean);
  else if (flag === '--base') checks.base = value;
  else if (flag === '--shape') checks.shapes.push(value.split('='));
  else if (flag === '--left') checks.sides.push(['left', value, 1]);
  else if (flag === '--right') checks.sides.push(['right', value, -1]);
  else if (flag === '--tolerance-mm') checks.tolerance = Number(value);
  else if (flag === '--uvs') checks.uvs = value;
  else fail(`unknown flag ${flag}`);
}

const bytes = readFileSync(file);
const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
// EXT_meshopt_compression files decode through meshoptimizer's decoder,
// as a web page registers it.
await MeshoptDecoder.ready;
const loader = new GLTFLoader().setMeshoptDecoder(MeshoptDecoder);
const gltf = await new Promise((resolve, reject) =>
  loader.parse(buffer, '', resolve, reject)).catch((e) => fail(`GLTFLoader: ${e}`));
let mesh = null;
gltf.scene.traverse((o) => { if (o.isMesh) mesh = o; });
if (!mesh) fail('no mesh in the scene');
gltf.scene.updateMatrixWorld(true);
const dict = mesh.morphTargetDictionary ?? {};
const names = Object.keys(dict);
console.log(`${file}: ${mesh.geometry.attributes.position.count} vertices, ` +
            `${names.length} morph targets`);

// An OBJ's vertex and UV of each fan-triangulated corner, in file order.
function readObjCorners(path) {
  const vt = [], corners = [];
  let v = 0;
  for (const line of readFileSync(path, 'utf8').split('\n')) {
    const p = line.trim().split(/\s+/);
    if (p[0] === 'v') v++;
    else if (p[0] === 'vt') vt.push([Number(p[1]), Number(p[2])]);
    else if (p[0] === 'f') {
      const c = p.slice(1).map((t) => {
        const [i, u] = t.split('/').map(Number);
        return [i > 0 ? i - 1 : v + i, u > 0 ? u - 1 : vt.length + u];
      });
      for (let k = 1; k + 1 < c.length; k++) corners.push(c[0], c[k], c[k + 1]);
    }
  }
  return { vertices: v, corners: corners.map(([i, u]) => [i, vt[u]]) };
}

// With --uvs: the glb vertex of each of the file's vertices (its first
// corner's) and, per glb vertex, the file's vertex it copies.
let weld = null, copies = null;
if (checks.uvs) {
  const obj = readObjCorners(checks.uvs);
  const uv = mesh.geometry.attributes.uv;
  const index = mesh.geometry.index;
  if (!uv) fail('no TEXCOORD_0 (three.js uv attribute)');
  if (index.count !== obj.corners.length) {
    fail(`${index.count} corners in the glb, ${obj.corners.length} in ${checks.uvs}`);
  }
  weld = new Array(obj.vertices).fill(-1);
  copies = new Array(uv.count).fill(-1);
  let worst = 0;
  for (let k = 0; k < index.count; k++) {
    const g = index.getX(k), [o, [u, v]] = obj.corners[k];
    if (copies[g] !== -1 && copies[g] !== o) fail(`glb vertex ${g} copies two vertices`);
    copies[g] = o;
    if (weld[o] === -1) weld[o] = g;
    worst = Math.max(worst, Math.abs(uv.getX(g) - u), Math.abs(uv.getY(g) - (1 - v)));
  }
  console.log(`  uvs: ${uv.count} vertices for ${obj.vertices} (seams), largest UV difference ${worst.toExponential(2)}`);
  if (worst > 1e-6) fail(`TEXCOORD_0 differs from ${checks.uvs} by ${worst}`);
  if (uv.count <= obj.vertices) fail('no vertex was split at a seam');
}

// Vertex positions in mm with weight 1 on `name` (none: the base); with
// --uvs, one per vertex of that file, after checking its copies agree.
function positions(name) {
  const all = glbPositions(name);
  if (!weld) return all;
  for (let g = 0; g < all.length; g++) {
    const w = all[weld[copies[g]]], p = all[g];
    if (Math.hypot(w[0] - p[0], w[1] - p[1], w[2] - p[2]) > 1e-6) {
      fail(`${name ?? 'base'}: copy ${g} of a seam vertex moved apart`);
    }
  }
  return weld.map((g) => all[g]);
}

function glbPositions(name) {
  mesh.morphTargetInfluences?.fill(0);  // undefined without targets
  if (name !== undefined) mesh.morphTargetInfluences[dict[name]] = 1;
  const n = mesh.geometry.attributes.position.count;
  const out = new Array(n);
  const v = new THREE.Vector3();
  for (let i = 0; i < n; i++) {
    mesh.getVertexPosition(i, v);
    v.applyMatrix4(mesh.matrixWorld);
    out[i] = [v.x * 1000, v.y * 1000, v.z * 1000];
  }
  return out;
}

function maxDistance(a, b, what) {
  if (a.length !== b.length) fail(`${what}: ${a.length} vertices vs ${b.length}`);
  let m = 0;
  for (let i = 0; i < a.length; i++) {
    m = Math.max(m, Math.hypot(a[i][0] - b[i][0], a[i][1] - b[i][1], a[i][2] - b[i][2]));
  }
  return m;
}

if (checks.names) {
  const want = [...checks.names].sort().join(',');
  if ([...names].sort().join(',') !== want) {
    fail(`morphTargetDictionary ${names.join(',')} is not ${checks.names.join(',')}`);
  }
  console.log(`  names: all ${names.length} present`);
}
const base = positions();
if (checks.base) {
  const d = maxDistance(base, readObj(checks.base), 'base');
  console.log(`  base: max distance ${d.toFixed(5)} mm`);
  if (d > checks.tolerance) fail(`base is ${d} mm from ${checks.base}`);
}
for (const [name, obj] of checks.shapes) {
  if (!(name in dict)) fail(`no morph target ${name}`);
  const d = maxDistance(positions(name), readObj(obj), name);
  console.log(`  ${name} = 1: max distance ${d.toFixed(5)} mm`);
  if (d > checks.tolerance) fail(`${name} at weight 1 is ${d} mm from ${obj}`);
}
// Motion-weighted mean x (mm) of what a target moves by more than 0.1 mm.
function motionX(name) {
  const p = positions(name);
  let sum = 0, weight = 0;
  for (let i = 0; i < p.length; i++) {
    const d = Math.hypot(p[i][0] - base[i][0], p[i][1] - base[i][1], p[i][2] - base[i][2]);
    if (d > 0.1) { sum += base[i][0] * d; weight += d; }
  }
  if (weight === 0) fail(`${name} moves nothing`);
  return sum / weight;
}
for (const [side, name, sign] of checks.sides) {
  if (!(name in dict)) fail(`no morph target ${name}`);
  const x = motionX(name);
  console.log(`  ${name} moves around x = ${x.toFixed(1)} mm (the subject's ${side}: ${sign > 0 ? '+' : '-'}x)`);
  if (x * sign < 5) fail(`${name} does not move the subject's ${side} side (x = ${x} mm)`);
}
console.log('three.js: all checks passed');
