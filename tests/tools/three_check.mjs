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
import { readFileSync, statSync } from 'node:fs';
import path from 'node:path';
import { AnimationMixer, LoopOnce, Vector3 } from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

function die(message, code = 2) {
  console.error(`three_check: ${message}`);
  process.exit(code);
}

function glb(json, bin) {
  let text = Buffer.from(JSON.stringify(json), 'utf8');
  text = Buffer.concat([text, Buffer.alloc((4 - (text.length % 4)) % 4, 0x20)]);
  const binPadded = Buffer.concat([bin, Buffer.alloc((4 - (bin.length % 4)) % 4, 0)]);
  const out = Buffer.alloc(12 + 8 + text.length + (bin.length ? 8 + binPadded.length : 0));
  out.writeUInt32LE(0x46546c67, 0);
  out.writeUInt32LE(2, 4);
  out.writeUInt32LE(out.length, 8);
  out.writeUInt32LE(text.length, 12);
  out.writeUInt32LE(0x4e4f534a, 16);
  text.copy(out, 20);
  if (bin.length) {
    out.writeUInt32LE(binPadded.length, 20 + text.length);
    out.writeUInt32LE(0x004e4942, 24 + text.length);
    binPadded.copy(out, 28 + text.length);
  }
  return out.buffer.slice(out.byteOffset, out.byteOffset + out.length);
}

// The file as one GLB (a .gltf's buffers, external or data URIs, merged into its BIN
// chunk: three's loader fetches URIs, which node cannot), with images, textures and
// texture references removed.
function asGlbWithoutTextures(file, bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let json;
  let bin;
  if (bytes.length >= 12 && view.getUint32(0, true) === 0x46546c67) {
    const jsonLength = view.getUint32(12, true);
    json = JSON.parse(Buffer.from(bytes.subarray(20, 20 + jsonLength)).toString('utf8'));
    const at = 20 + jsonLength;
    bin = at + 8 <= bytes.length ? Buffer.from(bytes.subarray(at + 8, at + 8 + view.getUint32(at, true)))
                                 : Buffer.alloc(0);
  } else {
    json = JSON.parse(Buffer.from(bytes).toString('utf8'));
    const parts = [];
    const offsets = [];
    let size = 0;
    for (const buffer of json.buffers ?? []) {
      let data;
      if (buffer.uri?.startsWith('data:')) {
        data = Buffer.from(buffer.uri.slice(buffer.uri.indexOf(',') + 1), 'base64');
      } else {
        data = readFileSync(path.resolve(path.dirname(file), decodeURIComponent(buffer.uri)));
      }
      const pad = (4 - (size % 4)) % 4;
      parts.push(Buffer.alloc(pad), data);
      size += pad;
      offsets.push(size);
      size += data.length;
    }
    bin = Buffer.concat(parts);
    for (const bufferView of json.bufferViews ?? []) {
      bufferView.byteOffset = (bufferView.byteOffset ?? 0) + offsets[bufferView.buffer];
      bufferView.buffer = 0;
    }
    if (json.buffers?.length) json.buffers = [{ byteLength: bin.length }];
  }
  delete json.images;
  delete json.textures;
  delete json.samplers;
  for (const material of json.materials ?? []) {
    for (const key of Object.keys(material)) if (key.endsWith('Texture')) delete material[key];
    const pbr = material.pbrMetallicRoughness;
    if (pbr) for (const key of Object.keys(pbr)) if (key.endsWith('Texture')) delete pbr[key];
  }
  return glb(json, bin);
}

function rawJson(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (view.getUint32(0, true) !== 0x46546c67) return JSON.parse(Buffer.from(bytes).toString('utf8'));
  return JSON.parse(Buffer.from(bytes.subarray(20, 20 + view.getUint32(12, true))).toString('utf8'));
}

async function load(file) {
  let bytes;
  try {
    bytes = readFileSync(file);
  } catch (e) {
    die(`cannot read '${file}': ${e.message}`);
  }
  const buffer = asGlbWithoutTextures(file, bytes);
  const loader = new GLTFLoader();
  const gltf = await new Promise((resolve, reject) => loader.parse(buffer, '', resolve, reject)).catch(
    (e) => die(`${file}: GLTFLoader failed: ${e?.message ?? e}`));
  return { gltf, json: rawJson(bytes) };
}

function times(gltf, animation, count) {
  if (animation === '-') return [0];
  const clip = gltf.animations.find((c) => c.name === animation);
  if (!clip) die(`no animation '${animation}'`);
  const out = [];
  for (let i = 0; i < count; ++i) out.push(count === 1 ? 0 : (clip.duration * i) / (count - 1));
  return out;
}

// Every mesh three made for a glTF primitive, by the name bulge gives it.
function meshesByName(gltf, json) {
  const out = new Map();
  gltf.scene.traverse((object) => {
    if (!object.isMesh) return;
    const association = gltf.parser.associations.get(object);
    if (!association || association.meshes === undefined) return;
    const mesh = json.meshes[association.meshes];
    const name = `${mesh.name || `mesh${association.meshes}`}[${association.primitives ?? 0}]`;
    out.set(name, object);
  });
  return out;
}

function readObj(file) {
  let text;
  try {
    text = readFileSync(file, 'utf8');
  } catch (e) {
    die(`cannot read '${file}': ${e.message}`);
  }
  const objects = new Map();
  let current = null;
  for (const line of text.split('\n')) {
    if (line.startsWith('o ')) {
      current = [];
      objects.set(line.slice(2), current);
    } else if (line.startsWith('v ') && current) {
      const [, x, y, z] = line.split(' ');
      current.push(Number(x), Number(y), Number(z));
    }
  }
  return objects;
}

function worldPositions(mesh) {
  const count = mesh.geometry.attributes.position.count;
  const out = new Float64Array(count * 3);
  const v = new Vector3();
  for (let i = 0; i < count; ++i) {
    mesh.getVertexPosition(i, v);
    v.applyMatrix4(mesh.matrixWorld);
    out[3 * i] = v.x;
    out[3 * i + 1] = v.y;
    out[3 * i + 2] = v.z;
  }
  return out;
}

function numbered(pattern, index) {
  return pattern.replace(/#+/, (run) => String(index).padStart(run.length, '0'));
}

async function compare(file, animation, count, pattern, limitText) {
  const absolute = limitText.startsWith('abs:');
  const limit = Number(absolute ? limitText.slice(4) : limitText);
  const { gltf, json } = await load(file);
  const instants = times(gltf, animation, count);
  const meshes = meshesByName(gltf, json);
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
  for (const [name, mesh] of meshesByName(gltf, json)) {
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
