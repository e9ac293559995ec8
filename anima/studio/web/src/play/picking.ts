// Mouse picking in the play view: a pointer position to a ray, the ray to the ground
// (z = 0, MuJoCo's world: z up) or to the drag plane (facing the camera, through the
// dragged sphere). Pure three.js math, no renderer.

import * as THREE from "three";

/** Normalized device coordinates (-1..1, y up) of a pointer inside ``rect``. */
export function toNdc(clientX: number, clientY: number, rect: { left: number; top: number; width: number; height: number }): THREE.Vector2 {
  return new THREE.Vector2(
    ((clientX - rect.left) / Math.max(rect.width, 1)) * 2 - 1,
    -((clientY - rect.top) / Math.max(rect.height, 1)) * 2 + 1,
  );
}

/** The ray from ``camera`` through ``ndc``, in the frame of ``frame`` (the object whose local
 * coordinates are MuJoCo's world; the scene itself when omitted). */
export function pointerRay(camera: THREE.Camera, ndc: THREE.Vector2, frame?: THREE.Object3D): THREE.Ray {
  const rc = new THREE.Raycaster();
  rc.setFromCamera(ndc, camera);
  const ray = rc.ray.clone();
  if (frame) {
    frame.updateWorldMatrix(true, false);
    const inv = frame.matrixWorld.clone().invert();
    ray.applyMatrix4(inv);
    ray.direction.normalize();
  }
  return ray;
}

/** Where ``ray`` meets the horizontal plane at height ``z`` (null if it never does: parallel,
 * or the plane behind the camera). */
export function hitGround(ray: THREE.Ray, z = 0): THREE.Vector3 | null {
  const plane = new THREE.Plane(new THREE.Vector3(0, 0, 1), -z);
  return ray.intersectPlane(plane, new THREE.Vector3());
}

/** The plane a dragged point moves in: through ``point``, facing the camera (its normal is
 * the camera's viewing direction, expressed in ``frame``'s coordinates when given). */
export function dragPlane(camera: THREE.Camera, point: THREE.Vector3, frame?: THREE.Object3D): THREE.Plane {
  const dir = new THREE.Vector3();
  camera.getWorldDirection(dir);
  if (frame) {
    frame.updateWorldMatrix(true, false);
    const rot = new THREE.Matrix3().setFromMatrix4(frame.matrixWorld).invert();
    dir.applyMatrix3(rot).normalize();
  }
  return new THREE.Plane().setFromNormalAndCoplanarPoint(dir, point);
}

/** Where ``ray`` meets ``plane``, or null. */
export function hitPlane(ray: THREE.Ray, plane: THREE.Plane): THREE.Vector3 | null {
  return ray.intersectPlane(plane, new THREE.Vector3());
}

/** Whether ``ray`` passes within ``radius`` of ``center`` (a click on a target sphere). */
export function hitsSphere(ray: THREE.Ray, center: THREE.Vector3, radius: number): boolean {
  return ray.intersectsSphere(new THREE.Sphere(center, radius));
}
