// The 3-D preview: a three.js view of the positions the server's deformer
// computes. Nothing here deforms anything; it only draws what it is given.
import * as THREE from './vendor/three.module.js';

export class Preview {
  constructor(container) {
    this.container = container;
    this.geometry = null;
    this.mesh = null;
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
    container.appendChild(this.renderer.domElement);
    this.renderer.domElement.dataset.testid = 'preview-canvas';

    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.001, 100);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 1.1));
    const key = new THREE.DirectionalLight(0xffffff, 1.6);
    key.position.set(1, 2, 3);
    this.scene.add(key);
    const rim = new THREE.DirectionalLight(0xc8d8ff, 0.6);
    rim.position.set(-2, -1, -2);
    this.scene.add(rim);
    this.material = new THREE.MeshStandardMaterial({ color: 0xd9a58b, roughness: 0.55, metalness: 0.0 });
    this.orbit = { yaw: -0.6, pitch: 0.35, distance: 1.5 };
    this.target = new THREE.Vector3();
    this.installOrbit();
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
  }

  installOrbit() {
    const el = this.renderer.domElement;
    let last = null;
    el.addEventListener('pointerdown', (e) => {
      last = { x: e.clientX, y: e.clientY };
      el.setPointerCapture(e.pointerId);
    });
    el.addEventListener('pointermove', (e) => {
      if (!last) return;
      this.orbit.yaw -= (e.clientX - last.x) * 0.01;
      this.orbit.pitch = Math.max(-1.5, Math.min(1.5, this.orbit.pitch + (e.clientY - last.y) * 0.01));
      last = { x: e.clientX, y: e.clientY };
      this.render();
    });
    el.addEventListener('pointerup', () => { last = null; });
    el.addEventListener('wheel', (e) => {
      e.preventDefault();
      this.orbit.distance *= Math.exp(e.deltaY * 0.001);
      this.render();
    }, { passive: false });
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

  // A new subject: triangle indices and the vertex count.
  setMesh(indices, vertexCount) {
    if (!this.available) return;
    if (this.mesh) {
      this.scene.remove(this.mesh);
      this.geometry.dispose();
    }
    this.geometry = new THREE.BufferGeometry();
    this.geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(vertexCount * 3), 3));
    this.geometry.setIndex(indices);
    this.mesh = new THREE.Mesh(this.geometry, this.material);
    this.scene.add(this.mesh);
    this.framed = false;
  }

  setPositions(positions) {
    if (!this.available || !this.geometry) return;
    const attribute = this.geometry.getAttribute('position');
    if (attribute.array.length !== positions.length) return;
    attribute.array.set(positions);
    attribute.needsUpdate = true;
    this.geometry.computeVertexNormals();
    this.geometry.computeBoundingSphere();
    if (!this.framed) {
      const sphere = this.geometry.boundingSphere;
      this.target.copy(sphere.center);
      this.orbit.distance = sphere.radius * 3.2;
      this.framed = true;
    }
    this.render();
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
    this.renderer.render(this.scene, this.camera);
  }
}
