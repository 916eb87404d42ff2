/**
 * A manual being written: ordered steps (part + instruction) to add, reorder, edit and
 * delete, saved whole (``PUT /admin/manuals/{id}``). Pure: no DOM.
 */
export interface StepDraft {
  partId: number;
  instruction: string;
}

export class ManualDraft {
  private list: StepDraft[];
  private readonly saved: string;

  constructor(steps: readonly StepDraft[] = []) {
    this.list = steps.map((s) => ({ ...s }));
    this.saved = JSON.stringify(this.list);
  }

  get steps(): readonly StepDraft[] {
    return this.list;
  }

  /** Changed since it was loaded. */
  get dirty(): boolean {
    return JSON.stringify(this.list) !== this.saved;
  }

  add(partId: number, instruction = ""): number {
    this.list.push({ partId, instruction });
    return this.list.length - 1;
  }

  edit(index: number, change: Partial<StepDraft>): void {
    const step = this.at(index);
    this.list[index] = { ...step, ...change };
  }

  /** Move step ``index`` up (-1) or down (+1); its new index (unchanged at either end). */
  move(index: number, by: -1 | 1): number {
    this.at(index);
    const to = index + by;
    if (to < 0 || to >= this.list.length) return index;
    const [step] = this.list.splice(index, 1);
    this.list.splice(to, 0, step!);
    return to;
  }

  remove(index: number): void {
    this.at(index);
    this.list.splice(index, 1);
  }

  /** What keeps it from being saved, or null. */
  problem(): string | null {
    if (this.list.length === 0) return "A manual needs at least one step.";
    const blank = this.list.findIndex((s) => !s.instruction.trim());
    if (blank >= 0) return `Step ${blank + 1} has no instruction.`;
    return null;
  }

  /** The body of the save request. */
  toWrite(): { steps: { part_id: number; instruction: string }[] } {
    return { steps: this.list.map((s) => ({ part_id: s.partId, instruction: s.instruction.trim() })) };
  }

  private at(index: number): StepDraft {
    const step = this.list[index];
    if (!step) throw new RangeError(`no step ${index}; the manual has ${this.list.length}`);
    return step;
  }
}
