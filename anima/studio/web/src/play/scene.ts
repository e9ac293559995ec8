// The play view's 3D scene: A's CharacterScene (the character and the ground from the
// hello's geoms, orbit controls, follow camera) plus what steering needs: a sphere per 3D
// position target (dragged with the mouse on a plane facing the camera, orbiting off
// while dragging), a small dot at its measured position, and a ring per horizontal
// target (moved by a click on the ground).

import * as THREE from "three";
import { CharacterScene } from "../scene3d";
import { dragPlane, hitGround, hitPlane, hitsSphere, pointerRay, toNdc } from "./picking";
import type { Frame, Hello, PositionItem, Vec3 } from "./protocol";

const COLORS = [0xe0523b, 0x2f7fd8, 0x2aa876, 0xc58a12, 0x8e52c7, 0x1aa3a3];
const SPHERE_R = 0.05;
const CLICK_PX = 6; // a pointer that moved less than this between down and up clicked
const CLICK_MS = 600;

export interface SteerHandlers {
  /** A 3D target dragged to ``pos`` (``done``: the pointer was released). */
  drag?(label: string, pos: Vec3, done: boolean): void;
  /** A click on the ground at (x, y). */
  ground?(x: number, y: number): void;
}

interface Marker {
  item: PositionItem;
  target: THREE.Mesh; // sphere, or ring for a horizontal item
  measured: THREE.Mesh;
}

export class PlayScene {
  readonly view: CharacterScene;
  readonly markers = new Map<string, Marker>();
  private dragging: { label: string; plane: THREE.Plane; pointer: number; pos: THREE.Vector3 } | null = null;
  private down: { x: number; y: number; t: number } | null = null;
  private listeners: [string, EventListener][] = [];
  /** The root body the camera follows when following is on. */
  readonly root: string | null;

  constructor(
    private readonly parent: HTMLElement,
    hello: Hello,
    private handlers: SteerHandlers = {},
  ) {
    this.view = new CharacterScene(parent, hello);
    this.root = hello.bodies[0] ?? null; // a character's bodies begin with its root
    let k = 0;
    for (const item of hello.items) {
      if (item.kind !== "position") continue;
      this.addMarker(item, COLORS[k++ % COLORS.length]);
    }
    this.listen("pointerdown", (e) => this.onDown(e as PointerEvent));
    this.listen("pointermove", (e) => this.onMove(e as PointerEvent));
    this.listen("pointerup", (e) => this.onUp(e as PointerEvent));
    this.listen("pointercancel", (e) => this.onUp(e as PointerEvent));
  }

  get canvas(): HTMLCanvasElement {
    return this.view.renderer.domElement;
  }

  get camera(): THREE.PerspectiveCamera {
    return this.view.camera;
  }

  /** Capture-phase listeners on the canvas's parent: they run before OrbitControls' own
   * (on the canvas), so a press on a sphere can switch orbiting off first. */
  private listen(type: string, fn: EventListener): void {
    this.parent.addEventListener(type, fn, { capture: true });
    this.listeners.push([type, fn]);
  }

  private addMarker(item: PositionItem, color: number): void {
    let target: THREE.Mesh;
    if (item.horizontal_only) {
      const geo = new THREE.RingGeometry(0.13, 0.18, 40); // in the xy plane: the ground
      target = new THREE.Mesh(geo, new THREE.MeshBasicMaterial({ color, side: THREE.DoubleSide }));
    } else {
      target = new THREE.Mesh(
        new THREE.SphereGeometry(SPHERE_R, 20, 14),
        new THREE.MeshStandardMaterial({ color, transparent: true, opacity: 0.75, emissive: color, emissiveIntensity: 0.25 }),
      );
    }
    target.name = `target:${item.label}`;
    target.visible = false; // until a frame places it
    const measured = new THREE.Mesh(
      new THREE.SphereGeometry(item.horizontal_only ? 0.03 : 0.018, 12, 8),
      new THREE.MeshBasicMaterial({ color: 0x1d232a }),
    );
    measured.name = `measured:${item.label}`;
    measured.visible = false;
    this.view.scene.add(target, measured);
    this.markers.set(item.label, { item, target, measured });
  }

  /** Pose the character and place the markers from one frame. */
  update(frame: Frame): void {
    this.view.setBodies(frame.bodies);
    for (const [label, m] of this.markers) {
      const t = frame.targets[label];
      if (this.dragging?.label === label) {
        m.target.position.copy(this.dragging.pos);
        m.target.visible = true;
      } else if (Array.isArray(t)) {
        m.target.position.set(t[0], t[1], m.item.horizontal_only ? 0.006 : t[2]);
        m.target.visible = true;
      }
      const v = frame.values[label];
      if (Array.isArray(v) && v.every((x) => typeof x === "number")) {
        const [x, y, z] = v as number[];
        m.measured.position.set(x, y, m.item.horizontal_only ? 0.01 : z);
        m.measured.visible = true;
      } else {
        m.measured.visible = false;
      }
    }
    this.view.requestRender();
  }

