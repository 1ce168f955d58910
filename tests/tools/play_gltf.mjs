#!/usr/bin/env node
// Loads a baked .glb with three.js's GLTFLoader in node (no browser) and plays
// one of its animations with an AnimationMixer, as a viewer would.
//
//   node tests/tools/play_gltf.mjs FILE.glb ANIMATION_INDEX
//
// Prints one line per sampled instant: "t=T bones=N weight=W y=Y", W the
// largest morph-target influence of any skinned mesh and Y the world height of
// the first skinned mesh's first bone, then "max_weight=W". Exit 0 when the
// file loads, has a skinned mesh with morph targets and the animation exists;
// 1 otherwise.
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const modules = path.join(here, '..', '..', 'node_modules', 'three');
const THREE = await import(pathToFileURL(path.join(modules, 'build', 'three.module.js')).href);
const { GLTFLoader } = await import(
  pathToFileURL(path.join(modules, 'examples', 'jsm', 'loaders', 'GLTFLoader.js')).href);

const [file, indexText] = process.argv.slice(2);
const bytes = await readFile(file);
const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
const gltf = await new Promise((resolve, reject) =>
  new GLTFLoader().parse(buffer, '', resolve, reject)).catch((e) => {
  console.log(`${file}: GLTFLoader failed: ${e && e.message ? e.message : e}`);
  process.exit(1);
});

const skinned = [];
gltf.scene.traverse((o) => { if (o.isSkinnedMesh) skinned.push(o); });
const morphed = skinned.filter((m) => m.morphTargetInfluences && m.morphTargetInfluences.length);
if (morphed.length === 0) {
  console.log(`${file}: no skinned mesh with morph targets (${skinned.length} skinned meshes)`);
  process.exit(1);
}
const clip = gltf.animations[Number(indexText)];
if (!clip) {
  console.log(`${file}: no animation ${indexText} of ${gltf.animations.length}`);
  process.exit(1);
}
const mixer = new THREE.AnimationMixer(gltf.scene);
mixer.clipAction(clip).play();
let maxWeight = 0;
const steps = 8;
let previous = 0;
for (let i = 0; i <= steps; ++i) {
  const t = (clip.duration * i) / steps;
  mixer.update(t - previous);
  previous = t;
  gltf.scene.updateMatrixWorld(true);
  let weight = 0;
  for (const m of morphed) for (const w of m.morphTargetInfluences) weight = Math.max(weight, w);
  maxWeight = Math.max(maxWeight, weight);
  const bone = skinned[0].skeleton.bones[0];
  const y = new THREE.Vector3().setFromMatrixPosition(bone.matrixWorld).y;
  console.log(`t=${t.toFixed(3)} bones=${skinned[0].skeleton.bones.length} weight=${weight.toFixed(4)} y=${y.toFixed(4)}`);
}
console.log(`max_weight=${maxWeight.toFixed(4)}`);
