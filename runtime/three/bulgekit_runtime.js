// bulgekit's three.js runtime: live bulges from the bake's runtime record.
//
// A bake (`bulge bake`) writes, on every mesh it adds bulge morph targets to,
// `mesh.extras.bulgekit` (docs/runtime.md): for each target the driver joint,
// its parent, their inverse bind matrices, the driver's bone axis, the factor,
// the angle and the weight scale. three's GLTFLoader copies a glTF mesh's extras
// into the `userData` of every THREE.Mesh it makes for one of the mesh's
// primitives. This module finds those meshes and sets their morph influences
// from the bones as they are now, with the deformer's own formula, whatever
// moved them (an AnimationMixer blending clips, IK, a hand-set rotation).
//
//   import { createBulgeUpdater } from './bulgekit_runtime.js';
//   const bulges = createBulgeUpdater(gltf);   // once, after GLTFLoader
//   // each frame:
//   mixer.update(dt);                          // and/or IK, manual posing
//   gltf.scene.updateMatrixWorld();            // the bones' world matrices
//   bulges.update();                           // every bulge influence
//   renderer.render(scene, camera);
//
// update() allocates nothing: every temporary is made by createBulgeUpdater.
// It depends on nothing but three.
import { Matrix4, Vector3 } from 'three';

export const RUNTIME_RECORD_VERSION = 1;

const DEGREES = 180 / Math.PI;

// The JSON of the glTF file behind `gltf` (GLTFLoader keeps it as parser.json).
function gltfJson(gltf) {
  return gltf && gltf.parser && gltf.parser.json ? gltf.parser.json : null;
}

function matrixFromRecord(values, what) {
  if (!Array.isArray(values) || values.length !== 16 || !values.every(Number.isFinite))
    throw new Error(`bulgekit runtime: ${what} is not 16 numbers`);
  return new Matrix4().fromArray(values);
}

// The bone of glTF node `node` in `mesh`'s skeleton: skin.joints[k] is bones[k].
function boneOf(mesh, json, skin, node, what) {
  const joints = json && json.skins && json.skins[skin] ? json.skins[skin].joints : null;
  const k = joints ? joints.indexOf(node) : -1;
  if (k < 0 || !mesh.skeleton || !mesh.skeleton.bones[k])
    throw new Error(`bulgekit runtime: ${mesh.name}: ${what} (node ${node}) is not a joint of skin ${skin}`);
  return mesh.skeleton.bones[k];
}

// One target of one THREE.Mesh, with its temporaries.
function makeTarget(mesh, json, record, index) {
  const where = `${mesh.name}: extras.bulgekit.targets[${index}]`;
  if (!Number.isInteger(record.target) || record.target < 0 ||
      record.target >= mesh.morphTargetInfluences.length)
    throw new Error(`bulgekit runtime: ${where}: target ${record.target} is not a morph target of the mesh`);
  const hasParent = record.driver_parent !== null && record.driver_parent !== undefined;
  const hasAxis = record.axis !== null && record.axis !== undefined;
  if (hasAxis && (!Array.isArray(record.axis) || record.axis.length !== 3))
    throw new Error(`bulgekit runtime: ${where}: axis is not 3 numbers`);
  for (const key of ['factor', 'angle', 'scale']) {
    if (!Number.isFinite(record[key])) throw new Error(`bulgekit runtime: ${where}: ${key} is not a number`);
  }
  return {
    mesh,
    influences: mesh.morphTargetInfluences,
    target: record.target,
    driver: boneOf(mesh, json, record.skin, record.driver, `${where}: driver`),
    parent: hasParent ? boneOf(mesh, json, record.skin, record.driver_parent, `${where}: driver_parent`) : null,
    driverInverseBind: matrixFromRecord(record.driver_inverse_bind, `${where}: driver_inverse_bind`),
    parentInverseBind: hasParent ? matrixFromRecord(record.parent_inverse_bind, `${where}: parent_inverse_bind`)
                                 : null,
    axis: hasAxis ? new Vector3().fromArray(record.axis).normalize() : null,
    factor: record.factor,
    angle: record.angle,
    scale: record.scale,
    bend: 0.5,    // φ of the last update, degrees (a double from the start: stored in place)
    amount: 0.5,  // A of the last update
  };
}

// Scratch shared by every target of one updater.
function makeScratch() {
  return { s: new Matrix4(), p: new Matrix4(), q: new Float64Array(9), x: new Float64Array(9),
           y: new Float64Array(9), h: new Float64Array(9), v: new Float64Array(3), w: new Float64Array(3),
           angle: new Float64Array(1) };
}

