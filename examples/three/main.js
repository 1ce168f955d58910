// The example page of docs/runtime.md: the demo arm's two clips blended by a
// slider, a second slider that bends the elbow by hand on top of the mixer, and
// the biceps bulge following both through runtime/three/bulgekit_runtime.js.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { createBulgeUpdater } from '../../runtime/three/bulgekit_runtime.js';

const $ = (id) => document.getElementById(id);
const status = $('status');
const model = new URLSearchParams(location.search).get('model') ?? '../../bulge-demo/out/arm_bulged.glb';

const renderer = new THREE.WebGLRenderer({ canvas: $('view'), antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x20242a);
// From above: the elbow folds the forearm in the horizontal plane (towards +Z).
const camera = new THREE.PerspectiveCamera(35, 1, 0.01, 10);
camera.position.set(0.08, 1.1, 0.02);
camera.up.set(0, 0, -1);
camera.lookAt(0.08, 0, 0.02);
scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 2.2);
sun.position.set(0.5, 2, 1);
scene.add(sun);

function resize() {
  const { clientWidth: w, clientHeight: h } = renderer.domElement;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize);
resize();

try {
  const gltf = await new GLTFLoader().loadAsync(model);
  scene.add(gltf.scene);
  const bulges = createBulgeUpdater(gltf);
  const clip = (name) => gltf.animations.find((c) => c.name === name);
  const bend = clip('elbow_bend');
  const wave = clip('elbow_wave');
  if (!bend || !wave) throw new Error(`${model} lacks the clips elbow_bend and elbow_wave (run bulge demo)`);
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const actions = [mixer.clipAction(bend), mixer.clipAction(wave)];
  for (const action of actions) action.play();
  const elbow = gltf.scene.getObjectByName('elbow');
  const byHand = new THREE.Quaternion();
  const undoHand = new THREE.Quaternion();
  const minusY = new THREE.Vector3(0, -1, 0);
  const target = bulges.targets[0];
  const clock = new THREE.Clock();
  let time = 0;

  $('time').addEventListener('input', () => {
    time = Number($('time').value);
    $('play').checked = false;
  });

  function frame() {
    const dt = clock.getDelta();
    if ($('play').checked) time = (time + dt) % bend.duration;
    $('time').value = String(time);
    const blend = Number($('blend').value);
    actions[0].setEffectiveWeight(1 - blend);
    actions[1].setEffectiveWeight(blend);
    for (const action of actions) action.time = time;
    // The mixer writes a property only when its value changes: take last frame's hand
    // bend off first, so that the elbow holds the mixer's rotation either way.
    elbow.quaternion.multiply(undoHand);
    mixer.update(0);
    // By hand, on top of what the mixer set: about the elbow's local -Y, the bend.
    const degrees = Number($('elbow').value);
    byHand.setFromAxisAngle(minusY, THREE.MathUtils.degToRad(degrees));
    elbow.quaternion.multiply(byHand);
    undoHand.copy(byHand).invert();
    gltf.scene.updateMatrixWorld();
    bulges.update();
    $('blend-out').value = `${Math.round((1 - blend) * 100)} / ${Math.round(blend * 100)}`;
    $('elbow-out').value = `${degrees}°`;
    $('bend').value = `${target.bend.toFixed(1)}°`;
    $('influence').value = target.mesh.morphTargetInfluences[target.target].toFixed(4);
    renderer.render(scene, camera);
  }
  renderer.setAnimationLoop(frame);
  // For tests and the console: the objects behind the page.
  window.bulgeDemo = { gltf, bulges, mixer, actions, elbow, frame, get time() { return time; } };
  status.textContent = `${model}: ${bulges.targets.length} bulge target(s), clips ${gltf.animations.map((c) => c.name).join(', ')}`;
  status.dataset.ready = 'true';
} catch (e) {
  status.textContent = `failed: ${e.message}`;
  status.dataset.ready = 'error';
  throw e;
}
