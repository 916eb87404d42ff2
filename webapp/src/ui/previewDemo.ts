/**
 * MTurk preview: the server stores nothing and hands out no assignment, so the page shows
 * this built-in example (a machine with a lever) read-only, to show what the task is like.
 */
import type { AssignmentPayload } from "../api/client";

const PIVOT = [0, 0.9, -0.2] as const; // part frame origin, world (sensor at the origin, z up)

function rand(seed: number): () => number {
  let s = seed >>> 0;
  return () => ((s = (s * 1664525 + 1013904223) >>> 0) / 2 ** 32);
}

/** A binary little-endian PLY of `xyz` and `rgb`. */
function ply(xyz: number[], rgb: number[]): ArrayBuffer {
  const n = xyz.length / 3;
  const header = `ply\nformat binary_little_endian 1.0\nelement vertex ${n}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n`;
  const head = new TextEncoder().encode(header);
  const buffer = new ArrayBuffer(head.length + n * 15);
  new Uint8Array(buffer).set(head);
  const view = new DataView(buffer, head.length);
  for (let i = 0; i < n; i++) {
    for (let k = 0; k < 3; k++) view.setFloat32(i * 15 + k * 4, xyz[i * 3 + k]!, true);
    for (let k = 0; k < 3; k++) view.setUint8(i * 15 + 12 + k, rgb[i * 3 + k]!);
  }
  return buffer;
}

export function previewAssignment(): { payload: AssignmentPayload; ply: ArrayBuffer } {
  const r = rand(7);
  const xyz: number[] = [];
  const rgb: number[] = [];
  const add = (x: number, y: number, z: number, c: [number, number, number]): void => {
    const j = (r() - 0.5) * 24;
    xyz.push(x, y, z);
    rgb.push(...c.map((v) => Math.max(0, Math.min(255, Math.round(v + j)))));
  };
  // The machine: front face, top and a side, as a depth sensor at the origin sees it.
  for (let i = 0; i < 9000; i++) add(-0.18 + 0.36 * r(), 0.92, -0.5 + 0.42 * r(), [150, 36, 40]);
  for (let i = 0; i < 3000; i++) add(-0.18 + 0.36 * r(), 0.92 + 0.3 * r(), -0.08, [120, 28, 32]);
  for (let i = 0; i < 2500; i++) add(-0.18, 0.92 + 0.3 * r(), -0.5 + 0.42 * r(), [110, 26, 30]);
  for (let i = 0; i < 2500; i++) add(-0.3 + 0.6 * r(), 0.8 + 0.5 * r(), -0.5, [90, 92, 96]);
  // The lever (part frame: axes = world axes, origin at its hinge).
  const part: number[][] = [];
  for (let i = 0; i < 900; i++) {
    const p = [(r() - 0.5) * 0.02, -0.012 - 0.01 * r(), -0.09 * r()];
    part.push(p);
    add(PIVOT[0] + p[0]!, PIVOT[1] + p[1]!, PIVOT[2] + p[2]!, [30, 30, 34]);
  }
  const q: [number, number, number, number] = [-Math.SQRT1_2, 0, 0, Math.SQRT1_2]; // approach +y
  const turned = (a: number): [number, number, number, number] => {
    const s = Math.sin(a / 2);
    const c = Math.cos(a / 2);
    // rotation about x by a, then the approach rotation
    return [s * q[3] + c * q[0], 0, 0, c * q[3] - s * q[0]];
  };
  const at = (a: number): [number, number, number] => {
    const [y, z] = [-0.02, -0.07];
    return [0, y * Math.cos(a) - z * Math.sin(a), y * Math.sin(a) + z * Math.cos(a)];
  };
  const payload: AssignmentPayload = {
    id: 0,
    session_id: 0,
    kind: "task",
    position: 0,
    status: "open",
    instruction: "Pull the lever towards you to start the brewing.",
    object: { name: "preview", kind: "espresso machine", display_name: "Espresso machine" },
    scene: { url: "", levels_of_detail: [0], lod_points: [xyz.length / 3], n_points: xyz.length / 3 },
    part: {
      name: "lever",
      label: "lever",
      frame: { origin: [...PIVOT], rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]] },
      points: part,
      joint: { type: "revolute", axis: [1, 0, 0], origin: [0, 0, 0], range: [-0.6, 0] },
    },
    manual: {
      name: "espresso machine",
      steps: [
        { part: "lever", instruction: "Pull the lever towards you to start the brewing." },
        { part: "knob", instruction: "Turn the knob to choose the strength." },
      ],
      step: 0,
    },
    seed: {
      case: "default",
      source: null,
      waypoints: [
        { gripper: "open", translation: [0, -0.16, -0.07], rotation: q },
        { gripper: "open", translation: at(0), rotation: q },
        { gripper: "holding", translation: at(0), rotation: q },
        { gripper: "holding", translation: at(-0.3), rotation: turned(-0.3) },
        { gripper: "holding", translation: at(-0.55), rotation: turned(-0.55) },
        { gripper: "open", translation: at(-0.55), rotation: turned(-0.55) },
        { gripper: "open", translation: [0, -0.18, -0.02], rotation: turned(-0.55) },
      ],
    },
    limits: { max_waypoints: 200, workspace_half_extent_m: 1.5 },
    lease_s: 900, // a preview reserves nothing: the editor never renews it
    checks: { near_part_m: 0.03, unchanged_seed_m: 0.001, unchanged_seed_deg: 0.5 }, // read-only: never checked
  };
  return { payload, ply: ply(xyz, rgb) };
}
