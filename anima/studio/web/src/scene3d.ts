// The character (and its scene) in three.js, drawn from MuJoCo's geoms as the server
// describes them (GET /api/character/geoms, GET /api/play/{run}/geoms, the play
// socket's hello: the geoms, the meshes they use, the moving bodies) and posed with
// world body poses {name: [x, y, z, qw, qx, qy, qz]}.
// World: MuJoCo's, x forward, y left, z up.
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";

export interface Geom {
  name: string | null;
  type: string; // plane | sphere | capsule | ellipsoid | cylinder | box | mesh ...
  size: number[]; // MuJoCo's 3 numbers
  body: string | null; // a moving body's name, or null for a static geom (world pose)
  pos: number[];
  quat: number[]; // w, x, y, z
  rgba: number[];
  mesh?: string; // a mesh geom's mesh, a key of the model's meshes
}

/** One mesh: flat lists, vertices (x, y, z, ...) in the frame of the geoms using it. */
export interface MeshData {
  vertices: number[];
  faces: number[]; // three vertex indices per triangle
}

/** What the server sends to draw a model. */
export interface ModelDesc {
  geoms: Geom[];
  meshes: Record<string, MeshData>;
  bodies: string[];
}

export type BodyPoses = Record<string, number[]>; // name -> [x, y, z, qw, qx, qy, qz]

const FLOOR_HALF = 40; // m, a plane of size 0 (infinite) is drawn this big

/** three's (x, y, z, w) quaternion from MuJoCo's (w, x, y, z). */
export function quatFromMj(q: number[]): THREE.Quaternion {
  return new THREE.Quaternion(q[1] ?? 0, q[2] ?? 0, q[3] ?? 0, q[0] ?? 1);
}

function checkerTexture(): THREE.Texture {
  const c = document.createElement("canvas");
  c.width = c.height = 64;
  const g = c.getContext("2d")!;
  g.fillStyle = "#c9ced6";
  g.fillRect(0, 0, 64, 64);
  g.fillStyle = "#aeb5bf";
  g.fillRect(0, 0, 32, 32);
  g.fillRect(32, 32, 32, 32);
  const t = new THREE.CanvasTexture(c);
  t.wrapS = t.wrapT = THREE.RepeatWrapping;
  t.colorSpace = THREE.SRGBColorSpace;
  return t;
}

/** A mesh's three.js geometry: a triangle list, flat-shaded (each face its own normal). */
export function meshGeometry(m: MeshData): THREE.BufferGeometry {
  const indexed = new THREE.BufferGeometry();
  indexed.setAttribute("position", new THREE.Float32BufferAttribute(m.vertices, 3));
  indexed.setIndex(m.faces);
  const geo = indexed.toNonIndexed();
  indexed.dispose();
  geo.computeVertexNormals();
  return geo;
}

/** A three.js geometry for one MuJoCo geom (in the geom's own frame), or null (not drawn). */
export function geometryFor(g: Geom, meshes: Record<string, MeshData>): THREE.BufferGeometry | null {
  const [a = 0, b = 0, c = 0] = g.size;
  switch (g.type) {
    case "sphere":
      return new THREE.SphereGeometry(a, 20, 14);
    case "capsule": {
      const geo = new THREE.CapsuleGeometry(a, 2 * b, 6, 16);
      geo.rotateX(Math.PI / 2); // three: along y; MuJoCo: along z
      return geo;
    }
    case "cylinder": {
      const geo = new THREE.CylinderGeometry(a, a, 2 * b, 20);
      geo.rotateX(Math.PI / 2);
      return geo;
    }
    case "ellipsoid": {
      const geo = new THREE.SphereGeometry(1, 20, 14);
      geo.scale(a, b, c);
      return geo;
    }
    case "box":
      return new THREE.BoxGeometry(2 * a, 2 * b, 2 * c);
    case "plane": {
      const w = a > 0 ? 2 * a : 2 * FLOOR_HALF;
      const h = b > 0 ? 2 * b : 2 * FLOOR_HALF;
      return new THREE.PlaneGeometry(w, h); // in the xy plane, normal +z: MuJoCo's plane
    }
    case "mesh": {
      const m = g.mesh ? meshes[g.mesh] : undefined;
      return m ? meshGeometry(m) : null;
    }
    default:
      return null; // heightfields
  }
}

export class CharacterScene {
  scene: THREE.Scene;
  camera: THREE.PerspectiveCamera;
  renderer: THREE.WebGLRenderer;
  controls: OrbitControls;
  /** One group per moving body, posed by setBodies. */
  bodies = new Map<string, THREE.Group>();
  private parent: HTMLElement;
  private followed: string | null = null;
  private lastFollow: THREE.Vector3 | null = null;
  private frame = 0;
  private dirty = true;
  private resize: ResizeObserver | null = null;
  private disposed = false;