function det3(m) {
  return m[0] * (m[4] * m[8] - m[7] * m[5]) - m[3] * (m[1] * m[8] - m[7] * m[2]) +
         m[6] * (m[1] * m[5] - m[4] * m[2]);
}

// Inverse of the 3x3 `m` (column-major) into `out`; false when singular.
function invert3(m, out) {
  const d = det3(m);
  if (!(Math.abs(d) > 1e-300) || !Number.isFinite(d)) return false;
  out[0] = (m[4] * m[8] - m[5] * m[7]) / d;
  out[1] = (m[2] * m[7] - m[1] * m[8]) / d;
  out[2] = (m[1] * m[5] - m[2] * m[4]) / d;
  out[3] = (m[5] * m[6] - m[3] * m[8]) / d;
  out[4] = (m[0] * m[8] - m[2] * m[6]) / d;
  out[5] = (m[2] * m[3] - m[0] * m[5]) / d;
  out[6] = (m[3] * m[7] - m[4] * m[6]) / d;
  out[7] = (m[1] * m[6] - m[0] * m[7]) / d;
  out[8] = (m[0] * m[4] - m[1] * m[3]) / d;
  return true;
}

// The angle of the rotation nearest to the 3x3 `q` (column-major), as the
// deformer takes it (docs/deformer.md): the orthogonal polar factor O, by
// Newton's iteration X <- (X + X^-T) / 2; when det q < 0 (O a reflection),
// O · (I - 2 v vᵀ) with v the singular direction of q's smallest singular
// value (an eigenvector of H = Oᵀ q, by inverse iteration): the deformer's
// U · diag(1, 1, -1) · Vᵀ.
function wholeAngle(q, sc) {
  sc.angle[0] = 0;
  const x = sc.x;
  const y = sc.y;
  for (let i = 0; i < 9; ++i) x[i] = q[i];
  for (let iteration = 0; iteration < 100; ++iteration) {
    if (!invert3(x, y)) return;
    let change = 0;
    for (let c = 0; c < 3; ++c) {
      for (let r = 0; r < 3; ++r) {
        const next = (x[c * 3 + r] + y[r * 3 + c]) / 2;  // X^-T(r, c) = X^-1(c, r)
        change = Math.max(change, Math.abs(next - x[c * 3 + r]));
        sc.h[c * 3 + r] = next;
      }
    }
    for (let i = 0; i < 9; ++i) x[i] = sc.h[i];
    if (change < 1e-15) break;
  }
  if (det3(q) < 0) {
    const h = sc.h;  // H = Oᵀ q
    for (let c = 0; c < 3; ++c) {
      for (let r = 0; r < 3; ++r) {
        h[c * 3 + r] = x[r * 3] * q[c * 3] + x[r * 3 + 1] * q[c * 3 + 1] + x[r * 3 + 2] * q[c * 3 + 2];
      }
    }
    if (!invert3(h, y)) return;
    const v = sc.v;
    v[0] = 0.577; v[1] = 0.578; v[2] = 0.579;
    for (let iteration = 0; iteration < 100; ++iteration) {
      const a = y[0] * v[0] + y[3] * v[1] + y[6] * v[2];
      const b = y[1] * v[0] + y[4] * v[1] + y[7] * v[2];
      const c = y[2] * v[0] + y[5] * v[1] + y[8] * v[2];
      const size = Math.sqrt(a * a + b * b + c * c);
      if (!(size > 0)) return;
      v[0] = a / size; v[1] = b / size; v[2] = c / size;
    }
    const w = sc.w;  // O v
    for (let r = 0; r < 3; ++r) w[r] = x[r] * v[0] + x[3 + r] * v[1] + x[6 + r] * v[2];
    for (let c = 0; c < 3; ++c) for (let r = 0; r < 3; ++r) x[c * 3 + r] -= 2 * w[r] * v[c];
  }
  // Column-major: R(r, c) = x[c * 3 + r]. sin = |vee(R - Rᵀ)| / 2, cos = (trace - 1) / 2.
  const sx = x[5] - x[7];  // R(2,1) - R(1,2)
  const sy = x[6] - x[2];  // R(0,2) - R(2,0)
  const sz = x[1] - x[3];  // R(1,0) - R(0,1)
  sc.angle[0] = Math.atan2(Math.sqrt(sx * sx + sy * sy + sz * sz), x[0] + x[4] + x[8] - 1) * DEGREES;
}

