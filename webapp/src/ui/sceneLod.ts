/**
 * Which levels of detail of the scene PLY to fetch: the coarsest first (the appliance on
 * the screen at once), then the finest that keeps both under 1 MB together, or the finest
 * of all with `detail=full` in the link (fast connections, measurement).
 */
import type { components } from "../api/schema";

type SceneRef = components["schemas"]["SceneRef"];

/** x, y, z float32 + r, g, b uint8 per point, before gzip. */
const BYTES_PER_POINT = 15;
export const MAX_SCENE_BYTES = 1_000_000;

function levelsBySize(scene: SceneRef): { lod: number; points: number }[] {
  return scene.levels_of_detail
    .map((lod, i) => ({ lod, points: scene.lod_points[i] ?? scene.n_points }))
    .sort((a, b) => a.points - b.points || a.lod - b.lod);
}

/** The finest level whose uncompressed PLY is under ``maxBytes`` (else the coarsest). */
export function chooseLod(scene: SceneRef, maxBytes: number = MAX_SCENE_BYTES): number {
  const levels = levelsBySize(scene);
  if (levels.length === 0) return 0;
  let best = levels[0]!.lod;
  for (const { lod, points } of levels) if (points * BYTES_PER_POINT < maxBytes) best = lod;
  return best;
}

/**
 * The levels to fetch, in order: the coarsest, then (when finer levels exist) the finest
 * that keeps the two under ``maxBytes`` together; a single level when nothing finer fits.
 */
export function loadPlan(scene: SceneRef, maxBytes: number = MAX_SCENE_BYTES): number[] {
  const levels = levelsBySize(scene);
  if (levels.length === 0) return [0];
  const coarsest = levels[0]!;
  const finer = { ...scene, levels_of_detail: [] as number[], lod_points: [] as number[] };
  for (const { lod, points } of levels.slice(1)) {
    if (points === coarsest.points) continue;
    finer.levels_of_detail.push(lod);
    finer.lod_points.push(points);
  }
  const rest = maxBytes - coarsest.points * BYTES_PER_POINT;
  if (finer.levels_of_detail.length === 0 || finer.lod_points[0]! * BYTES_PER_POINT >= rest) return [coarsest.lod];
  return [coarsest.lod, chooseLod(finer, rest)];
}

/** The size cap for the page's link: none with `detail=full`, else MAX_SCENE_BYTES. */
export function maxSceneBytes(search: string): number {
  return new URLSearchParams(search).get("detail") === "full" ? Infinity : MAX_SCENE_BYTES;
}