  constructor(canvasParent: HTMLElement, model: ModelDesc) {
    this.parent = canvasParent;
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xe8eef5);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.05, 200);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(2.6, -2.1, 1.5);
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    const canvas = this.renderer.domElement;
    canvas.classList.add("scene3d");
    canvas.style.display = "block";
    canvas.style.width = "100%";
    canvas.style.height = "100%";
    canvasParent.appendChild(canvas);

    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(0, 0, 0.9);
    this.controls.enableDamping = false;
    this.controls.addEventListener("change", () => this.requestRender());
    this.controls.update();

    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8f99, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.8);
    sun.position.set(3, -4, 6);
    this.scene.add(sun);

    for (const name of model.bodies) this.bodyGroup(name);
    this.addGeoms(model.geoms, model.meshes);

    this.fit();
    if (typeof ResizeObserver !== "undefined") {
      this.resize = new ResizeObserver(() => this.fit());
      this.resize.observe(canvasParent);
    }
    const loop = () => {
      if (this.disposed) return;
      this.frame = requestAnimationFrame(loop);
      if (this.dirty) this.render();
    };
    this.frame = requestAnimationFrame(loop);
  }

  private bodyGroup(name: string): THREE.Group {
    let g = this.bodies.get(name);
    if (!g) {
      g = new THREE.Group();
      g.name = name;
      this.bodies.set(name, g);
      this.scene.add(g);
    }
    return g;
  }

  /** Add geoms (moving ones under their body's group, static ones at their world pose). */
  addGeoms(geoms: Geom[], meshes: Record<string, MeshData>): void {
    for (const g of geoms) {
      const geo = geometryFor(g, meshes);
      const alpha = g.rgba?.[3] ?? 1;
      if (!geo || alpha <= 0) continue;
      let mat: THREE.Material;
      if (g.type === "plane") {
        const tex = checkerTexture();
        const p = (geo as THREE.PlaneGeometry).parameters;
        tex.repeat.set(p.width / 1.0, p.height / 1.0); // 1 m squares (two per tile)
        mat = new THREE.MeshStandardMaterial({ map: tex, roughness: 1 });
      } else {
        const [r = 0.5, gg = 0.5, b = 0.5] = g.rgba ?? [];
        mat = new THREE.MeshStandardMaterial({
          color: new THREE.Color(r, gg, b), roughness: 0.7, metalness: 0.05,
          transparent: alpha < 1, opacity: alpha,
        });
      }
      const mesh = new THREE.Mesh(geo, mat);
      mesh.name = g.name ?? "";
      mesh.position.set(g.pos[0] ?? 0, g.pos[1] ?? 0, g.pos[2] ?? 0);
      mesh.quaternion.copy(quatFromMj(g.quat ?? [1, 0, 0, 0]));
      if (g.body) this.bodyGroup(g.body).add(mesh);
      else this.scene.add(mesh);
    }
    this.requestRender();
  }

  /** Place the bodies: {name: [x, y, z, qw, qx, qy, qz]} in the world. */
  setBodies(poses: BodyPoses): void {
    for (const [name, p] of Object.entries(poses)) {
      const g = this.bodies.get(name);
      if (!g || !p || p.length < 7) continue;
      g.position.set(p[0], p[1], p[2]);
      g.quaternion.set(p[4], p[5], p[6], p[3]);
    }
    if (this.followed) {
      const g = this.bodies.get(this.followed);
      if (g) {
        const now = g.position.clone();
        if (this.lastFollow) {
          const d = now.clone().sub(this.lastFollow);
          this.camera.position.add(d);
          this.controls.target.add(d);
        } else {
          const offset = this.camera.position.clone().sub(this.controls.target);
          this.controls.target.copy(now);
          this.camera.position.copy(now).add(offset);
        }
        this.lastFollow = now;
        this.controls.update();
      }
    }
    this.requestRender();
  }

  /** Keep the camera at its offset from this body as it moves (null: a fixed camera). */
  follow(bodyName: string | null): void {
    this.followed = bodyName;
    this.lastFollow = null;
    this.requestRender();
  }

  requestRender(): void {
    this.dirty = true;
  }

  render(): void {
    if (this.disposed) return;
    this.dirty = false;
    this.renderer.render(this.scene, this.camera);
  }

  /** Match the canvas to its parent's size. */
  fit(): void {
    const w = Math.max(1, this.parent.clientWidth || 640);
    const h = Math.max(1, this.parent.clientHeight || 480);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  dispose(): void {
    this.disposed = true;
    cancelAnimationFrame(this.frame);
    this.resize?.disconnect();
    this.controls.dispose();
    this.scene.traverse((o) => {
      const m = o as THREE.Mesh;
      if (m.isMesh) {
        m.geometry.dispose();
        const mats = Array.isArray(m.material) ? m.material : [m.material];
        for (const mat of mats) {
          (mat as THREE.MeshStandardMaterial).map?.dispose();
          mat.dispose();
        }
      }
    });
    this.renderer.dispose();
    this.renderer.domElement.remove();
  }
}
