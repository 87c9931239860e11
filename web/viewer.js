// The three.js scene: one lit body on a floor grid with a soft shadow, orbit controls with
// damping, front / side / back views, frame-to-fit, tape-line overlays. Follows the three.js
// examples' idiom (init / onWindowResize / animate) and renders on demand. Units are millimetres,
// +Y up, the body stands on y = 0 facing +Z.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { TapeLines } from "./tape_lines.js";
import { addSkinAttributes, applyPose, buildSkeleton } from "./rig.js";

export const kBackgroundColor = 0xe9ecef;
export const kBodyColor = 0xd9a98c;
const kGridSize = 4000; // mm
const kGridDivisions = 40; // 100 mm squares
const kFov = 35; // degrees, vertical
const kFitMargin = 1.12;
// Camera directions (from the target) of the named views; "default" is in front, a little to the
// right and above, so the first view shows depth.
const kViews = {
  default: new THREE.Vector3(0.35, 0.2, 1).normalize(),
  front: new THREE.Vector3(0, 0.08, 1).normalize(),
  side: new THREE.Vector3(1, 0.08, 0).normalize(),
  back: new THREE.Vector3(0, 0.08, -1).normalize(),
};

export class Viewer {
  constructor(container) {
    this.container = container;
    this.mesh = null;
    this.init();
  }

  init() {
    const { width, height } = this.size();

    this.renderer = createRenderer();
    // Software WebGL (no GPU: SwiftShader, llvmpipe) took ~150 ms a frame for the body with 4×
    // MSAA and a shadow-map pass and ~50 ms without both, and its first frame ~500 ms longer
    // (headless Chromium, 2 cores). There the body gets neither; a soft contact shadow stands in.
    this.software = isSoftwareRenderer(this.renderer);
    if (!this.software) {
      this.renderer.forceContextLoss(); // free the probe's context now, not at garbage collection
      this.renderer.dispose();
      this.renderer = createRenderer({ antialias: true });
    }
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    this.renderer.setSize(width, height);
    this.renderer.shadowMap.enabled = !this.software;
    this.renderer.shadowMap.type = THREE.PCFShadowMap;
    this.container.appendChild(this.renderer.domElement);

    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(kBackgroundColor);

    this.camera = new THREE.PerspectiveCamera(kFov, width / height, 10, 100000);
    this.camera.position.set(1000, 1500, 4000);

    const hemi = new THREE.HemisphereLight(0xffffff, 0x8d8d8d, 0.9);
    hemi.position.set(0, 4000, 0);
    this.scene.add(hemi);

    // The key light casts the floor shadow; its frustum covers a 2.4 m body and its footprint.
    this.key = new THREE.DirectionalLight(0xffffff, 2.8);
    this.key.position.set(-1200, 3200, 1600);
    this.key.castShadow = true;
    this.key.shadow.mapSize.set(1024, 1024);
    this.key.shadow.radius = 4; // PCF: a few texels of penumbra
    this.key.shadow.bias = -0.0005;
    Object.assign(this.key.shadow.camera, {
      left: -1200,
      right: 1200,
      top: 1200,
      bottom: -1200,
      near: 100,
      far: 8000,
    });
    this.scene.add(this.key);

    const rim = new THREE.DirectionalLight(0xffffff, 1.0);
    rim.position.set(2200, 1800, -2500);
    this.scene.add(rim);

    const grid = new THREE.GridHelper(kGridSize, kGridDivisions, 0x8a939c, 0xc3c9cf);
    this.scene.add(grid);

    this.floor = new THREE.Mesh(
      new THREE.PlaneGeometry(kGridSize, kGridSize).rotateX(-Math.PI / 2),
      new THREE.ShadowMaterial({ opacity: 0.22 }),
    );
    this.floor.position.y = 0.5; // just above the grid lines, so the shadow darkens them too
    this.floor.receiveShadow = true;
    this.floor.visible = !this.software;
    this.scene.add(this.floor);
    this.contactShadow = this.software ? contactShadow() : null;
    if (this.contactShadow) this.scene.add(this.contactShadow);

    this.material = new THREE.MeshStandardMaterial({
      color: kBodyColor,
      roughness: 0.65,
      metalness: 0,
    });

    this.tapes = new TapeLines();
    this.scene.add(this.tapes.group);

    // Until the first body arrives, a degenerate stand-in with the body's attributes and index type
    // (and a tape) is in the scene, so that every shader compiles while the model still loads
    // (SwiftShader takes hundreds of ms). compileAsync compiles without blocking the main
    // thread, which must stay free to pass the worker's messages on; warmUp() then draws it once.
    this.hasBody = false;
    this.mesh = new THREE.Mesh(placeholderGeometry(), this.material);
    this.mesh.name = "body";
    this.mesh.castShadow = true;
    this.scene.add(this.mesh);
    this.tapes.showPlaceholder();

    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = true;
    this.controls.dampingFactor = 0.08;
    this.controls.target.set(0, 900, 0);
    this.controls.update();

    this.render = this.render.bind(this);
    this.onWindowResize = this.onWindowResize.bind(this);
    this.animate = this.animate.bind(this);
    // Render on demand: controls emit 'change' while the user drags and while damping settles.
    this.needsFrame = false;
    this.framesDrawn = 0;
    this.controls.addEventListener("change", this.render);
    // Until the user orbits or zooms, a resize frames the body again for the new aspect.
    this.framedView = null;
    this.controls.addEventListener("start", () => (this.framedView = null));
    // The container, not just the window, can change size (the side panel, a narrow layout).
    this.resizeObserver = new ResizeObserver(this.onWindowResize);
    this.resizeObserver.observe(this.container);
    window.addEventListener("resize", this.onWindowResize);
    this.onWindowResize();
    this.renderer.compileAsync(this.scene, this.camera).catch((err) => {
      console.warn("bodyfit: shaders compile on the first frame instead:", err);
    });
    this.renderer.setAnimationLoop(this.animate);
  }