  /** Move a marker at once (before the server's frame confirms it). */
  placeTarget(label: string, pos: Vec3): void {
    const m = this.markers.get(label);
    if (!m) return;
    m.target.position.set(pos[0], pos[1], m.item.horizontal_only ? 0.006 : pos[2]);
    m.target.visible = true;
    this.view.requestRender();
  }

  follow(on: boolean): void {
    this.view.follow(on ? this.root : null);
  }

  /** Where a world point shows on the page (client pixels): for tests and tooltips. */
  screenOf(p: Vec3): { x: number; y: number; visible: boolean } {
    const v = new THREE.Vector3(...p).project(this.camera);
    const r = this.canvas.getBoundingClientRect();
    return {
      x: r.left + ((v.x + 1) / 2) * r.width,
      y: r.top + ((1 - v.y) / 2) * r.height,
      visible: Math.abs(v.x) <= 1 && Math.abs(v.y) <= 1 && v.z >= -1 && v.z <= 1,
    };
  }

  /** The ground point (z = 0) under a client pixel, or null. */
  groundAt(clientX: number, clientY: number): Vec3 | null {
    const hit = hitGround(this.ray(clientX, clientY));
    return hit ? [hit.x, hit.y, 0] : null;
  }

  private ray(clientX: number, clientY: number): THREE.Ray {
    this.camera.updateMatrixWorld();
    return pointerRay(this.camera, toNdc(clientX, clientY, this.canvas.getBoundingClientRect()));
  }

  private sphereUnder(clientX: number, clientY: number): string | null {
    const ray = this.ray(clientX, clientY);
    let best: string | null = null;
    let bestD = Infinity;
    for (const [label, m] of this.markers) {
      if (m.item.horizontal_only || !m.target.visible) continue;
      // a little larger than drawn: easier to grab
      if (!hitsSphere(ray, m.target.position, SPHERE_R * 1.6)) continue;
      const d = m.target.position.distanceTo(ray.origin);
      if (d < bestD) {
        best = label;
        bestD = d;
      }
    }
    return best;
  }

  private onDown(e: PointerEvent): void {
    if (e.button !== 0 || e.target !== this.canvas) return;
    this.down = { x: e.clientX, y: e.clientY, t: performance.now() };
    const label = this.sphereUnder(e.clientX, e.clientY);
    if (!label) return;
    const m = this.markers.get(label)!;
    this.view.controls.enabled = false; // OrbitControls' pointerdown runs after this one
    this.dragging = {
      label,
      plane: dragPlane(this.camera, m.target.position),
      pointer: e.pointerId,
      pos: m.target.position.clone(),
    };
    try {
      this.canvas.setPointerCapture(e.pointerId);
    } catch {
      /* a synthetic event without an active pointer */
    }
    e.preventDefault();
    e.stopPropagation();
  }

  private onMove(e: PointerEvent): void {
    const d = this.dragging;
    if (!d || e.pointerId !== d.pointer) return;
    const hit = hitPlane(this.ray(e.clientX, e.clientY), d.plane);
    if (!hit) return;
    d.pos.copy(hit);
    this.placeTarget(d.label, [hit.x, hit.y, hit.z]);
    this.handlers.drag?.(d.label, [hit.x, hit.y, hit.z], false);
    e.stopPropagation();
  }

  private onUp(e: PointerEvent): void {
    const d = this.dragging;
    if (d && e.pointerId === d.pointer) {
      this.dragging = null;
      this.view.controls.enabled = true;
      try {
        this.canvas.releasePointerCapture(e.pointerId);
      } catch {
        /* not captured */
      }
      this.handlers.drag?.(d.label, [d.pos.x, d.pos.y, d.pos.z], true);
      this.down = null;
      e.stopPropagation();
      return;
    }
    const down = this.down;
    this.down = null;
    if (!down || e.type !== "pointerup" || e.button !== 0) return;
    const moved = Math.hypot(e.clientX - down.x, e.clientY - down.y);
    if (moved > CLICK_PX || performance.now() - down.t > CLICK_MS) return; // an orbit, not a click
    const p = this.groundAt(e.clientX, e.clientY);
    if (p) this.handlers.ground?.(p[0], p[1]);
  }

  dispose(): void {
    for (const [type, fn] of this.listeners) this.parent.removeEventListener(type, fn, { capture: true });
    this.listeners = [];
    this.view.dispose();
  }
}
