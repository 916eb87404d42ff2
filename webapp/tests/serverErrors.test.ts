import { describe, expect, it } from "vitest";
import { ApiError } from "../src/api/client";
import { inWorkerWords } from "../src/ui/serverErrors";

describe("inWorkerWords", () => {
  it("counts waypoints from 1 and names the field as the editor does", () => {
    const error = new ApiError(422, [
      { loc: ["body", "waypoints", 2, "translation"], msg: "x outside the workspace: within ±1.5 m of the part", type: "value_error" },
      { loc: ["body", "waypoints", 4, "rotation"], msg: "quaternion norm is 2.0000", type: "value_error" },
    ]);
    expect(inWorkerWords(error)).toEqual({
      text: "Waypoint 3, its position: x outside the workspace: within ±1.5 m of the part. Waypoint 5, its turn: quaternion norm is 2.0000",
      waypoint: 2,
    });
  });

  it("keeps messages about the whole trajectory and other errors as they are", () => {
    const few = new ApiError(422, [{ loc: ["body", "waypoints"], msg: "a demonstration needs at least two distinct waypoints", type: "value_error" }]);
    expect(inWorkerWords(few)).toEqual({ text: "a demonstration needs at least two distinct waypoints", waypoint: null });
    expect(inWorkerWords(new ApiError(409, "assignment 3 is already submitted")).text).toBe("assignment 3 is already submitted");
    expect(inWorkerWords(new Error("boom")).text).toBe("boom");
  });
});
