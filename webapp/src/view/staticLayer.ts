/**
 * A cache for what does not move: the big scene cloud is rendered once into a colour + depth
 * target and, while the camera stays put (playback, editing), each frame only copies that
 * image and depth back and draws the moving objects over it. Orbiting renders directly
 * (thinned by the viewer's AdaptiveDetail).
 */
import * as THREE from "three";

/** Below this many points a direct render is as cheap as the copy. */
export const CACHE_MIN_POINTS = 50_000;

const COPY_VERTEX = /* glsl */ `
varying vec2 vUv;
void main() {
  vUv = uv;
  gl_Position = vec4(position.xy, 0.0, 1.0);
}`;

const COPY_FRAGMENT = /* glsl */ `
uniform sampler2D tColor;
uniform sampler2D tDepth;
varying vec2 vUv;
void main() {
  float depth = texture2D(tDepth, vUv).x;
  if (depth >= 1.0) discard; // nothing there: the screen's clear colour shows
  gl_FragColor = linearToOutputTexel(texture2D(tColor, vUv));
  gl_FragDepth = depth;
}`;

export class StaticLayer {
  readonly scene = new THREE.Scene();
  private target: THREE.WebGLRenderTarget | null = null;
  private valid = false;
  private readonly copyScene = new THREE.Scene();
  private readonly copyCamera = new THREE.OrthographicCamera(-1, 1, 1, -1, 0, 1);
  private readonly copyMaterial = new THREE.ShaderMaterial({
    uniforms: { tColor: { value: null }, tDepth: { value: null } },
    vertexShader: COPY_VERTEX,
    fragmentShader: COPY_FRAGMENT,
    depthTest: true,
    depthWrite: true,
    depthFunc: THREE.AlwaysDepth,
  });

  constructor() {
    const quad = new THREE.Mesh(new THREE.PlaneGeometry(2, 2), this.copyMaterial);
    quad.frustumCulled = false;
    this.copyScene.add(quad);
  }

  invalidate(): void {
    this.valid = false;
  }

  private pointCount(): number {
    let n = 0;
    this.scene.traverse((o) => {
      if (o instanceof THREE.Points && o.visible) n += o.geometry.drawRange.count === Infinity ? o.geometry.getAttribute("position").count : o.geometry.drawRange.count;
    });
    return n;
  }

  /**
   * Render the static layer and then `scene` over it. `direct`: the camera moved or the
   * layer is thinned for motion, so render it straight to the screen, and cache nothing.
   */
  render(renderer: THREE.WebGLRenderer, scene: THREE.Scene, camera: THREE.PerspectiveCamera, direct: boolean): void {
    if (direct) this.valid = false;
    const autoClear = renderer.autoClear;
    renderer.autoClear = false;
    renderer.clear();
    if (direct || this.pointCount() < CACHE_MIN_POINTS) {
      renderer.render(this.scene, camera);
    } else {
      const target = this.ensureTarget(renderer);
      if (!this.valid) {
        renderer.setRenderTarget(target);
        renderer.clear();
        renderer.render(this.scene, camera);
        renderer.setRenderTarget(null);
        this.valid = true;
      }
      this.copyMaterial.uniforms.tColor!.value = target.texture;
      this.copyMaterial.uniforms.tDepth!.value = target.depthTexture;
      renderer.render(this.copyScene, this.copyCamera);
    }
    renderer.render(scene, camera);
    renderer.autoClear = autoClear;
  }

  dispose(): void {
    this.target?.dispose();
    this.target = null;
    this.copyMaterial.dispose();
  }

  private ensureTarget(renderer: THREE.WebGLRenderer): THREE.WebGLRenderTarget {
    const size = renderer.getDrawingBufferSize(new THREE.Vector2());
    if (this.target && this.target.width === size.x && this.target.height === size.y) return this.target;
    this.target?.dispose();
    this.target = new THREE.WebGLRenderTarget(size.x, size.y, {
      type: THREE.HalfFloatType, // linear colour, encoded for the screen by the copy
      depthTexture: new THREE.DepthTexture(size.x, size.y),
    });
    this.valid = false;
    return this.target;
  }
}
