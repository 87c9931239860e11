// Turn and zoom in steps, for the buttons beside the 3D view: the single-pointer (and keyboard)
// alternative to dragging to orbit and pinching to zoom (WCAG 2.2 2.5.1, 2.5.7). They move the
// viewer's camera about the orbit target as OrbitControls would, within its distance limits.

export const kTurnStep = Math.PI / 8; // radians per press: 16 presses go once round
export const kZoomStep = 1.25; // distance factor per press

/**
 * Turns the body about the vertical axis through the orbit target; direction +1 turns it to the
 * right, as dragging it to the right does (the camera goes the other way round).
 */
export function turnView(viewer, direction) {
  const { camera, controls } = viewer;
  const offset = camera.position.clone().sub(controls.target);
  offset.applyAxisAngle(camera.up, -direction * kTurnStep); // camera.up is +Y
  camera.position.copy(controls.target).add(offset);
  settle(viewer);
}

/** Moves the camera towards the target (direction -1, zoom in) or away from it (+1). */
export function zoomView(viewer, direction) {
  const { camera, controls } = viewer;
  const offset = camera.position.clone().sub(controls.target);
  const distance = offset.length();
  const wanted = distance * kZoomStep ** direction;
  const clamped = Math.min(controls.maxDistance, Math.max(controls.minDistance, wanted));
  camera.position.copy(controls.target).addScaledVector(offset, clamped / distance);
  settle(viewer);
}

function settle(viewer) {
  viewer.framedView = null; // as after a drag: a resize keeps the user's view
  viewer.controls.update();
  viewer.render();
}
