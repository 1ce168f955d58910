#!/usr/bin/env node
// The three.js runtime (runtime/three/bulgekit_runtime.js, docs/runtime.md) against
// `bulge deform`, in node with three's own GLTFLoader, AnimationMixer and
// SkinnedMesh.getVertexPosition.
//
//   node tests/tools/runtime_check.mjs pose BULGE BAKED SCENE CASE WORK LIMIT [CLIPS]
//       Loads BAKED (a `bulge bake` of SCENE), poses its bones in a way no baked clip
//       holds, runs the updater, and compares every vertex's world position with
//       `bulge deform SCENE` of the same pose. CASE:
//         random   seeded random rotations of every bulge's driver within ±150 degrees
//         blend    the first two clips (one clip and itself half a duration later when
//                  there is one) blended 30/70 by an AnimationMixer
//         clip     the clips of CLIPS (another file, e.g. the scene BAKED was made from
//                  before its animations were removed) played on BAKED
//       The poses are written into a copy of SCENE (WORK/posed.glb) as an animation
//       "runtime_poses" with one key per pose at t = 0, 1, 2, ..., every node's TRS as
//       three.js had it; `bulge deform --time k` of it gives WORK/pose_##.obj. Prints the
//       largest difference as a fraction of the largest bulge displacement (world-space
//       distance between the posed mesh with and without its bulge influences); fails
//       when it exceeds LIMIT, when no bulge moves, or when the updater set no influence.
//   node tests/tools/runtime_check.mjs allocations BAKED
//       Runs update() 100,000 times (after 100,000 to let V8 optimise it) under V8's
//       sampling heap profiler (one sample per 64 bytes allocated on average, garbage
//       included) and fails when the runtime module allocates half a byte a call or more
//       (one boxed double a call would be 16); the same measure must see the garbage of a
//       loop that drops a Matrix4 a call.
//
// Exit status: 0 pass, 1 fail, 2 usage or unreadable input.
import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, writeFileSync } from 'node:fs';
import inspector from 'node:inspector';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { AnimationMixer, Matrix4, Quaternion, Vector3 } from 'three';
import { createBulgeUpdater } from '../../runtime/three/bulgekit_runtime.js';
import { die, glb, loadWithThree, meshesByName, readGltf, readObj, withoutTextures, worldPositions }
  from './three_gltf.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const runtimeFile = path.resolve(here, '../../runtime/three/bulgekit_runtime.js');

async function load(file) {
  return (await loadWithThree(file)).gltf;
}

// --- poses -------------------------------------------------------------------