  size() {
    return {
      width: Math.max(1, this.container.clientWidth),
      height: Math.max(1, this.container.clientHeight),
    };
  }

  /**
   * Shows a body (positions, normals: Float32Array xyz in mm; indices: Uint32Array). With the same
   * topology as the body on screen, the arrays are copied into the existing buffers (no new GPU
   * objects, no flicker); otherwise a new geometry replaces the old one, which is disposed. The
   * camera is framed on the first body, or when `frame`.
   */
  setBody({ positions, normals, indices, joints }, { frame = !this.hasBody } = {}) {
    this.hasBody = true;
    const current = this.mesh.geometry;
    const sameTopology =
      current &&
      current.attributes.position.array.length === positions.length &&
      current.index.array.length === indices.length &&
      sameIndices(current.index.array, indices);
    if (sameTopology) {
      copyInto(current.attributes.position, positions);
      copyInto(current.attributes.normal, normals);
      current.computeBoundingBox();
      current.computeBoundingSphere();
    } else {
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute("position", new THREE.BufferAttribute(positions.slice(), 3));
      geometry.setAttribute("normal", new THREE.BufferAttribute(normals.slice(), 3));
      geometry.setIndex(new THREE.BufferAttribute(indices.slice(), 1));
      geometry.computeBoundingBox();
      geometry.computeBoundingSphere();
      this.mesh.geometry.dispose();
      this.mesh.geometry = geometry;
    }
    if (this.rig && joints) this.placeSkeleton(joints);
    if (this.contactShadow) fitContactShadow(this.contactShadow, this.mesh.geometry.boundingBox);
    if (frame) this.frameToFit(kViews.default);
    this.render();
  }

  /** The model's rig (Model.rig, or null): later bodies with joints are shown skinned. */
  setRig(rig) {
    if (rig !== this.rig && this.mesh.geometry.attributes.skinIndex) {
      this.mesh.geometry.deleteAttribute("skinIndex");
      this.mesh.geometry.deleteAttribute("skinWeight");
    }
    this.rig = rig;
  }

  /**
   * Shows the body in pose `name` (rig.js kPoses). Only bone rotations change, so the switch
   * costs one frame. Tape lines are measured on the rest pose and shown only in it.
   */
  setPose(name) {
    this.pose = name;
    if (this.mesh.isSkinnedMesh) applyPose(this.mesh.skeleton, name);
    this.tapes.group.visible = !this.mesh.isSkinnedMesh || name === "rest";
    this.render();
  }

