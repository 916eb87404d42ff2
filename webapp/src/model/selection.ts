/**
 * The supervoxels picked for a part: add (click, brush), remove (shift-click), grow by
 * neighbours (the scene's adjacency graph). Pure: no DOM, no three.js.
 */
export type Adjacency = ReadonlyMap<number, readonly number[]>;

/** The adjacency lists of an (E, 2) edge list of the scene's supervoxel graph. */
export function adjacencyOf(edges: readonly (readonly number[])[]): Adjacency {
  const graph = new Map<number, number[]>();
  for (const edge of edges) {
    const a = edge[0];
    const b = edge[1];
    if (a === undefined || b === undefined || a === b) continue;
    (graph.get(a) ?? graph.set(a, []).get(a)!).push(b);
    (graph.get(b) ?? graph.set(b, []).get(b)!).push(a);
  }
  return graph;
}

export class SupervoxelSelection {
  private readonly chosen = new Set<number>();
  private readonly listeners = new Set<() => void>();

  constructor(
    private readonly adjacency: Adjacency = new Map(),
    /** Supervoxels that may not be picked (other parts already hold them). */
    private readonly taken: ReadonlySet<number> = new Set(),
  ) {}

  get size(): number {
    return this.chosen.size;
  }

  has(id: number): boolean {
    return this.chosen.has(id);
  }

  /** The picked supervoxels, ascending. */
  values(): number[] {
    return [...this.chosen].sort((a, b) => a - b);
  }

  /** Add supervoxels (those other parts hold are skipped); how many were new. */
  add(...ids: number[]): number {
    let added = 0;
    for (const id of ids) {
      if (id < 0 || this.taken.has(id) || this.chosen.has(id)) continue;
      this.chosen.add(id);
      added++;
    }
    if (added) this.emit();
    return added;
  }

  remove(...ids: number[]): number {
    let removed = 0;
    for (const id of ids) if (this.chosen.delete(id)) removed++;
    if (removed) this.emit();
    return removed;
  }

  /** Add every neighbour of the selection (one ring); how many were new. */
  grow(): number {
    const ring: number[] = [];
    for (const id of this.chosen) for (const n of this.adjacency.get(id) ?? []) if (!this.chosen.has(n)) ring.push(n);
    return this.add(...ring);
  }

  /** Replace the selection (e.g. with a part's supervoxels, to edit it). */
  set(ids: readonly number[]): void {
    this.chosen.clear();
    for (const id of ids) if (id >= 0) this.chosen.add(id);
    this.emit();
  }

  clear(): void {
    if (this.chosen.size === 0) return;
    this.chosen.clear();
    this.emit();
  }

  subscribe(listener: () => void): () => void {
    this.listeners.add(listener);
    return () => this.listeners.delete(listener);
  }

  private emit(): void {
    for (const listener of [...this.listeners]) listener();
  }
}
