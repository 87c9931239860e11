// The three.js scene: one lit body mesh on a floor grid, orbit controls, frame-to-fit.
// Follows the three.js examples' idiom (init / onWindowResize / animate). Units are millimetres,
// +Y up, the body stands on y = 0 facing +Z.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

export const kBackgroundColor = 0xe9ecef;
export const kBodyColor = 0xd9a98c;
const kGridSize = 4000; // mm
const kGridDivisions = 40; // 100 mm squares
const kFov = 35; // degrees, vertical
const kFitMargin = 1.15;
// Camera direction (from target): in front, a little to the right and above.
const kViewDirection = new THREE.Vector3(0.35, 0.2, 1).normalize();

export class Viewer {
  constructor(container) {
    this.container = container;
    this.mesh = null;
    this.init();
  }

  init() {
    const { width, height } = this.size();

    this.renderer = new THREE.WebGLRenderer({ antialias: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    this.renderer.setSize(width, height);
    this.container.appendChild(this.renderer.domElement);

    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(kBackgroundColor);

    this.camera = new THREE.PerspectiveCamera(kFov, width / height, 10, 100000);
    this.camera.position.set(1000, 1500, 4000);

    const hemi = new THREE.HemisphereLight(0xffffff, 0x8d8d8d, 0.9);
    hemi.position.set(0, 4000, 0);
    this.scene.add(hemi);

    const key = new THREE.DirectionalLight(0xffffff, 2.8);
    key.position.set(-1800, 3200, 2200);
    this.scene.add(key);

    const rim = new THREE.DirectionalLight(0xffffff, 1.0);
    rim.position.set(2200, 1800, -2500);
    this.scene.add(rim);

    const grid = new THREE.GridHelper(kGridSize, kGridDivisions, 0x8a939c, 0xc3c9cf);
    this.scene.add(grid);

    this.material = new THREE.MeshStandardMaterial({
      color: kBodyColor,
      roughness: 0.65,
      metalness: 0,
    });

    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = true;
    this.controls.dampingFactor = 0.08;
    this.controls.target.set(0, 900, 0);
    this.controls.update();

    this.render = this.render.bind(this);
    this.onWindowResize = this.onWindowResize.bind(this);
    this.animate = this.animate.bind(this);
    // Render on demand: controls emit 'change' while the user drags and while damping settles.
    this.controls.addEventListener("change", this.render);
    window.addEventListener("resize", this.onWindowResize);
    this.renderer.setAnimationLoop(this.animate);
    this.render(); // the empty floor shows while the body loads
  }

  size() {
    return {
      width: Math.max(1, this.container.clientWidth),
      height: Math.max(1, this.container.clientHeight),
    };
  }

  /**
   * Shows a mesh (positions: Float32Array xyz in mm; indices: Uint32Array, 3 per triangle).
   * The previous geometry is disposed. The camera is framed on the first mesh, or when `frame`.
   */
  setMesh(positions, indices, { frame = this.mesh === null } = {}) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(positions, 3));
    geometry.setIndex(new THREE.BufferAttribute(indices, 1));
    geometry.computeVertexNormals();
    geometry.computeBoundingBox();
    geometry.computeBoundingSphere();

    if (this.mesh === null) {
      this.mesh = new THREE.Mesh(geometry, this.material);
      this.mesh.name = "body";
      this.scene.add(this.mesh);
    } else {
      this.mesh.geometry.dispose();
      this.mesh.geometry = geometry;
    }
    if (frame) this.frameToFit(geometry.boundingBox);
    this.render();
  }

  /** Places the camera along kViewDirection so that `box` fills the view with a small margin. */
  frameToFit(box) {
    const center = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    const halfV = THREE.MathUtils.degToRad(this.camera.fov / 2);
    const halfH = Math.atan(Math.tan(halfV) * this.camera.aspect);
    // Distance at which the box's height, and its width, fit; plus half the depth to its front.
    const fitHeight = size.y / 2 / Math.tan(halfV);
    const fitWidth = Math.max(size.x, size.z) / 2 / Math.tan(halfH);
    const distance = kFitMargin * Math.max(fitHeight, fitWidth) + Math.max(size.x, size.z) / 2;

    this.camera.position.copy(center).addScaledVector(kViewDirection, distance);
    this.camera.near = distance / 100;
    this.camera.far = distance * 100;
    this.camera.updateProjectionMatrix();

    this.controls.target.copy(center);
    this.controls.minDistance = distance / 20;
    this.controls.maxDistance = distance * 5;
    this.controls.update();
  }

  onWindowResize() {
    const { width, height } = this.size();
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
    this.renderer.setSize(width, height);
    this.render();
  }

  animate() {
    this.controls.update(); // damping; renders through the 'change' listener when it moves
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }

  dispose() {
    window.removeEventListener("resize", this.onWindowResize);
    this.renderer.setAnimationLoop(null);
    this.controls.dispose();
    this.mesh?.geometry.dispose();
    this.material.dispose();
    this.renderer.dispose();
    this.renderer.domElement.remove();
  }
}