// φ of one target into t.bend, from the bones' matrixWorld as they are now.
// Results go into fields and typed arrays, never out as return values: V8
// boxes a double returned from a call that it does not inline.
function bendOf(t, scratch, meshInverse) {
  t.bend = 0;
  const s = scratch.s;
  s.multiplyMatrices(t.driver.matrixWorld, t.driverInverseBind);  // S_D
  const p = scratch.p;
  if (t.parent) {
    p.multiplyMatrices(t.parent.matrixWorld, t.parentInverseBind).invert();  // inverse(S_P)
  } else {
    p.copy(meshInverse);  // the skinning matrices' own inverse(mesh world), which S_P cancels
  }
  s.premultiply(p);
  const e = s.elements;
  const q = scratch.q;
  q[0] = e[0]; q[1] = e[1]; q[2] = e[2];
  q[3] = e[4]; q[4] = e[5]; q[5] = e[6];
  q[6] = e[8]; q[7] = e[9]; q[8] = e[10];
  for (let i = 0; i < 9; ++i) if (!Number.isFinite(q[i])) return;
  if (!t.axis) {
    wholeAngle(q, scratch);
    t.bend = scratch.angle[0];
    return;
  }
  const a = t.axis;
  const bx = q[0] * a.x + q[3] * a.y + q[6] * a.z;
  const by = q[1] * a.x + q[4] * a.y + q[7] * a.z;
  const bz = q[2] * a.x + q[5] * a.y + q[8] * a.z;
  const cx = a.y * bz - a.z * by;
  const cy = a.z * bx - a.x * bz;
  const cz = a.x * by - a.y * bx;
  t.bend = Math.atan2(Math.sqrt(cx * cx + cy * cy + cz * cz), a.x * bx + a.y * by + a.z * bz) * DEGREES;
}

// A = factor · clamp(φ / angle, 0, 1), and A = factor when angle is 0.
export function bulgeAmount(bendDegrees, factor, angleDegrees) {
  if (angleDegrees === 0) return factor;
  return factor * Math.min(Math.max(bendDegrees / angleDegrees, 0), 1);
}

// Finds every THREE.Mesh under `gltf.scene` (or under `root`) whose userData
// holds a bulgekit runtime record of version 1 and returns
//   { targets, meshes, update() }
// where update() sets each record's morphTargetInfluences[target] to
// A · scale from the bones' current matrixWorld (call updateMatrixWorld on
// the scene first, after the mixer, IK or manual posing), and `targets` lists
// per target { mesh, target, bend, amount } as of the last update. `json`,
// the glTF JSON (default gltf.parser.json), maps node indices to bones.
// Throws an Error naming the mesh and the field when a record is malformed
// or of another version.
export function createBulgeUpdater(gltf, { root = gltf.scene, json = gltfJson(gltf) } = {}) {
  const targets = [];
  const meshes = [];
  root.traverse((object) => {
    const record = object.isMesh && object.userData ? object.userData.bulgekit : undefined;
    if (record === undefined) return;
    if (!record || record.version !== RUNTIME_RECORD_VERSION || !Array.isArray(record.targets))
      throw new Error(`bulgekit runtime: ${object.name}: extras.bulgekit is not a version ` +
                      `${RUNTIME_RECORD_VERSION} record (version ${record && record.version})`);
    if (!object.isSkinnedMesh || !object.morphTargetInfluences)
      throw new Error(`bulgekit runtime: ${object.name}: a bulgekit record on a mesh without skin or morph targets`);
    meshes.push(object);
    record.targets.forEach((target, index) => targets.push(makeTarget(object, json, target, index)));
  });
  const scratch = makeScratch();
  const meshInverse = new Matrix4();
  let inverseOf = null;
  return {
    targets,
    meshes,
    update() {
      for (let i = 0; i < targets.length; ++i) {
        const t = targets[i];
        if (!t.parent && inverseOf !== t.mesh) {
          meshInverse.copy(t.mesh.matrixWorld).invert();
          inverseOf = t.mesh;
        }
        bendOf(t, scratch, meshInverse);
        // bulgeAmount, written out (a call's double result would be boxed).
        t.amount = t.angle === 0 ? t.factor : t.factor * Math.min(Math.max(t.bend / t.angle, 0), 1);
        t.influences[t.target] = t.amount * t.scale;
      }
      inverseOf = null;
    },
  };
}