  /** The pose on screen, for the page's tests: its name, skinned or not, the left hand joint. */
  get poseState() {
    const hand = this.mesh.skeleton?.bones.find((b) => b.name === "leftHand");
    const p = hand?.getWorldPosition(new THREE.Vector3());
    return {
      name: this.pose ?? "rest",
      skinned: Boolean(this.mesh.isSkinnedMesh),
      leftHand: p ? [p.x, p.y, p.z] : null,
      tapesShown: this.tapes.group.visible,
    };
  }

  /** Binds the body (a SkinnedMesh from the first rigged body on) to a skeleton on `joints`. */
  placeSkeleton(joints) {
    if (!this.mesh.isSkinnedMesh) {
      const skinned = new THREE.SkinnedMesh(this.mesh.geometry, this.material);
      skinned.name = "body";
      skinned.castShadow = true;
      skinned.frustumCulled = false; // posed, the body leaves its rest bounds
      this.scene.remove(this.mesh);
      this.scene.add(skinned);
      this.mesh = skinned;
    }
    const geometry = this.mesh.geometry;
    if (!geometry.attributes.skinIndex) addSkinAttributes(geometry, this.rig);
    if (this.rootBone) this.mesh.remove(this.rootBone);
    this.mesh.skeleton?.dispose();
    const { skeleton, root } = buildSkeleton(this.rig, joints);
    this.rootBone = root;
    this.mesh.add(root);
    this.mesh.updateMatrixWorld(true);
    this.mesh.bind(skeleton);
    this.setPose(this.pose ?? "rest");
  }

  /**
   * Draws the stage once before the first body. A software rasteriser (SwiftShader) builds its
   * draw routines at the first draw that uses them, ~0.5 s on 2 cores, which compileAsync does
   * not cover; drawn early, that overlaps the model load instead of delaying the first body.
   * The frame's read-back blocks this thread until it is done, so call it when the thread has
   * nothing urgent to pass on (main.js: at once, as the worker fetches and loads the model
   * itself).
   */
  warmUp() {
    if (!this.hasBody) this.warmFrame = true;
  }

  /** How the body is drawn, for the status of the page and its tests. */
  get rendering() {
    return {
      software: this.software,
      antialias: !this.software,
      shadow: this.software ? "contact" : "shadow map",
      framesDrawn: this.framesDrawn,
    };
  }

  /** Points the camera along a named view ('front', 'side', 'back', 'default'), framed to fit. */
  setView(name) {
    this.frameToFit(kViews[name] ?? kViews.default);
  }

  /** Places the camera along `direction` so that the body fills the view with a small margin. */
  frameToFit(direction) {
    if (!this.hasBody) return;
    this.framedView = direction;
    const box = this.mesh.geometry.boundingBox;
    const center = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    const halfV = THREE.MathUtils.degToRad(this.camera.fov / 2);
    const halfH = Math.atan(Math.tan(halfV) * this.camera.aspect);
    // Distance at which the box's height, and its width, fit; plus half the depth to its front.
    const fitHeight = size.y / 2 / Math.tan(halfV);
    const fitWidth = Math.max(size.x, size.z) / 2 / Math.tan(halfH);
    const distance = kFitMargin * Math.max(fitHeight, fitWidth) + Math.max(size.x, size.z) / 2;

    this.camera.position.copy(center).addScaledVector(direction, distance);
    this.camera.near = distance / 100;
    this.camera.far = distance * 100;
    this.camera.updateProjectionMatrix();

    this.controls.target.copy(center);
    this.controls.minDistance = distance / 20;
    this.controls.maxDistance = distance * 5;
    this.controls.update();
    this.render();
  }

  /** Tape lines from an estimate's explain geometry; see TapeLines.update. */
  setTapes(explain, visibleNames, highlighted) {
    this.tapes.update(explain, visibleNames, highlighted, this.mesh.geometry.boundingBox);
    this.render();
  }

  onWindowResize() {
    const { width, height } = this.size();
    // The observer and the window event often report the same size: do the work once.
    const { width: w, height: h } = this.renderer.getSize(new THREE.Vector2());
    if (this.sized && w === width && h === height) return;
    this.sized = true;
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
    this.renderer.setSize(width, height);
    this.tapes.setResolution(width, height);
    if (this.framedView) this.frameToFit(this.framedView);
    this.render();
  }

