#!/usr/bin/env node
// What three.js shows of a glTF file, for the tests that compare it with `bulge deform`:
// three's own GLTFLoader, AnimationMixer and SkinnedMesh.getVertexPosition, in node.
//
//   node tests/tools/three_check.mjs animations FILE
//       every animation's name, one a line
//   node tests/tools/three_check.mjs times FILE ANIMATION COUNT
//       COUNT instants spread evenly over [0, duration] of ANIMATION, one a line
//   node tests/tools/three_check.mjs compare FILE ANIMATION COUNT OBJ_PATTERN LIMIT
//       plays ANIMATION to each of those instants, takes every vertex's world position
//       (getVertexPosition, then the mesh's world matrix) and compares it with the OBJ
//       `bulge deform` wrote for that instant (OBJ_PATTERN with its run of '#' replaced
//       by the instant's index). It prints the largest difference as a fraction of the
//       largest bulge displacement (the largest world-space distance, over every vertex
//       and instant, between the file as played and the file with every morph weight 0);
//       fails when that fraction exceeds LIMIT at any instant, or when no bulge moves.
//       ANIMATION "-" is the rest pose (no animation, one instant). LIMIT "abs:D" is an
//       absolute distance D in scene units instead (for files without bulges).
//   node tests/tools/three_check.mjs targets BAKED SOURCE MAX_RATIO
//       fails unless BAKED is at most MAX_RATIO times the size of SOURCE and every
//       morph target that moves fewer than half of its primitive's vertices is sparse
//       (its POSITION and its NORMAL accessor).
//
// OBJ objects are matched to three's meshes by name, "MESH[PRIMITIVE]" as bulge writes them.
// Images and textures are dropped before loading (node has no image decoder; geometry
// does not depend on them). Exit status: 0 pass, 1 fail, 2 usage or unreadable input.
import { statSync } from 'node:fs';
import { AnimationMixer, LoopOnce } from 'three';
import { die, loadWithThree as load, meshesByName, readObj, worldPositions } from './three_gltf.mjs';

function times(gltf, animation, count) {
  if (animation === '-') return [0];
  const clip = gltf.animations.find((c) => c.name === animation);
  if (!clip) die(`no animation '${animation}'`);
  const out = [];
  for (let i = 0; i < count; ++i) out.push(count === 1 ? 0 : (clip.duration * i) / (count - 1));
  return out;
}