// mulberry32: a small seeded generator, so that every run poses the same.
function random(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

// Every glTF node's three.js object.
function nodeObjects(gltf) {
  const out = new Map();
  gltf.scene.traverse((object) => {
    const association = gltf.parser.associations.get(object);
    if (association && association.nodes !== undefined && !out.has(association.nodes))
      out.set(association.nodes, object);
  });
  return out;
}

// What the poses are, for the report.
let described = '';

// Functions that each put the scene into one pose, for CASE.
async function poses(gltf, kind, clipsFile, updater) {
  const mixer = new AnimationMixer(gltf.scene);
  const rest = new Map();
  for (const [, object] of nodeObjects(gltf)) rest.set(object, object.quaternion.clone());
  if (kind === 'random') {
    const next = random(20261217);
    const drivers = [...new Set(updater.targets.map((t) => t.driver))];
    described = ` (${drivers.map((d) => d.name).join(', ')})`;
    const axis = new Vector3();
    const turn = new Quaternion();
    const out = [];
    for (let p = 0; p < 10; ++p) {
      const rotations = drivers.map(() => {
        axis.set(next() * 2 - 1, next() * 2 - 1, next() * 2 - 1);
        if (axis.lengthSq() < 1e-6) axis.set(0, 1, 0);
        axis.normalize();
        return { axis: axis.clone(), angle: (next() * 2 - 1) * (150 * Math.PI) / 180 };
      });
      out.push(() => {
        for (const [object, q] of rest) object.quaternion.copy(q);
        drivers.forEach((bone, i) => {
          turn.setFromAxisAngle(rotations[i].axis, rotations[i].angle);
          bone.quaternion.copy(rest.get(bone)).multiply(turn);
        });
      });
    }
    return out;
  }
  let clips = gltf.animations;
  if (kind === 'clip') {
    if (!clipsFile) die('case clip needs CLIPS');
    if (gltf.animations.length !== 0) die('case clip needs a BAKED without animations', 1);
    clips = (await load(clipsFile)).animations;
    if (clips.length === 0) die(`${clipsFile} has no animation`);
  }
  if (clips.length === 0) die('the file has no animation to blend');
  const first = clips[0];
  const second = kind === 'blend' ? (clips[1] ?? first.clone()) : null;
  if (second === first) die('internal: the same clip twice');
  if (second && second.name === first.name) second.name = `${first.name}_later`;
  const a = mixer.clipAction(first);
  a.play();
  let b = null;
  if (second) {
    b = mixer.clipAction(second);
    b.play();
    a.setEffectiveWeight(0.3);
    b.setEffectiveWeight(0.7);
  }
  const offset = clips[1] ? 0 : first.duration / 2;
  described = second ? ` ('${first.name}' 30 % with '${second.name}'${offset ? ` ${offset.toFixed(3)} s later` : ''} 70 %)`
                     : ` ('${first.name}' of ${path.basename(clipsFile)})`;
  const out = [];
  const count = 8;
  for (let p = 0; p < count; ++p) {
    // Instants inside the clip, off its keys (0.37 of a step past each eighth).
    const t = (first.duration * (p + 0.37)) / count;
    out.push(() => {
      for (const [object, q] of rest) object.quaternion.copy(q);
      a.time = t;
      if (b) b.time = (t + offset) % second.duration;
      mixer.update(0);
    });
  }
  return out;
}

// A copy of SCENE with an animation holding every node's TRS at each pose.
function writePosedScene(scene, gltf, poseList, file) {
  const { json, bin } = readGltf(scene);
  withoutTextures(json);
  const objects = nodeObjects(gltf);
  const nodes = json.nodes ?? [];
  if (nodes.length !== gltf.parser.json.nodes.length)
    die(`${scene} has ${nodes.length} nodes, the bake ${gltf.parser.json.nodes.length}`, 1);
  const animated = [];
  for (let n = 0; n < nodes.length; ++n) if (objects.has(n)) animated.push(n);
  const values = { translation: [], rotation: [], scale: [] };
  for (const pose of poseList) {
    pose();
    for (const n of animated) {
      const o = objects.get(n);
      values.translation.push(o.position.x, o.position.y, o.position.z);
      values.rotation.push(o.quaternion.x, o.quaternion.y, o.quaternion.z, o.quaternion.w);
      values.scale.push(o.scale.x, o.scale.y, o.scale.z);
    }
  }
  // An animated node must not have a matrix (glTF 2.0 §3.7.3): its TRS as three decomposed it.
  for (const n of animated) {
    if (!nodes[n].matrix) continue;
    const o = objects.get(n);
    delete nodes[n].matrix;
    nodes[n].translation = o.position.toArray();
    nodes[n].rotation = o.quaternion.toArray();
    nodes[n].scale = o.scale.toArray();
  }
  json.accessors ??= [];
  json.bufferViews ??= [];
  const chunks = [bin];
  let size = bin.length;
  const addAccessor = (floats, type, minMax) => {
    const pad = (4 - (size % 4)) % 4;
    chunks.push(Buffer.alloc(pad));
    size += pad;
    const data = Buffer.from(new Float32Array(floats).buffer);
    json.bufferViews.push({ buffer: 0, byteOffset: size, byteLength: data.length });
    chunks.push(data);
    size += data.length;
    const width = { SCALAR: 1, VEC3: 3, VEC4: 4 }[type];
    const accessor = { bufferView: json.bufferViews.length - 1, componentType: 5126,
                       count: floats.length / width, type };
    if (minMax) Object.assign(accessor, { min: [Math.min(...floats)], max: [Math.max(...floats)] });
    json.accessors.push(accessor);
    return json.accessors.length - 1;
  };
  const times = poseList.map((_, i) => i);
  const input = addAccessor(times, 'SCALAR', true);
  const animation = { name: 'runtime_poses', samplers: [], channels: [] };
  for (const [pathName, type, width] of [['translation', 'VEC3', 3], ['rotation', 'VEC4', 4], ['scale', 'VEC3', 3]]) {
    animated.forEach((n, k) => {
      const floats = [];
      for (let p = 0; p < poseList.length; ++p) {
        const at = (p * animated.length + k) * width;
        floats.push(...values[pathName].slice(at, at + width));
      }
      animation.samplers.push({ input, output: addAccessor(floats, type, false), interpolation: 'LINEAR' });
      animation.channels.push({ sampler: animation.samplers.length - 1, target: { node: n, path: pathName } });
    });
  }
  json.animations = [...(json.animations ?? []), animation];
  const all = Buffer.concat(chunks);
  json.buffers = [{ byteLength: all.length }];
  writeFileSync(file, glb(json, all));
  return times;
}

// --- the check ---------------------------------------------------------------

async function pose(bulge, baked, scene, kind, work, limitText, clipsFile) {
  const limit = Number(limitText);
  const gltf = await load(baked);
  const updater = createBulgeUpdater(gltf);
  if (updater.targets.length === 0) die(`${baked}: no mesh with a bulgekit record`, 1);
  const poseList = await poses(gltf, kind, clipsFile, updater);
  mkdirSync(work, { recursive: true });
  const posed = path.join(work, 'posed.glb');
  const times = writePosedScene(scene, gltf, poseList, posed);
  // The project of SCENE: the nearest folder at or above it with a misc_data/ folder.
  let project = path.dirname(path.resolve(scene));
  while (!existsSync(path.join(project, 'misc_data')) && path.dirname(project) !== project)
    project = path.dirname(project);
  const args = ['deform', posed, '--project', project, '--animation', 'runtime_poses'];
  for (const t of times) args.push('--time', String(t));
  args.push('-o', path.join(work, 'pose_##.obj'));
  try {
    execFileSync(bulge, args, { stdio: ['ignore', 'ignore', 'pipe'] });
  } catch (e) {
    die(`bulge deform failed: ${e.stderr}`, 1);
  }
  const meshes = meshesByName(gltf);
  const v = new Vector3();
  let largest = 0;
  let largestBulge = 0;
  let largestAmount = 0;
  let compared = 0;
  for (let p = 0; p < poseList.length; ++p) {
    for (const mesh of updater.meshes) mesh.morphTargetInfluences.fill(0);
    poseList[p]();
    gltf.scene.updateMatrixWorld(true);
    updater.update();
    for (const t of updater.targets) largestAmount = Math.max(largestAmount, Math.abs(t.amount));
    const obj = readObj(path.join(work, `pose_${String(p).padStart(2, '0')}.obj`));
    for (const [name, positions] of obj) {
      const mesh = meshes.get(name);
      if (!mesh) die(`${baked}: three.js has no mesh '${name}'`, 1);
      const shown = new Float64Array(mesh.geometry.attributes.position.count * 3);
      if (shown.length !== positions.length)
        die(`${name}: three.js has ${shown.length / 3} vertices, the OBJ ${positions.length / 3}`, 1);
      worldPositions(mesh, shown, v);
      for (let k = 0; k < shown.length; k += 3) {
        largest = Math.max(largest, Math.hypot(shown[k] - positions[k], shown[k + 1] - positions[k + 1],
                                               shown[k + 2] - positions[k + 2]));
      }
      compared += shown.length / 3;
      if (updater.meshes.includes(mesh)) {
        const saved = [...mesh.morphTargetInfluences];
        mesh.morphTargetInfluences.fill(0);
        const skinned = new Float64Array(shown.length);
        worldPositions(mesh, skinned, v);
        saved.forEach((w, k) => (mesh.morphTargetInfluences[k] = w));
        for (let k = 0; k < shown.length; k += 3) {
          largestBulge = Math.max(largestBulge, Math.hypot(shown[k] - skinned[k], shown[k + 1] - skinned[k + 1],
                                                           shown[k + 2] - skinned[k + 2]));
        }
      }
    }
  }
  if (compared === 0) die(`${baked}: no vertex compared`, 1);
  if (largestAmount === 0 || largestBulge === 0) die(`${baked}: '${kind}': no bulge moves any vertex`, 1);
  const fraction = largest / largestBulge;
  console.log(`${path.basename(baked)} '${kind}'${described}: ${poseList.length} poses, ${updater.targets.length} bulge ` +
              `targets, largest difference from bulge deform ${largest.toExponential(3)} = ` +
              `${(fraction * 100).toFixed(4)} % of the largest bulge displacement ` +
              `${largestBulge.toExponential(3)} (limit ${(limit * 100).toFixed(2)} %)`);
  process.exit(fraction <= limit ? 0 : 1);
}

// Bytes V8's sampling heap profiler attributes to functions of `file` while `work` runs.
async function sampledBytes(work, file) {
  const session = new inspector.Session();
  session.connect();
  const post = (method, params) => new Promise((resolve, reject) =>
    session.post(method, params, (error, result) => (error ? reject(error) : resolve(result))));
  await post('HeapProfiler.enable');
  // Garbage too: by default the profile keeps only what is still alive when it stops.
  await post('HeapProfiler.startSampling', { samplingInterval: 64, includeObjectsCollectedByMajorGC: true,
                                             includeObjectsCollectedByMinorGC: true });
  work();
  const { profile } = await post('HeapProfiler.stopSampling');
  session.disconnect();
  let bytes = 0;
  const visit = (node, inside) => {
    const here = inside || node.callFrame.url.endsWith(file);
    if (here) bytes += node.selfSize;
    for (const child of node.children) visit(child, here);
  };
  visit(profile.head, false);
  return bytes;
}

async function allocations(baked) {
  const gltf = await load(baked);
  const updater = createBulgeUpdater(gltf);
  if (updater.targets.length === 0) die(`${baked}: no mesh with a bulgekit record`, 1);
  for (const t of updater.targets) t.driver.rotateY(1.2);  // bent: every branch of the formula runs
  gltf.scene.updateMatrixWorld(true);
  // Warm: optimised before measuring. V8's interpreter boxes every double it computes;
  // the optimised code is what a page runs frame after frame.
  for (let i = 0; i < 100000; ++i) updater.update();
  const calls = 100000;
  const bytes = await sampledBytes(() => {
    for (let i = 0; i < calls; ++i) updater.update();
  }, runtimeFile);
  // The control: the same measure on this file's own loop that makes a Matrix4 a call and
  // drops it, as an update() that allocated temporaries would.
  let sink = null;
  const control = await sampledBytes(() => {
    for (let i = 0; i < calls; ++i) sink = new Matrix4().makeRotationY(i);
  }, fileURLToPath(import.meta.url));
  if (!sink) die('internal: the control made nothing');
  console.log(`${path.basename(baked)}: ${calls} update() calls of ${updater.targets.length} targets: ` +
              `${bytes} bytes sampled in the runtime (a loop dropping a Matrix4 a call: ${control} bytes)`);
  // The smallest thing V8 allocates is 16 bytes (a boxed double): one a call would sample
  // as about 16 bytes a call. What stays, a few KB whatever the number of calls, is V8
  // compiling the loop that calls update(), once.
  if (control < 16 * calls) die(`the heap profiler saw too little of the control loop (${control} bytes)`, 1);
  process.exit(bytes < calls / 2 ? 0 : 1);
}

const [mode, ...args] = process.argv.slice(2);
if (mode === 'pose' && (args.length === 6 || args.length === 7)) {
  await pose(...args);
} else if (mode === 'allocations' && args.length === 1) {
  await allocations(args[0]);
} else {
  die('usage: runtime_check.mjs pose BULGE BAKED SCENE CASE WORK LIMIT [CLIPS] | allocations BAKED');
}