  animate() {
    this.controls.update(); // damping; asks for a frame through the 'change' listener
    if (this.warmFrame && !this.hasBody) {
      this.warmFrame = false;
      this.renderer.render(this.scene, this.camera); // not counted in framesDrawn: no body
    }
    if (this.needsFrame && this.hasBody) {
      this.needsFrame = false;
      this.renderer.render(this.scene, this.camera);
      this.framesDrawn++;
    }
  }

  /**
   * Asks for a frame: drawn once at the next animation frame however many changes (body, tapes,
   * camera) ask for it; a software rasteriser takes ~50 ms for each draw.
   */
  render() {
    this.needsFrame = true;
  }

  dispose() {
    window.removeEventListener("resize", this.onWindowResize);
    this.resizeObserver.disconnect();
    this.renderer.setAnimationLoop(null);
    this.controls.dispose();
    this.mesh.geometry.dispose();
    this.material.dispose();
    this.floor.geometry.dispose();
    this.floor.material.dispose();
    if (this.contactShadow) {
      this.contactShadow.geometry.dispose();
      this.contactShadow.material.map.dispose();
      this.contactShadow.material.dispose();
    }
    this.tapes.dispose();
    this.renderer.dispose();
    this.renderer.domElement.remove();
  }
}

function createRenderer({ antialias = false } = {}) {
  // preserveDrawingBuffer: screenshots and pixel checks read the canvas between frames.
  return new THREE.WebGLRenderer({ antialias, preserveDrawingBuffer: true });
}

/** True for a CPU rasteriser; unknown renderers (the debug extension is hidden) count as GPUs. */
function isSoftwareRenderer(renderer) {
  const gl = renderer.getContext();
  const info = gl.getExtension("WEBGL_debug_renderer_info");
  const name = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : "";
  return /swiftshader|llvmpipe|softpipe|software/i.test(name);
}

// A soft dark ellipse on the floor under the body, for renderers without the shadow map: one
// textured quad, no extra pass. Its size follows the body's footprint (fitContactShadow).
function contactShadow() {
  const size = 128;
  const canvas = document.createElement("canvas");
  canvas.width = canvas.height = size;
  const ctx = canvas.getContext("2d");
  const gradient = ctx.createRadialGradient(size / 2, size / 2, 0, size / 2, size / 2, size / 2);
  gradient.addColorStop(0, "rgba(0, 0, 0, 0.32)");
  gradient.addColorStop(0.5, "rgba(0, 0, 0, 0.16)");
  gradient.addColorStop(1, "rgba(0, 0, 0, 0)");
  ctx.fillStyle = gradient;
  ctx.fillRect(0, 0, size, size);
  const texture = new THREE.CanvasTexture(canvas);
  texture.colorSpace = THREE.SRGBColorSpace;
  const shadow = new THREE.Mesh(
    new THREE.PlaneGeometry(1, 1).rotateX(-Math.PI / 2),
    new THREE.MeshBasicMaterial({ map: texture, transparent: true, depthWrite: false }),
  );
  shadow.name = "contact shadow";
  shadow.position.y = 0.5; // just above the grid lines, so the shadow darkens them too
  shadow.renderOrder = -1;
  return shadow;
}

function fitContactShadow(shadow, box) {
  const size = box.getSize(new THREE.Vector3());
  shadow.position.x = (box.min.x + box.max.x) / 2;
  shadow.position.z = (box.min.z + box.max.z) / 2;
  shadow.scale.set(size.x * 1.3, 1, Math.max(size.z * 2.2, size.x * 0.6));
}

function placeholderGeometry() {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(9), 3));
  geometry.setAttribute(
    "normal",
    new THREE.BufferAttribute(new Float32Array([0, 1, 0, 0, 1, 0, 0, 1, 0]), 3),
  );
  geometry.setIndex(new THREE.BufferAttribute(new Uint32Array([0, 1, 2]), 1)); // as the body's
  return geometry;
}

function copyInto(attribute, array) {
  attribute.array.set(array);
  attribute.needsUpdate = true;
}

function sameIndices(a, b) {
  // 80,000 integers: a full comparison costs well under a millisecond.
  for (let i = 0; i < a.length; i++) if (a[i] !== b[i]) return false;
  return true;
}
