/** Which level of detail of the scene PLY to fetch: the finest that stays under 1 MB. */
import type { components } from "../api/schema";

type SceneRef = components["schemas"]["SceneRef"];

/** The server's default point budgets per level (server/config.py `scene_lod_points`). */
export const LOD_POINT_BUDGETS: readonly number[] = [4_000, 16_000, 64_000];
/** x, y, z float32 + r, g, b uint8 per point, before gzip. */
const BYTES_PER_POINT = 15;
const MAX_BYTES = 1_000_000;

export function chooseLod(scene: SceneRef): number {
  const levels = [...scene.levels_of_detail].sort((a, b) => a - b);
  if (levels.length === 0) return 0;
  let best = levels[0]!;
  for (const lod of levels) {
    const budget = LOD_POINT_BUDGETS[lod];
    const points = Math.min(scene.n_points, budget ?? Infinity);
    if (points * BYTES_PER_POINT < MAX_BYTES) best = lod;
  }
  return best;
}
