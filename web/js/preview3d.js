// The 3-D view: a three.js drawing of the positions the server's deformer
// computes, tinted by the displacement the panel hands over, with the
// previewed bones and their 0° side. Nothing here deforms anything.
import * as THREE from '../vendor/three.module.js';
import { rampColour } from './preview_panel.js';

const DEFAULT_ORBIT = { yaw: -0.6, pitch: 0.35 };

// The ramp as a table of linear colours, so that tinting 100k vertices is a lookup.
const RAMP_STEPS = 256;
const rampTable = new Float32Array(RAMP_STEPS * 3);
for (let i = 0; i < RAMP_STEPS; i += 1) {
  const c = new THREE.Color().setRGB(...rampColour(i / (RAMP_STEPS - 1)), THREE.SRGBColorSpace);
  rampTable.set([c.r, c.g, c.b], i * 3);
}

export class Preview {
  constructor(container) {
    this.container = container;
    this.geometry = null;
    this.mesh = null;
    this.bones = new THREE.Group();
    this.available = true;
    try {
      this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    } catch (e) {
      // Headless machines without WebGL still get the numbers (and the tests).
      this.available = false;
      const note = document.createElement('div');
      note.className = 'no-webgl';
      note.textContent = 'WebGL is not available in this browser; the preview numbers are still computed.';
      container.appendChild(note);
      return;
    }
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.renderer.setClearColor(0xf4f6f9, 1);
    const canvas = this.renderer.domElement;
    container.appendChild(canvas);
    canvas.dataset.testid = 'preview-canvas';
    canvas.setAttribute('role', 'img');
    canvas.setAttribute('aria-label', '3-D preview: the mesh deformed by the draft, tinted by how far the ' +
      'bulges move it, with the bone and its 0° side. Drag to orbit, right-drag or Shift-drag to pan, ' +
      'scroll to zoom.');
    canvas.tabIndex = 0;

    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.001, 100);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 0.9));
    // The key light rides with the camera, so the side in view is always lit.
    const key = new THREE.DirectionalLight(0xffffff, 1.8);
    key.position.set(0.6, 0.8, 1);
    this.camera.add(key);
    this.camera.add(key.target);
    key.target.position.set(0, 0, -1);
    this.scene.add(this.camera);
    this.scene.add(this.bones);
    this.material = new THREE.MeshStandardMaterial({ color: 0xffffff, vertexColors: true, roughness: 0.6,
      metalness: 0.0 });
    this.orbit = { ...DEFAULT_ORBIT, distance: 1.5 };
    this.target = new THREE.Vector3();
    this.installOrbit();
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
  }

  installOrbit() {
    const el = this.renderer.domElement;
    let last = null;
    el.addEventListener('contextmenu', (e) => e.preventDefault());
    el.addEventListener('pointerdown', (e) => {
      last = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.button === 1 || e.shiftKey };
      el.setPointerCapture(e.pointerId);
    });
    el.addEventListener('pointermove', (e) => {
      if (!last) return;
      const dx = e.clientX - last.x;
      const dy = e.clientY - last.y;
      if (last.pan) {
        const scale = (2 * this.orbit.distance * Math.tan((this.camera.fov * Math.PI) / 360)) /
          Math.max(1, this.container.clientHeight);
        const right = new THREE.Vector3().setFromMatrixColumn(this.camera.matrix, 0);
        const up = new THREE.Vector3().setFromMatrixColumn(this.camera.matrix, 1);
        this.target.addScaledVector(right, -dx * scale).addScaledVector(up, dy * scale);
      } else {
        this.orbit.yaw -= dx * 0.01;
        this.orbit.pitch = Math.max(-1.5, Math.min(1.5, this.orbit.pitch + dy * 0.01));
      }
      last.x = e.clientX;
      last.y = e.clientY;
      this.render();
    });
    el.addEventListener('pointerup', () => { last = null; });
    el.addEventListener('wheel', (e) => {
      e.preventDefault();
      this.orbit.distance *= Math.exp(e.deltaY * 0.001);
      this.render();
    }, { passive: false });
    el.addEventListener('keydown', (e) => {
      if (e.key === 'f' || e.key === 'F') this.frame();
      else if (e.key === 'Home') this.reset();
      else return;
      e.preventDefault();
    });
  }

  resize() {
    if (!this.available) return;
    const w = Math.max(1, this.container.clientWidth);
    const h = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  // A new subject: triangle indices, the vertex count, and the bones.
  setMesh(setup) {
    if (!this.available) return;
    if (this.mesh) {
      this.scene.remove(this.mesh);
      this.geometry.dispose();
    }
    const n = setup.vertex_count;
    this.geometry = new THREE.BufferGeometry();
    this.geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(n * 3), 3));
    const colours = new Float32Array(n * 3);
    for (let i = 0; i < n; i += 1) colours.set(rampTable.subarray(0, 3), i * 3);
    this.geometry.setAttribute('color', new THREE.BufferAttribute(colours, 3));
    this.geometry.setIndex(setup.indices);
    this.mesh = new THREE.Mesh(this.geometry, this.material);
    this.scene.add(this.mesh);
    this.setBones(setup.bones || []);
    // A new scene is framed anew, from the default side.
    this.framed = false;
  }

  // Each bulged bone from its joint (p = 0) to its first child (p = 1), and
  // an arrow on its 0° side: the joint's +Z made perpendicular to the bone
  // (its +X where +Z runs along it), as docs/deformer.md defines θ = 0.
  setBones(bones) {
    this.bones.clear();
    this.boneCount = 0;
    for (const bone of bones) {
      const bind = new THREE.Matrix4().fromArray(bone.inverse_bind).invert();
      const childBind = new THREE.Matrix4().fromArray(bone.child_inverse_bind).invert();
      const from = new THREE.Vector3().setFromMatrixPosition(bind);
      const to = new THREE.Vector3().setFromMatrixPosition(childBind);
      const length = from.distanceTo(to);
      if (!(length > 0)) continue;
      const axis = to.clone().sub(from).normalize();
      let zero = new THREE.Vector3().setFromMatrixColumn(bind, 2);
      zero.addScaledVector(axis, -zero.dot(axis));
      if (zero.length() < 1e-6) {
        zero = new THREE.Vector3().setFromMatrixColumn(bind, 0);
        zero.addScaledVector(axis, -zero.dot(axis));
      }
      zero.normalize();
      const overlay = (color) => new THREE.MeshBasicMaterial({ color, depthTest: false, transparent: true,
        opacity: 0.9 });
      const radius = length * 0.012;
      const rod = new THREE.Mesh(new THREE.CylinderGeometry(radius, radius, length, 8), overlay(0x3b4658));
      rod.position.copy(from).add(to).multiplyScalar(0.5);
      rod.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), axis);
      rod.renderOrder = 10;
      this.bones.add(rod);
      for (const at of [from, to]) {
        const ball = new THREE.Mesh(new THREE.SphereGeometry(radius * 2.4, 12, 8), overlay(0xffffff));
        ball.position.copy(at);
        ball.renderOrder = 11;
        this.bones.add(ball);
      }
      const arrow = new THREE.ArrowHelper(zero, from.clone().addScaledVector(axis, length * 0.5), length * 0.4,
        0x2f6fde, length * 0.09, length * 0.05);
      arrow.traverse((o) => {
        if (o.material) {
          o.material.depthTest = false;
          o.material.transparent = true;
        }
        o.renderOrder = 12;
      });
      arrow.name = `0° of ${bone.joint}`;
      this.bones.add(arrow);
      this.boneCount += 1;
    }
  }

  setPositions(positions, displacement) {
    if (!this.available || !this.geometry) return;
    const attribute = this.geometry.getAttribute('position');
    if (attribute.array.length !== positions.length) return;
    attribute.array.set(positions);
    attribute.needsUpdate = true;
    const colours = this.geometry.getAttribute('color');
    const n = positions.length / 3;
    const largest = displacement ? displacement.largest : 0;
    this.tinted = 0;
    for (let i = 0; i < n; i += 1) {
      const t = largest > 0 ? displacement.magnitudes[i] / largest : 0;
      const step = Math.round(t * (RAMP_STEPS - 1));
      if (step > 0) this.tinted += 1;
      colours.array.set(rampTable.subarray(step * 3, step * 3 + 3), i * 3);
    }
    colours.needsUpdate = true;
    this.geometry.computeVertexNormals();
    this.geometry.computeBoundingSphere();
    if (!this.framed) {
      this.frame();
      this.framed = true;
    }
    this.render();
  }

  // Frame all: the mesh's bounding sphere fills the view, from where the camera is.
  frame() {
    if (!this.available || !this.geometry || !this.geometry.boundingSphere) return;
    const sphere = this.geometry.boundingSphere;
    this.target.copy(sphere.center);
    const fit = Math.min(this.camera.fov, this.camera.fov * this.camera.aspect) * (Math.PI / 360);
    this.orbit.distance = (sphere.radius / Math.sin(fit)) * 1.05;
    this.render();
  }

  reset() {
    Object.assign(this.orbit, DEFAULT_ORBIT);
    this.frame();
  }

  render() {
    if (!this.available) return;
    const { yaw, pitch, distance } = this.orbit;
    this.camera.position.set(
      this.target.x + distance * Math.cos(pitch) * Math.sin(yaw),
      this.target.y + distance * Math.sin(pitch),
      this.target.z + distance * Math.cos(pitch) * Math.cos(yaw));
    this.camera.near = distance / 100;
    this.camera.far = distance * 100;
    this.camera.updateProjectionMatrix();
    this.camera.lookAt(this.target);
    this.camera.updateMatrixWorld();
    this.renderer.render(this.scene, this.camera);
    window.bulgePreview = { bones: this.boneCount, tinted: this.tinted || 0, distance, target: this.target.toArray() };
  }
}
