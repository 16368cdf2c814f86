// The arm in 3D (three.js): a cylinder per link between joint frames, a short
// cylinder on each joint axis, frame axes at every joint, the tool frame, the target
// of the current move (a faint frame) and the manipulability ellipsoid at the tool.
// Frames come from the server as column-major 4x4 matrices in the base frame (z up).
import * as THREE from 'three';
import { OrbitControls } from './vendor/OrbitControls.js';

const LINK = 0x8fa3b8, JOINT = 0xf0a030, ELLIPSOID = 0x4fc3f7;

export class Arm3D {
  constructor(container) {
    this.container = container;
    // No multisampling and one pixel per CSS pixel: without a GPU (software WebGL) the
    // page must keep its main thread for the buttons.
    this.renderer = new THREE.WebGLRenderer({ antialias: false, powerPreference: 'low-power' });
    this.renderer.setPixelRatio(1);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x0d1014);
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.01, 100);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(1.4, -1.2, 0.9);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.set(0, 0, 0.3);
    this.controls.addEventListener('change', () => this.dirty = true);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x334455, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(2, -3, 4);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(2, 20, 0x3a4450, 0x232a33);
    grid.rotation.x = Math.PI / 2; // the XY plane
    this.scene.add(grid);
    this.scene.add(new THREE.AxesHelper(0.25));
    this.linkMat = new THREE.MeshStandardMaterial({ color: LINK, metalness: 0.3, roughness: 0.5 });
    this.jointMat = new THREE.MeshStandardMaterial({ color: JOINT, metalness: 0.2, roughness: 0.5 });
    this.joints = [];
    this.links = [];
    this.arm = new THREE.Group();
    this.scene.add(this.arm);
    this.tool = new THREE.AxesHelper(0.15);
    this.tool.matrixAutoUpdate = false;
    this.scene.add(this.tool);
    this.target = new THREE.AxesHelper(0.12);
    this.target.matrixAutoUpdate = false;
    this.target.material.transparent = true;
    this.target.material.opacity = 0.45;
    this.target.visible = false;
    this.scene.add(this.target);
    this.ellipsoid = new THREE.Mesh(
      new THREE.SphereGeometry(1, 32, 16),
      new THREE.MeshBasicMaterial({ color: ELLIPSOID, wireframe: true, transparent: true, opacity: 0.35 }));
    this.ellipsoid.matrixAutoUpdate = false;
    this.ellipsoid.visible = false;
    this.scene.add(this.ellipsoid);
    this.dirty = true;
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    // At most 20 frames a second: telemetry comes at 50 Hz, and a software renderer
    // (no GPU) must leave the page time for its buttons.
    let last = 0;
    const loop = now => {
      if (this.dirty && now - last >= 50) {
        last = now;
        this.renderer.render(this.scene, this.camera);
        this.dirty = false;
      }
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  resize() {
    const w = this.container.clientWidth || 1, h = this.container.clientHeight || 1;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  // Points the camera at the arm from a distance that shows all it can reach (the
  // sum of its links' lengths around the base), once per arm: after that the user's
  // view is kept.
  fit(points) {
    let reach = 0;
    for (let i = 1; i < points.length; i++) reach += points[i].distanceTo(points[i - 1]);
    reach = Math.max(reach + points[0].length(), 0.1);
    this.controls.target.set(0, 0, 0.25 * reach);
    this.camera.position.set(1.3 * reach, -1.6 * reach, 0.9 * reach);
    this.controls.update();
    this.fitted = true;
  }

  // Builds the meshes for an arm of n joints.
  setDof(n) {
    this.fitted = false;
    this.arm.clear();
    this.joints = [];
    this.links = [];
    const jointGeo = new THREE.CylinderGeometry(0.035, 0.035, 0.09, 24);
    jointGeo.rotateX(Math.PI / 2); // along the frame's z: the joint axis
    const linkGeo = new THREE.CylinderGeometry(0.02, 0.02, 1, 16); // along y, unit length
    for (let i = 0; i < n; i++) {
      const g = new THREE.Group();
      g.matrixAutoUpdate = false;
      g.add(new THREE.Mesh(jointGeo, this.jointMat));
      g.add(new THREE.AxesHelper(0.08));
      this.arm.add(g);
      this.joints.push(g);
    }
    for (let i = 0; i < n; i++) {
      const m = new THREE.Mesh(linkGeo, this.linkMat);
      this.arm.add(m);
      this.links.push(m);
    }
    this.dirty = true;
  }

  // frames: {joints: [16 numbers] per joint, tool: [16], ellipsoid: {axes, radii}};
  // target: [16] or null.
  update(frames, target) {
    if (!frames) return;
    if (frames.joints.length !== this.joints.length) this.setDof(frames.joints.length);
    const origins = [];
    frames.joints.forEach((m, i) => {
      this.joints[i].matrix.fromArray(m);
      origins.push(new THREE.Vector3(m[12], m[13], m[14]));
    });
    const tool = frames.tool;
    this.tool.matrix.fromArray(tool);
    origins.push(new THREE.Vector3(tool[12], tool[13], tool[14]));
    const up = new THREE.Vector3(0, 1, 0);
    for (let i = 0; i < this.links.length; i++) {
      const a = origins[i], b = origins[i + 1];
      const d = new THREE.Vector3().subVectors(b, a);
      const len = d.length();
      const link = this.links[i];
      link.visible = len > 1e-6;
      if (!link.visible) continue;
      link.position.copy(a).addScaledVector(d, 0.5);
      link.quaternion.setFromUnitVectors(up, d.normalize());
      link.scale.set(1, len, 1);
    }
    if (!this.fitted) this.fit(origins);
    const e = frames.ellipsoid;
    if (e) {
      // Scaled so a typical arm's ellipsoid is a few centimetres across.
      const k = 0.15;
      const ax = e.axes.map(a => new THREE.Vector3(a[0], a[1], a[2]));
      const m = new THREE.Matrix4().makeBasis(ax[0], ax[1], ax[2]);
      m.scale(new THREE.Vector3(...e.radii.map(r => Math.max(r * k, 1e-4))));
      m.setPosition(tool[12], tool[13], tool[14]);
      this.ellipsoid.matrix.copy(m);
      this.ellipsoid.visible = true;
    }
    this.target.visible = !!target;
    if (target) this.target.matrix.fromArray(target);
    this.dirty = true;
  }
}
