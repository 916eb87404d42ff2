/**
 * The target part as a moving CAD proxy, in the part frame: its points in the highlight colour
 * and its bounding box, moved rigidly by the joint (a lever rotates about its hinge, a knob
 * turns, a button presses in, a handle slides), plus a faint line showing the joint axis.
 */
import * as THREE from "three";
import { jointMatrix, type JointSpec } from "./jointDrive";
import { PART_HIGHLIGHT } from "./palette";
import { discTexture } from "./pointcloud";

export class PartProxy {
  readonly object = new THREE.Group();
  readonly box = new THREE.Box3();
  private readonly moving = new THREE.Group();
  private readonly pointsMaterial: THREE.PointsMaterial;
  private value = 0;

  constructor(points: readonly (readonly number[])[], readonly joint: JointSpec | null) {
    const xyz = new Float32Array(points.length * 3);
    points.forEach((p, i) => xyz.set([p[0] ?? 0, p[1] ?? 0, p[2] ?? 0], i * 3));
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(xyz, 3));
    geometry.computeBoundingBox();
    this.box.copy(geometry.boundingBox ?? new THREE.Box3(new THREE.Vector3(), new THREE.Vector3()));
    this.pointsMaterial = new THREE.PointsMaterial({
      color: PART_HIGHLIGHT,
      size: 0.004,
      sizeAttenuation: true,
      map: discTexture(),
      alphaTest: 0.5,
    });
    const cloud = new THREE.Points(geometry, this.pointsMaterial);

    const size = this.box.getSize(new THREE.Vector3()).max(new THREE.Vector3(0.004, 0.004, 0.004));
    const centre = this.box.getCenter(new THREE.Vector3());
    const boxGeometry = new THREE.BoxGeometry(size.x, size.y, size.z);
    const shell = new THREE.Mesh(
      boxGeometry,
      new THREE.MeshBasicMaterial({ color: PART_HIGHLIGHT, transparent: true, opacity: 0.12, depthWrite: false }),
    );
    const edges = new THREE.LineSegments(
      new THREE.EdgesGeometry(boxGeometry),
      new THREE.LineBasicMaterial({ color: PART_HIGHLIGHT, transparent: true, opacity: 0.7 }),
    );
    shell.position.copy(centre);
    edges.position.copy(centre);
    this.moving.add(cloud, shell, edges);
    this.moving.matrixAutoUpdate = false;
    this.object.add(this.moving);
    if (joint) this.object.add(this.axisMarker(joint, size.length()));
  }

  get jointValue(): number {
    return this.value;
  }

  /** The joint value as a fraction of its range (0 at rest), for the rest-pose dimming. */
  get travelled(): number {
    const j = this.joint;
    if (!j) return 0;
    const span = Math.max(Math.abs(j.lo), Math.abs(j.hi));
    return span > 0 ? Math.min(1, Math.abs(this.value) / span) : 0;
  }

  setJointValue(q: number): void {
    this.value = q;
    if (!this.joint) return;
    jointMatrix(this.joint, q, this.moving.matrix);
    this.moving.matrixWorldNeedsUpdate = true;
  }

  setPointSize(mm: number): void {
    this.pointsMaterial.size = mm / 1000;
  }

  private axisMarker(joint: JointSpec, extent: number): THREE.Object3D {
    const half = Math.max(0.05, extent * 0.75);
    const from = joint.origin.clone().addScaledVector(joint.axis, -half);
    const to = joint.origin.clone().addScaledVector(joint.axis, half);
    if (joint.type !== "revolute") {
      const centre = this.box.getCenter(new THREE.Vector3());
      const sign = joint.hi > 0 ? 1 : -1;
      const dir = joint.axis.clone().multiplyScalar(sign);
      const length = Math.max(0.03, Math.abs(joint.hi - joint.lo) + 0.02);
      return new THREE.ArrowHelper(dir, centre, length, PART_HIGHLIGHT, 0.012, 0.008);
    }
    const geometry = new THREE.BufferGeometry().setFromPoints([from, to]);
    const line = new THREE.Line(
      geometry,
      new THREE.LineDashedMaterial({ color: PART_HIGHLIGHT, dashSize: 0.01, gapSize: 0.007, transparent: true, opacity: 0.8 }),
    );
    line.computeLineDistances();
    return line;
  }
}
