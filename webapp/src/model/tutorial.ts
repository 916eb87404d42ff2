/** The tutorial's checklist: each move of the editor, ticked once the worker has done it. */

export type TutorialMove = "orbit" | "select" | "drag" | "add" | "remove" | "toggle" | "play";

export const TUTORIAL_MOVES: readonly { move: TutorialMove; label: string }[] = [
  { move: "orbit", label: "Turn the view: drag the background" },
  { move: "select", label: "Select a waypoint: click its dot" },
  { move: "drag", label: "Move the gripper: drag an arrow or ring" },
  { move: "add", label: "Add a waypoint: a gray dot, then “+”" },
  { move: "remove", label: "Remove a waypoint: “−”" },
  { move: "toggle", label: "Set the gripper: open, closed, holding" },
  { move: "play", label: "Play the trajectory: ▶" },
];

export class TutorialChecklist {
  private readonly done = new Set<TutorialMove>();
  private readonly listeners = new Set<() => void>();

  /** ``done``: moves already made (e.g. restored from a draft). */
  constructor(done: Iterable<TutorialMove> = []) {
    for (const m of done) if (TUTORIAL_MOVES.some((x) => x.move === m)) this.done.add(m);
  }

  /** Ticks ``m``; listeners run only when something new is ticked. */
  mark(m: TutorialMove): void {
    if (!TUTORIAL_MOVES.some((x) => x.move === m)) throw new Error(`unknown tutorial move ${String(m)}`);
    if (this.done.has(m)) return;
    this.done.add(m);
    for (const listener of [...this.listeners]) listener();
  }

  isDone(m: TutorialMove): boolean {
    return this.done.has(m);
  }

  get allDone(): boolean {
    return TUTORIAL_MOVES.every((x) => this.done.has(x.move));
  }

  get moves(): readonly { move: TutorialMove; label: string; done: boolean }[] {
    return TUTORIAL_MOVES.map((x) => ({ ...x, done: this.done.has(x.move) }));
  }

  /** The moves done so far, to save and pass back to the constructor. */
  get doneMoves(): TutorialMove[] {
    return TUTORIAL_MOVES.filter((x) => this.done.has(x.move)).map((x) => x.move);
  }

  subscribe(listener: () => void): () => void {
    this.listeners.add(listener);
    return () => this.listeners.delete(listener);
  }
}
