/**
 * The server's refusals in the worker's words: waypoints counted from 1 as the edit bar
 * counts them ("Waypoint 3: ..."), fields named as the editor names them, and which
 * waypoint to select and mark.
 */
import { ApiError } from "../api/client";

const FIELDS: Record<string, string> = {
  translation: "its position",
  rotation: "its turn",
  gripper: "its gripper state",
};

export interface WorkerError {
  text: string;
  /** the waypoint (0-based) the error is about, to select and mark */
  waypoint: number | null;
}

/** ``error`` as the worker reads it; a 422 naming waypoints speaks of "Waypoint N". */
export function inWorkerWords(error: unknown): WorkerError {
  if (!(error instanceof ApiError)) return { text: error instanceof Error ? error.message : String(error), waypoint: null };
  if (error.fields.length === 0) return { text: error.message, waypoint: null };
  let waypoint: number | null = null;
  const parts = error.fields.map(({ path, message }) => {
    if (path[0] === "waypoints" && typeof path[1] === "number") {
      waypoint ??= path[1];
      const field = typeof path[2] === "string" ? FIELDS[path[2]] ?? path[2] : null;
      return `Waypoint ${path[1] + 1}${field ? `, ${field}` : ""}: ${message}`;
    }
    if (path[0] === "waypoints" && path.length === 1) return message;
    return path.length > 0 ? `${path.join(" ")}: ${message}` : message;
  });
  return { text: parts.join(". "), waypoint };
}
