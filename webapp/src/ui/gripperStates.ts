/** The gripper's three states in the worker's words: the edit bar, the tutorial and help. */
import type { Gripper } from "../model/trajectory";

export interface GripperStateText {
  state: Gripper;
  label: string;
  /** one line: what the state is for */
  explanation: string;
}

export const GRIPPER_STATES: readonly GripperStateText[] = [
  { state: "open", label: "Open", explanation: "fingers apart: to reach the part, or to let it go" },
  { state: "closed", label: "Closed", explanation: "fingers shut on nothing: to push or press with the tips" },
  { state: "holding", label: "Holding", explanation: "fingers closed on the part: it moves with the gripper" },
];

export function gripperText(state: Gripper): GripperStateText {
  return GRIPPER_STATES.find((s) => s.state === state)!;
}
