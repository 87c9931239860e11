// "See my body": the full bodyfit module, the sex's mesh model and three.js, loaded only when the
// shopper asks. The body is estimated from what they entered (in this page; nothing is sent) and
// drawn with each chart zone's tape line coloured by its verdict for the chosen size. Orbiting is
// a drag, so the view buttons (front / side / back) are its single-pointer alternative.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { Line2 } from "three/addons/lines/Line2.js";
import { LineGeometry } from "three/addons/lines/LineGeometry.js";
import { LineMaterial } from "three/addons/lines/LineMaterial.js";
import { createBodyfit } from "../index.js";

// The verdict colours, the same as the zone table's icons (panel_style.js).
const kLevelColors = {
  tight: 0xb3261e,
  slightly_tight: 0xa04d00,
  good: 0x17703a,
  slightly_loose: 0x1f5fbf,
  loose: 0x5b3aa8,
};
const kViews = {
  front: new THREE.Vector3(0, 0.08, 1),
  side: new THREE.Vector3(1, 0.08, 0),
  back: new THREE.Vector3(0, 0.08, -1),
};
const models = new Map(); // URL → Promise<BodyfitModel>, kept for the page's life

function modelAt(url) {
  const key = String(url);
  if (!models.has(key)) {
    const loading = createBodyfit().then((bodyfit) => bodyfit.loadModel(key));
    loading.catch(() => models.delete(key));
    models.set(key, loading);
  }
  return models.get(key);
}

export class BodyView {
  /** Loads what is needed and shows the body in `container`. */
  static async create(container, { modelUrl, entered, zones }) {
    const model = await modelAt(modelUrl);
    const body = model.estimate(entered, { stages: "full", timeBudgetMs: 400 });
    return new BodyView(container, body, zones);
  }

  constructor(container, body, zones) {
    this.container = container;
    const { width, height } = this.#size();
    this.renderer = new THREE.WebGLRenderer({ antialias: true });
    this.renderer.setPixelRatio(Math.min(globalThis.devicePixelRatio ?? 1, 2));
    this.renderer.setSize(width, height);
    this.renderer.domElement.setAttribute("role", "img");
    this.renderer.domElement.setAttribute("aria-label", "3D body");
    container.append(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xe9ecef);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8d8d8d, 1.2));
    const key = new THREE.DirectionalLight(0xffffff, 2.2);
    key.position.set(-1200, 3200, 1600);
    this.scene.add(key);
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(body.positions, 3));
    geometry.setAttribute("normal", new THREE.BufferAttribute(body.normals, 3));
    geometry.setIndex(new THREE.BufferAttribute(body.indices, 1));
    geometry.computeBoundingBox();
    this.mesh = new THREE.Mesh(
      geometry,
      new THREE.MeshStandardMaterial({ color: 0xd9a98c, roughness: 0.8 }),
    );
    this.scene.add(this.mesh);
    this.box = geometry.boundingBox;
    this.explain = body.explain;
    this.lines = new THREE.Group();
    this.scene.add(this.lines);
    this.camera = new THREE.PerspectiveCamera(35, width / height, 10, 100000);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener("change", () => this.render());
    this.resize = new ResizeObserver(() => this.#onResize());
    this.resize.observe(container);
    this.update(zones);
    this.setView("front");
  }

  /** Colours each zone's tape by its verdict (zones of one size, as the recommendation gives). */
  update(zones) {
    for (const line of this.lines.children) line.geometry.dispose();
    this.lines.clear();
    const { width, height } = this.#size();
    for (const zone of zones) {
      const e = this.explain[zone.measurement];
      if (!e || e.points.length < 6) continue;
      const points = Array.from(e.points);
      if (e.closed) points.push(points[0], points[1], points[2]);
      const geometry = new LineGeometry();
      geometry.setPositions(points);
      const material = new LineMaterial({
        color: kLevelColors[zone.level],
        linewidth: 5,
        depthTest: false,
      });
      material.resolution.set(width, height);
      const line = new Line2(geometry, material);
      line.renderOrder = 10;
      line.name = zone.measurement;
      this.lines.add(line);
    }
    this.render();
  }

  setView(name) {
    const dir = (kViews[name] ?? kViews.front).clone().normalize();
    const center = this.box.getCenter(new THREE.Vector3());
    const size = this.box.getSize(new THREE.Vector3());
    const fov = THREE.MathUtils.degToRad(this.camera.fov);
    const fitH = size.y / 2 / Math.tan(fov / 2);
    const fitW = size.x / 2 / Math.tan(fov / 2) / this.camera.aspect;
    const distance = 1.12 * Math.max(fitH, fitW) + size.z / 2;
    this.controls.target.copy(center);
    this.camera.position.copy(center).addScaledVector(dir, distance);
    this.controls.update();
    this.render();
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }

  dispose() {
    this.resize.disconnect();
    this.controls.dispose();
    for (const line of this.lines.children) {
      line.geometry.dispose();
      line.material.dispose();
    }
    this.mesh.geometry.dispose();
    this.mesh.material.dispose();
    this.renderer.dispose();
    this.renderer.forceContextLoss();
    this.renderer.domElement.remove();
  }

  #size() {
    return {
      width: Math.max(1, this.container.clientWidth),
      height: Math.max(1, this.container.clientHeight),
    };
  }

  #onResize() {
    const { width, height } = this.#size();
    this.renderer.setSize(width, height);
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
    for (const line of this.lines.children) line.material.resolution.set(width, height);
    this.render();
  }
}
