// Shared by three_check.mjs and runtime_check.mjs: a glTF file loaded by three's own
// GLTFLoader in node, the OBJ files `bulge deform` writes, and world-space vertex positions.
// Not run on its own.
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { Vector3 } from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

// Prints `PROGRAM: MESSAGE` on stderr (PROGRAM: the script run, e.g. three_check) and exits
// with `code` (2: usage or unreadable input, 1: a failed check).
export function die(message, code = 2) {
  console.error(`${path.basename(process.argv[1] ?? 'node', '.mjs')}: ${message}`);
  process.exit(code);
}

// { json, bin } of a .glb or a .gltf (its buffers, data: or external, merged into one BIN:
// three's loader fetches URIs, which node cannot).
export function readGltf(file) {
  let bytes;
  try {
    bytes = readFileSync(file);
  } catch (e) {
    die(`cannot read '${file}': ${e.message}`);
  }
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (bytes.length >= 12 && view.getUint32(0, true) === 0x46546c67) {
    const jsonLength = view.getUint32(12, true);
    const json = JSON.parse(Buffer.from(bytes.subarray(20, 20 + jsonLength)).toString('utf8'));
    const at = 20 + jsonLength;
    const bin = at + 8 <= bytes.length ? Buffer.from(bytes.subarray(at + 8, at + 8 + view.getUint32(at, true)))
                                       : Buffer.alloc(0);
    return { json, bin };
  }
  const json = JSON.parse(bytes.toString('utf8'));
  const parts = [];
  const offsets = [];
  let size = 0;
  for (const buffer of json.buffers ?? []) {
    const data = buffer.uri?.startsWith('data:')
      ? Buffer.from(buffer.uri.slice(buffer.uri.indexOf(',') + 1), 'base64')
      : readFileSync(path.resolve(path.dirname(file), decodeURIComponent(buffer.uri)));
    const pad = (4 - (size % 4)) % 4;
    parts.push(Buffer.alloc(pad), data);
    size += pad;
    offsets.push(size);
    size += data.length;
  }
  for (const bufferView of json.bufferViews ?? []) {
    bufferView.byteOffset = (bufferView.byteOffset ?? 0) + offsets[bufferView.buffer];
    bufferView.buffer = 0;
  }
  const bin = Buffer.concat(parts);
  if (json.buffers?.length) json.buffers = [{ byteLength: bin.length }];
  return { json, bin };
}

// `json` with its images, textures and texture references removed (node has no image
// decoder; geometry does not depend on them).
export function withoutTextures(json) {
  delete json.images;
  delete json.textures;
  delete json.samplers;
  for (const material of json.materials ?? []) {
    for (const key of Object.keys(material)) if (key.endsWith('Texture')) delete material[key];
    const pbr = material.pbrMetallicRoughness;
    if (pbr) for (const key of Object.keys(pbr)) if (key.endsWith('Texture')) delete pbr[key];
  }
  return json;
}

// The GLB (a Buffer) of `json` and its BIN chunk `bin`.
export function glb(json, bin) {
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
  return out;
}

// { gltf, json }: what three's GLTFLoader makes of FILE without its textures, and the
// file's JSON (its buffers merged as readGltf does).
export async function loadWithThree(file) {
  const { json, bin } = readGltf(file);
  const bytes = glb(withoutTextures(json), bin);
  const loader = new GLTFLoader();
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.length);
  const gltf = await new Promise((resolve, reject) => loader.parse(buffer, '', resolve, reject)).catch(
    (e) => die(`${file}: GLTFLoader failed: ${e?.message ?? e}`));
  return { gltf, json };
}

// The vertices of each object of an OBJ file, by object name: a Map of flat [x, y, z, ...].
export function readObj(file) {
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

// Every mesh three made for a glTF primitive, by the name bulge gives it: "MESH[PRIMITIVE]".
export function meshesByName(gltf) {
  const out = new Map();
  gltf.scene.traverse((object) => {
    if (!object.isMesh) return;
    const association = gltf.parser.associations.get(object);
    if (!association || association.meshes === undefined) return;
    const mesh = gltf.parser.json.meshes[association.meshes];
    out.set(`${mesh.name || `mesh${association.meshes}`}[${association.primitives ?? 0}]`, object);
  });
  return out;
}

// Every vertex's world position as three shows it (getVertexPosition, then the mesh's
// world matrix), written into `out` (a flat array of 3 per vertex), which is returned.
export function worldPositions(mesh, out = new Float64Array(mesh.geometry.attributes.position.count * 3),
                               v = new Vector3()) {
  for (let i = 0; i < out.length / 3; ++i) {
    mesh.getVertexPosition(i, v);
    v.applyMatrix4(mesh.matrixWorld);
    out[3 * i] = v.x;
    out[3 * i + 1] = v.y;
    out[3 * i + 2] = v.z;
  }
  return out;
}
