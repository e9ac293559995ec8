import * as THREE from "three";
import { describe, expect, it } from "vitest";
import { dragPlane, hitGround, hitPlane, hitsSphere, pointerRay, toNdc } from "./picking";

function camera(pos: [number, number, number], look: [number, number, number]) {
  const cam = new THREE.PerspectiveCamera(50, 1.5, 0.05, 100);
  cam.up.set(0, 0, 1);
  cam.position.set(...pos);
  cam.lookAt(...look);
  cam.updateMatrixWorld(true);
  return cam;
}

describe("picking", () => {
  it("maps a pointer to device coordinates", () => {
    const rect = { left: 10, top: 20, width: 200, height: 100 };
    expect(toNdc(110, 70, rect).toArray()).toEqual([0, 0]);
    expect(toNdc(10, 20, rect).toArray()).toEqual([-1, 1]);
    expect(toNdc(210, 120, rect).toArray()).toEqual([1, -1]);
  });

  it("finds the ground point under the pointer", () => {
    const cam = camera([-3, -2, 2], [1, 0.5, 0]);
    const p = hitGround(pointerRay(cam, new THREE.Vector2(0, 0)))!;
    expect(p.x).toBeCloseTo(1);
    expect(p.y).toBeCloseTo(0.5);
    expect(p.z).toBeCloseTo(0);
    // any ground point projects back to the pointer that hits it
    const q = new THREE.Vector3(0.3, -0.7, 0);
    const ndc = q.clone().project(cam);
    const hit = hitGround(pointerRay(cam, new THREE.Vector2(ndc.x, ndc.y)))!;
    expect(hit.distanceTo(q)).toBeLessThan(1e-6);
    // above the horizon: no ground
    expect(hitGround(pointerRay(cam, new THREE.Vector2(0, 0.99)))).toBeNull();
  });

  it("works in a frame rotated to y-up (a scene that turns MuJoCo's z-up world)", () => {
    const root = new THREE.Group();
    root.rotation.x = -Math.PI / 2; // MuJoCo z -> three y
    const cam = new THREE.PerspectiveCamera(50, 1, 0.05, 100);
    cam.position.set(2, 1.5, 3); // y up here
    cam.lookAt(0, 0, 0);
    cam.updateMatrixWorld(true);
    const q = new THREE.Vector3(0.5, 0.2, 0); // MuJoCo's ground point
    const w = root.localToWorld(q.clone());
    const ndc = w.clone().project(cam);
    const hit = hitGround(pointerRay(cam, new THREE.Vector2(ndc.x, ndc.y), root))!;
    expect(hit.distanceTo(q)).toBeLessThan(1e-6);
  });

  it("drags on a plane facing the camera through the point", () => {
    const cam = camera([3, 0, 1.2], [0, 0, 1.2]);
    const center = new THREE.Vector3(0.3, 0.2, 1.2);
    const plane = dragPlane(cam, center);
    expect(plane.distanceToPoint(center)).toBeCloseTo(0);
    expect(Math.abs(plane.normal.x)).toBeCloseTo(1); // the camera looks along -x
    const target = new THREE.Vector3(0.3, -0.4, 1.5);
    const ndc = target.clone().project(cam);
    const ray = pointerRay(cam, new THREE.Vector2(ndc.x, ndc.y));
    const hit = hitPlane(ray, plane)!;
    expect(hit.distanceTo(target)).toBeLessThan(1e-6);
    const c = center.clone().project(cam);
    expect(hitsSphere(pointerRay(cam, new THREE.Vector2(c.x, c.y)), center, 0.05)).toBe(true);
    expect(hitsSphere(ray, center, 0.05)).toBe(false);
  });
});
