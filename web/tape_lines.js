// Tape lines: the geometry each measurement used on the body (girth loops, surface paths,
// heights, straight breadths), drawn from an estimate's `explain`. WebGL draws GL lines one pixel
// wide, so these are three's screen-space Line2 (a few pixels, resolution-aware). The highlighted
// measurement is drawn on top of the body (no depth test) so it shows even where it passes inside,
// e.g. a height's vertical.
import * as THREE from "three";
import { Line2 } from "three/addons/lines/Line2.js";
import { LineGeometry } from "three/addons/lines/LineGeometry.js";
import { LineMaterial } from "three/addons/lines/LineMaterial.js";

// Blue tones: far from the body's skin tone, so pixel checks of the body are not disturbed.
const kTapeColor = 0x2f6fd6;
const kHighlightColor = 0x0a3d91;
const kTapeWidth = 2.5; // px
const kHighlightWidth = 5; // px

export class TapeLines {
  constructor() {
    this.group = new THREE.Group();
    this.group.name = "tape lines";
    this.lines = new Map(); // name → Line2
    this.material = new LineMaterial({ color: kTapeColor, linewidth: kTapeWidth });
    this.highlightMaterial = new LineMaterial({
      color: kHighlightColor,
      linewidth: kHighlightWidth,
      depthTest: false,
    });
    this.visible = true;
  }

  setResolution(width, height) {
    this.material.resolution.set(width, height);
    this.highlightMaterial.resolution.set(width, height);
  }

  /**
   * Shows the tapes of `visibleNames` (a Set) plus the `highlighted` one, from `explain` (name →
   * {kind, points: Float32Array xyz, closed}), on a body whose bounding box is `bounds` (Box3).
   * Lines are rebuilt from scratch: a few hundred points.
   */
  update(explain, visibleNames, highlighted, bounds) {
    this.clear();
    if (!explain) return;
    for (const [name, e] of Object.entries(explain)) {
      const isHighlighted = name === highlighted;
      if (!isHighlighted && !(this.visible && visibleNames.has(name))) continue;
      if (!e?.points || e.points.length < 6) continue; // body mass has no line
      let points = e.closed ? closeLoop(e.points) : e.points;
      if (e.kind === "height" && bounds) points = measuringRod(e.points, bounds);
      const geometry = new LineGeometry();
      geometry.setPositions(points);
      const line = new Line2(geometry, isHighlighted ? this.highlightMaterial : this.material);
      line.name = name;
      line.renderOrder = isHighlighted ? 10 : 1;
      line.computeLineDistances();
      this.group.add(line);
      this.lines.set(name, line);
    }
  }

  /** A zero-length tape of each material, so their shaders compile before the first body. */
  showPlaceholder() {
    for (const [name, material] of [
      ["placeholder", this.material],
      ["placeholder-highlight", this.highlightMaterial],
    ]) {
      const geometry = new LineGeometry();
      geometry.setPositions([0, 0, 0, 0, 0, 0]);
      const line = new Line2(geometry, material);
      this.group.add(line);
      this.lines.set(name, line);
    }
  }

  clear() {
    for (const line of this.lines.values()) {
      line.geometry.dispose();
      this.group.remove(line);
    }
    this.lines.clear();
  }

  dispose() {
    this.clear();
    this.material.dispose();
    this.highlightMaterial.dispose();
  }
}

// A height's explain is the landmark and its foot on the floor, a vertical through the body. It is
// drawn as a measuring rod beside the body instead: a tick from the landmark out to the rod, then
// the rod down to the floor, so it stays visible from the front and the side. The rod stands on
// the body's right, halfway out to the A-pose hand: clear of the leg, inside the arm's span.
const kRodOut = 0.5;

function measuringRod(points, bounds) {
  const [x, y, z] = points;
  const rodX = -kRodOut * Math.max(-bounds.min.x, bounds.max.x);
  return new Float32Array([x, y, z, rodX, y, z, rodX, 0, z]);
}

function closeLoop(points) {
  const out = new Float32Array(points.length + 3);
  out.set(points);
  out.set(points.subarray(0, 3), points.length);
  return out;
}