function numbered(pattern, index) {
  return pattern.replace(/#+/, (run) => String(index).padStart(run.length, '0'));
}

async function compare(file, animation, count, pattern, limitText) {
  const absolute = limitText.startsWith('abs:');
  const limit = Number(absolute ? limitText.slice(4) : limitText);
  const { gltf } = await load(file);
  const instants = times(gltf, animation, count);
  const meshes = meshesByName(gltf);
  const mixer = new AnimationMixer(gltf.scene);
  if (animation !== '-') {
    const action = mixer.clipAction(gltf.animations.find((c) => c.name === animation));
    action.setLoop(LoopOnce, 1);
    action.clampWhenFinished = true;
    action.play();
  }
  let largestBulge = 0;
  const differences = [];
  let vertices = 0;
  for (let i = 0; i < instants.length; ++i) {
    mixer.setTime(instants[i]);
    gltf.scene.updateMatrixWorld(true);
    const obj = readObj(numbered(pattern, i));
    let worst = 0;
    for (const [name, positions] of obj) {
      const mesh = meshes.get(name);
      if (!mesh) die(`${file}: three.js has no mesh '${name}' (it has ${[...meshes.keys()].join(', ')})`, 1);
      const shown = worldPositions(mesh);
      if (shown.length !== positions.length)
        die(`${name}: three.js has ${shown.length / 3} vertices, the OBJ ${positions.length / 3}`, 1);
      vertices += shown.length / 3;
      for (let k = 0; k < shown.length; k += 3) {
        worst = Math.max(worst, Math.hypot(shown[k] - positions[k], shown[k + 1] - positions[k + 1],
                                           shown[k + 2] - positions[k + 2]));
      }
      if (mesh.morphTargetInfluences && mesh.morphTargetInfluences.length) {
        const saved = [...mesh.morphTargetInfluences];
        mesh.morphTargetInfluences.fill(0);
        const skinned = worldPositions(mesh);
        saved.forEach((w, k) => (mesh.morphTargetInfluences[k] = w));
        for (let k = 0; k < shown.length; k += 3) {
          largestBulge = Math.max(largestBulge, Math.hypot(shown[k] - skinned[k],
                                                           shown[k + 1] - skinned[k + 1],
                                                           shown[k + 2] - skinned[k + 2]));
        }
      }
    }
    differences.push(worst);
  }
  if (vertices === 0) die(`${file}: no vertex compared`, 1);
  const largest = Math.max(...differences);
  const at = instants[differences.indexOf(largest)];
  if (absolute) {
    console.log(`${file}: '${animation}', ${instants.length} instants: largest difference from ` +
                `bulge deform ${largest.toExponential(3)} at t = ${at.toFixed(4)} s (limit ${limit})`);
    process.exit(largest <= limit ? 0 : 1);
  }
  if (largestBulge === 0) die(`${file}: no bulge moves any vertex in '${animation}'`, 1);
  const fraction = largest / largestBulge;
  console.log(`${file}: '${animation}', ${instants.length} instants: largest difference from ` +
              `bulge deform ${largest.toExponential(3)} at t = ${at.toFixed(4)} s, ` +
              `${(fraction * 100).toFixed(4)} % of the largest bulge displacement ` +
              `${largestBulge.toExponential(3)} (limit ${(limit * 100).toFixed(2)} %)`);
  process.exit(fraction <= limit ? 0 : 1);
}

async function targets(baked, source, maxRatio) {
  const ratio = statSync(baked).size / statSync(source).size;
  let failed = ratio > maxRatio;
  console.log(`${baked}: ${ratio.toFixed(4)} times the size of ${source} (limit ${maxRatio})`);
  const { gltf, json } = await load(baked);
  let sparse = 0;
  let checked = 0;
  for (const [name, mesh] of meshesByName(gltf)) {
    const association = gltf.parser.associations.get(mesh);
    const primitive = json.meshes[association.meshes].primitives[association.primitives ?? 0];
    const names = json.meshes[association.meshes].extras?.targetNames ?? [];
    const morphs = mesh.geometry.morphAttributes.position ?? [];
    morphs.forEach((attribute, t) => {
      if (!String(names[t] ?? '').startsWith('bulge_')) return;
      let moved = 0;
      for (let v = 0; v < attribute.count; ++v) {
        if (attribute.getX(v) !== 0 || attribute.getY(v) !== 0 || attribute.getZ(v) !== 0) ++moved;
      }
      // Both attributes: a NORMAL accessor, when the target has one, must be sparse too.
      const sparseOrEmpty = (index) => index === undefined || json.accessors[index].sparse !== undefined ||
        json.accessors[index].bufferView === undefined;
      const isSparse = sparseOrEmpty(primitive.targets[t].POSITION) && sparseOrEmpty(primitive.targets[t].NORMAL);
      ++checked;
      if (isSparse) ++sparse;
      if (moved * 2 < attribute.count && !isSparse) {
        console.log(`${baked}: ${name} target ${names[t]} moves ${moved} of ${attribute.count} vertices but is dense`);
        failed = true;
      }
    });
  }
  console.log(`${baked}: ${checked} bulge targets, ${sparse} sparse`);
  if (checked === 0) {
    console.log(`${baked}: no bulge target`);
    failed = true;
  }
  process.exit(failed ? 1 : 0);
}

const [mode, ...args] = process.argv.slice(2);
if (mode === 'animations' && args.length === 1) {
  const { gltf } = await load(args[0]);
  for (const clip of gltf.animations) console.log(clip.name);
} else if (mode === 'times' && args.length === 3) {
  const { gltf } = await load(args[0]);
  for (const t of times(gltf, args[1], Number(args[2]))) console.log(t.toPrecision(17));
} else if (mode === 'compare' && args.length === 5) {
  await compare(args[0], args[1], Number(args[2]), args[3], args[4]);
} else if (mode === 'targets' && args.length === 3) {
  await targets(args[0], args[1], Number(args[2]));
} else {
  die('usage: three_check.mjs animations FILE | times FILE ANIMATION COUNT | ' +
      'compare FILE ANIMATION COUNT OBJ_PATTERN LIMIT | targets BAKED SOURCE MAX_RATIO');
}
