/**
 * Which level of detail of the scene PLY to fetch: the finest that stays under 1 MB, or the
 * finest of all with `detail=full` in the link (fast connections, measurement).
 */
import type { components } from "../api/schema";

type SceneRef = components["schemas"]["SceneRef"];

/** x, y, z float32 + r, g, b uint8 per point, before gzip. */
const BYTES_PER_POINT = 15;
export const MAX_SCENE_BYTES = 1_000_000;

/** The finest level whose uncompressed PLY is under ``maxBytes`` (else the coarsest). */
export function chooseLod(scene: SceneRef, maxBytes: number = MAX_SCENE_BYTES): number {
  const levels = scene.levels_of_detail
    .map((lod, i) => ({ lod, points: scene.lod_points[i] ?? scene.n_points }))
    .sort((a, b) => a.points - b.points || a.lod - b.lod);
  if (levels.length === 0) return 0;
  let best = levels[0]!.lod;
  for (const { lod, points } of levels) if (points * BYTES_PER_POINT < maxBytes) best = lod;
  return best;
}

/** The size cap for the page's link: none with `detail=full`, else MAX_SCENE_BYTES. */
export function maxSceneBytes(search: string): number {
  return new URLSearchParams(search).get("detail") === "full" ? Infinity : MAX_SCENE_BYTES;
}
