/** The three.js stage: renderer, camera, orbit controls and on-demand rendering. */
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { BACKGROUND } from "./palette";
import { AdaptiveDetail } from "./adaptiveDetail";
import { StaticLayer } from "./staticLayer";

export interface ScreenPoint {
  x: number;
  y: number;
}

/** The renderer every viewer uses (one may be shared by several viewers, one at a time). */
export function createRenderer(): THREE.WebGLRenderer {
  const renderer = new THREE.WebGLRenderer({ antialias: true, powerPreference: "high-performance" });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
  renderer.setClearColor(BACKGROUND);
  renderer.domElement.setAttribute("aria-label", "3D view of the appliance and the gripper");
  renderer.domElement.tabIndex = 0;
  return renderer;
}

export interface ViewerOptions {
  /** Draw with this renderer (its WebGL context, with the shader programs it compiled)
   * instead of a new one; the viewer then leaves it undisposed. */
  renderer?: THREE.WebGLRenderer;
}

export class Viewer {
  readonly renderer: THREE.WebGLRenderer;
  readonly scene = new THREE.Scene();
  readonly camera = new THREE.PerspectiveCamera(45, 1, 0.01, 100);
  readonly orbit: OrbitControls;
  /** What never moves (the scene cloud): cached while the camera stays put. */
  readonly staticLayer = new StaticLayer();
  /** The scene cloud thinned while the view moves, whole at rest. */
  readonly detail = new AdaptiveDetail(() => this.requestRender());
  framesRendered = 0;
  /** Playback runs: drawn with the moving budget although the camera stays put. */
  playing = false;
  private readonly lastCamera = new THREE.Matrix4();
  private readonly lastProjection = new THREE.Matrix4();
  private frameRequested = false;
  private readonly animators = new Set<(now: number) => boolean>();
  private readonly afterRender: Array<() => void> = [];
  private home = { target: new THREE.Vector3(), position: new THREE.Vector3(0, -1, 0.5) };
  private readonly resizeObserver: ResizeObserver;
  private readonly ownsRenderer: boolean;
  private disposed = false;

  constructor(
    readonly container: HTMLElement,
    options: ViewerOptions = {},
  ) {
    this.ownsRenderer = options.renderer === undefined;
    this.renderer = options.renderer ?? createRenderer();
    container.appendChild(this.renderer.domElement);

    this.camera.up.set(0, 0, 1); // the world frame is z up
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x445066, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(-1, -2, 3);
    this.scene.add(sun);

    this.orbit = new OrbitControls(this.camera, this.renderer.domElement);
    this.orbit.zoomToCursor = true;
    this.orbit.screenSpacePanning = true;
    this.orbit.addEventListener("change", () => this.requestRender());

    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(container);
    this.resize();
  }

  /** Render once on the next animation frame (coalesced). */
  requestRender(): void {
    if (this.frameRequested) return;
    this.frameRequested = true;
    requestAnimationFrame((now) => this.frame(now));
  }

  /** Run `step` every frame until it returns false (playback, tweens). */
  animate(step: (now: number) => boolean): void {
    this.animators.add(step);
    this.requestRender();
  }

  stopAnimation(step: (now: number) => boolean): void {
    this.animators.delete(step);
  }

  /** Called after every rendered frame until the returned function is called. */
  onAfterRender(fn: () => void): () => void {
    this.afterRender.push(fn);
    return () => {
      const i = this.afterRender.indexOf(fn);
      if (i >= 0) this.afterRender.splice(i, 1);
    };
  }

  setHome(target: THREE.Vector3, position: THREE.Vector3): void {
    this.home = { target: target.clone(), position: position.clone() };
    this.resetView();
  }

  resetView(): void {
    this.camera.position.copy(this.home.position);
    this.orbit.target.copy(this.home.target);
    this.camera.near = Math.max(0.005, this.home.position.distanceTo(this.home.target) / 200);
    this.camera.updateProjectionMatrix();
    this.orbit.update();
    this.requestRender();
  }

  /** A world point in CSS pixels of the page's viewport, or null when behind the camera. */
  screenOf(world: THREE.Vector3): ScreenPoint | null {
    this.camera.updateMatrixWorld();
    const ndc = world.clone().project(this.camera);
    if (ndc.z < -1 || ndc.z > 1) return null;
    const rect = this.renderer.domElement.getBoundingClientRect();
    return { x: rect.left + ((ndc.x + 1) / 2) * rect.width, y: rect.top + ((1 - ndc.y) / 2) * rect.height };
  }

  /** A ray from the camera through a pointer event's position. */
  rayAt(event: { clientX: number; clientY: number }): THREE.Raycaster {
    const rect = this.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(
      ((event.clientX - rect.left) / rect.width) * 2 - 1,
      -((event.clientY - rect.top) / rect.height) * 2 + 1,
    );
    const raycaster = new THREE.Raycaster();
    raycaster.setFromCamera(ndc, this.camera);
    return raycaster;
  }

  dispose(): void {
    this.disposed = true;
    this.resizeObserver.disconnect();
    this.animators.clear();
    this.orbit.dispose();
    this.detail.dispose();
    this.staticLayer.dispose();
    if (this.ownsRenderer) this.renderer.dispose();
    this.renderer.domElement.remove();
  }

  private resize(): void {
    const { clientWidth: w, clientHeight: h } = this.container;
    if (w === 0 || h === 0) return;
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = "100%";
    this.renderer.domElement.style.height = "100%";
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  private frame(now: number): void {
    const started = performance.now();
    this.frameRequested = false;
    if (this.disposed) return; // a frame asked for before the viewer went (a shared renderer draws on)
    for (const step of [...this.animators]) {
      if (!step(now)) this.animators.delete(step);
    }
    const camera = this.camera;
    camera.updateMatrixWorld();
    const moved = !camera.matrixWorld.equals(this.lastCamera) || !camera.projectionMatrix.equals(this.lastProjection);
    this.lastCamera.copy(camera.matrixWorld);
    this.lastProjection.copy(camera.projectionMatrix);
    if (this.detail.begin(now, moved || this.playing)) this.staticLayer.invalidate();
    this.staticLayer.render(this.renderer, this.scene, camera, moved || this.detail.moving);
    this.detail.end(performance.now() - started);
    this.framesRendered += 1;
    for (const fn of [...this.afterRender]) fn();
    if (this.animators.size > 0) this.requestRender();
  }
}
