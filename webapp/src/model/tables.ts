/** Sorting and binning for the dashboard's tables and histograms. Pure. */
export type SortDirection = "asc" | "desc";
export type Cell = string | number | boolean | null | undefined;

/** Rows sorted by ``key`` (stable); empty values (null, undefined, NaN) always last. */
export function sortRows<T>(rows: readonly T[], value: (row: T) => Cell, direction: SortDirection): T[] {
  const sign = direction === "asc" ? 1 : -1;
  const empty = (v: Cell): boolean => v === null || v === undefined || (typeof v === "number" && Number.isNaN(v));
  return rows
    .map((row, index) => ({ row, index, v: value(row) }))
    .sort((a, b) => {
      const ea = empty(a.v);
      const eb = empty(b.v);
      if (ea || eb) return ea === eb ? a.index - b.index : ea ? 1 : -1;
      const c =
        typeof a.v === "string" && typeof b.v === "string"
          ? a.v.localeCompare(b.v, undefined, { numeric: true })
          : Number(a.v) - Number(b.v);
      return c === 0 ? a.index - b.index : sign * c;
    })
    .map((x) => x.row);
}

export interface Histogram {
  /** bin edges, ``counts.length + 1`` of them */
  edges: number[];
  counts: number[];
}

/** Counts of finite ``values`` in bins of ``width`` from 0 (the last bin takes the rest). */
export function histogram(values: readonly number[], width: number, maxBins = 12): Histogram {
  if (!(width > 0)) throw new RangeError(`a bin width must be positive, got ${width}`);
  const finite = values.filter((v) => Number.isFinite(v) && v >= 0);
  const top = finite.length ? Math.max(...finite) : 0;
  const bins = Math.max(1, Math.min(maxBins, Math.floor(top / width) + 1));
  const counts = new Array<number>(bins).fill(0);
  for (const v of finite) counts[Math.min(bins - 1, Math.floor(v / width))]! += 1;
  const edges = Array.from({ length: bins + 1 }, (_, k) => k * width);
  return { edges, counts };
}

/** The next free object name of the ``objNNN`` kind (e.g. obj123 after obj122). */
export function nextObjectName(names: readonly string[]): string {
  let top = 0;
  for (const name of names) {
    const m = /^obj(\d+)$/.exec(name);
    if (m) top = Math.max(top, Number(m[1]));
  }
  return `obj${String(top + 1).padStart(3, "0")}`;
}
