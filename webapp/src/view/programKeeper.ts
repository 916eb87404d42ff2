/**
 * Keeps the shader programs of a shared renderer compiled from one 3D page to the next.
 *
 * three.js deletes a program once no material uses it any more, so every page would
 * compile its shaders again (in software WebGL, a second or more per page). The keeper
 * holds a clone of one material per program it has seen (never drawn, never disposed),
 * compiled once against the page's lights: the next page's materials of the same kind
 * find their program ready.
 */
import * as THREE from "three";

type Drawable = THREE.Mesh | THREE.Points | THREE.Line;

export class ProgramKeeper {
  private readonly kept = new THREE.Scene();
  private readonly keys = new Set<string>();

  constructor(private readonly renderer: THREE.WebGLRenderer) {}

  /** Pin the programs the objects of ``scenes`` are drawn with (call after a frame). */
  keep(camera: THREE.Camera, lights: THREE.Scene, ...scenes: THREE.Object3D[]): number {
    let added = 0;
    for (const root of scenes) {
      root.traverse((o) => {
        if (!(o instanceof THREE.Mesh || o instanceof THREE.Points || o instanceof THREE.Line)) return;
        for (const material of Array.isArray(o.material) ? o.material : [o.material]) {
          const program = (this.renderer.properties.get(material) as { currentProgram?: { cacheKey?: string } }).currentProgram;
          const key = program?.cacheKey;
          if (!key || this.keys.has(key)) continue;
          this.keys.add(key);
          const holder = (o as Drawable).clone(false) as Drawable;
          holder.material = material.clone();
          holder.matrixAutoUpdate = false;
          this.kept.add(holder);
          added++;
        }
      });
    }
    if (added) this.renderer.compile(this.kept, camera, lights);
    return added;
  }

  get programs(): number {
    return this.keys.size;
  }
}
