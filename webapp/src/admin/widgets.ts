/**
 * The dashboard's building blocks: sortable tables, a histogram, status badges, labelled
 * fields, a confirm step. DOM only (three.js lives in src/view); no inline styles, so
 * that a strict content security policy (styles from self) holds.
 */
import { h } from "../ui/dom";
import { histogram as bins, sortRows, type Cell, type SortDirection } from "../model/tables";

export interface Column<T> {
  key: string;
  label: string;
  value: (row: T) => Cell;
  /** what the cell shows (default: the value, numbers rounded) */
  render?: (row: T) => Node | string;
  numeric?: boolean;
  title?: string;
}

export function formatNumber(v: Cell, digits = 1): string {
  if (v === null || v === undefined || (typeof v === "number" && !Number.isFinite(v))) return "—";
  if (typeof v === "number") return Number.isInteger(v) ? String(v) : v.toFixed(digits);
  if (typeof v === "boolean") return v ? "yes" : "no";
  return v;
}

/** A table whose header sorts it (click again to reverse); ``testId`` names its rows. */
export class SortableTable<T> {
  readonly el: HTMLTableElement;
  private rows: readonly T[] = [];
  private sortKey: string | null;
  private direction: SortDirection;
  private readonly body = h("tbody");
  private readonly head = h("tr");

  constructor(
    private readonly columns: readonly Column<T>[],
    private readonly options: { testId: string; rowId: (row: T) => string | number; onRow?: (row: T) => void; sort?: [string, SortDirection]; selected?: () => string | number | null },
  ) {
    this.sortKey = options.sort?.[0] ?? null;
    this.direction = options.sort?.[1] ?? "asc";
    this.el = h("table", { class: "table", "data-testid": options.testId }, h("thead", {}, this.head), this.body);
    this.renderHead();
  }

  setRows(rows: readonly T[]): void {
    this.rows = rows;
    this.renderBody();
  }

  sortBy(key: string, direction?: SortDirection): void {
    this.direction = direction ?? (this.sortKey === key && this.direction === "asc" ? "desc" : key === this.sortKey ? "asc" : this.defaultDirection(key));
    this.sortKey = key;
    this.renderHead();
    this.renderBody();
  }

  refresh(): void {
    this.renderBody();
  }

  private defaultDirection(key: string): SortDirection {
    return this.columns.find((c) => c.key === key)?.numeric ? "desc" : "asc";
  }

  private renderHead(): void {
    this.head.replaceChildren(
      ...this.columns.map((c) => {
        const sorted = c.key === this.sortKey;
        const button = h(
          "button",
          { type: "button", class: "th-sort", "data-testid": `sort-${c.key}`, title: c.title ?? `Sort by ${c.label}`, onclick: () => this.sortBy(c.key) },
          c.label,
          sorted ? h("span", { class: "sort-mark", "aria-hidden": "true" }, this.direction === "asc" ? " ▲" : " ▼") : null,
        );
        return h("th", { class: c.numeric ? "num" : "", "aria-sort": sorted ? (this.direction === "asc" ? "ascending" : "descending") : "none" }, button);
      }),
    );
  }

  private renderBody(): void {
    const column = this.columns.find((c) => c.key === this.sortKey);
    const rows = column ? sortRows(this.rows, column.value, this.direction) : [...this.rows];
    const selected = this.options.selected?.() ?? null;
    this.body.replaceChildren(
      ...rows.map((row) => {
        const id = this.options.rowId(row);
        const tr = h(
          "tr",
          { "data-testid": `${this.options.testId}-row-${id}`, class: [this.options.onRow ? "clickable" : "", id === selected ? "selected" : ""].join(" ").trim() },
          ...this.columns.map((c) => h("td", { class: c.numeric ? "num" : "" }, c.render ? c.render(row) : formatNumber(c.value(row)))),
        );
        if (this.options.onRow) {
          tr.tabIndex = 0;
          tr.addEventListener("click", (e) => {
            if ((e.target as HTMLElement).closest("button, a, input, select, textarea")) return;
            this.options.onRow?.(row);
          });
          tr.addEventListener("keydown", (e) => {
            if (e.key === "Enter") this.options.onRow?.(row);
          });
        }
        return tr;
      }),
    );
    if (rows.length === 0) this.body.append(h("tr", {}, h("td", { class: "empty", colspan: this.columns.length }, "Nothing here yet.")));
  }
}

/** A histogram of ``values`` on a canvas: bars of ``width``, axis labels, a marker line. */
export function drawHistogram(canvas: HTMLCanvasElement, values: readonly number[], width: number, label: string, marker?: number): void {
  const { edges, counts } = bins(values, width);
  const ratio = Math.min(2, window.devicePixelRatio || 1);
  const w = canvas.clientWidth || 520;
  const hgt = canvas.clientHeight || 200;
  canvas.width = Math.round(w * ratio);
  canvas.height = Math.round(hgt * ratio);
  const ctx = canvas.getContext("2d");
  if (!ctx) return;
  ctx.scale(ratio, ratio);
  ctx.clearRect(0, 0, w, hgt);
  const pad = { left: 36, right: 10, top: 10, bottom: 34 };
  const plotW = w - pad.left - pad.right;
  const plotH = hgt - pad.top - pad.bottom;
  const top = Math.max(1, ...counts);
  const barW = plotW / counts.length;
  ctx.font = "11px system-ui, sans-serif";
  ctx.fillStyle = "#8d96a7";
  ctx.strokeStyle = "#2b3240";
  for (let k = 0; k <= 4; k++) {
    const y = pad.top + plotH - (plotH * k) / 4;
    ctx.beginPath();
    ctx.moveTo(pad.left, y);
    ctx.lineTo(w - pad.right, y);
    ctx.stroke();
    ctx.fillText(String(Math.round((top * k) / 4)), 6, y + 4);
  }
  counts.forEach((n, i) => {
    const x = pad.left + i * barW;
    const barH = (plotH * n) / top;
    ctx.fillStyle = edges[i]! >= 10 ? "#e5484d" : "#4c8dff";
    ctx.fillRect(x + 2, pad.top + plotH - barH, barW - 4, barH);
    ctx.fillStyle = "#8d96a7";
    ctx.fillText(String(edges[i]), x, hgt - pad.bottom + 14);
  });
  ctx.fillText(`${edges[edges.length - 1]}+`, w - pad.right - 18, hgt - pad.bottom + 14);
  ctx.fillText(label, pad.left, hgt - 6);
  if (marker !== undefined) {
    const x = pad.left + (marker / (edges[edges.length - 1] ?? 1)) * plotW;
    ctx.strokeStyle = "#f0a020";
    ctx.setLineDash([4, 3]);
    ctx.beginPath();
    ctx.moveTo(x, pad.top);
    ctx.lineTo(x, pad.top + plotH);
    ctx.stroke();
    ctx.setLineDash([]);
  }
}

export function badge(text: string, kind: "ok" | "warn" | "bad" | "info" | "muted" = "info", testId?: string): HTMLElement {
  return h("span", { class: `status status-${kind}`, "data-testid": testId }, text);
}

export function field(label: string, control: HTMLElement, hint?: string): HTMLElement {
  return h("label", { class: "field" }, h("span", { class: "field-label" }, label), control, hint ? h("span", { class: "field-hint" }, hint) : null);
}

export function panel(title: string, ...children: (Node | string | null)[]): HTMLElement {
  return h("section", { class: "panel" }, h("h2", {}, title), ...children);
}

/** A button that asks once more before ``act`` (the second click within 4 s does it). */
export function confirmButton(label: string, confirm: string, act: () => void, attrs: Record<string, string> = {}): HTMLButtonElement {
  let armed = 0;
  const button = h("button", { type: "button", class: "secondary danger", ...attrs }, label);
  button.addEventListener("click", () => {
    if (Date.now() - armed < 4000) {
      armed = 0;
      button.textContent = label;
      act();
      return;
    }
    armed = Date.now();
    button.textContent = confirm;
    window.setTimeout(() => {
      if (armed && Date.now() - armed >= 4000) button.textContent = label;
    }, 4100);
  });
  return button;
}

/** A thin progress bar (0..1); width set through the CSSOM, never a style attribute. */
export class ProgressBar {
  readonly el: HTMLElement;
  private readonly fill: HTMLElement;

  constructor(testId: string) {
    this.fill = h("div", { class: "progress-fill" });
    this.el = h("div", { class: "progress-bar", role: "progressbar", "aria-valuemin": 0, "aria-valuemax": 100, "data-testid": testId }, this.fill);
  }

  set(fraction: number): void {
    const pct = Math.round(Math.min(1, Math.max(0, fraction)) * 100);
    this.fill.style.width = `${pct}%`;
    this.el.setAttribute("aria-valuenow", String(pct));
  }
}

export function bytes(n: number): string {
  if (n < 1024) return `${n} B`;
  if (n < 1024 * 1024) return `${(n / 1024).toFixed(1)} KB`;
  return `${(n / 1024 / 1024).toFixed(1)} MB`;
}

export function when(iso: string): string {
  const d = new Date(iso);
  return Number.isNaN(d.getTime()) ? iso : d.toLocaleString();
}

/** Save a blob as a download (the dashboard's exports need the auth header, so no plain link). */
export function download(blob: Blob, filename: string): void {
  const url = URL.createObjectURL(blob);
  const a = h("a", { href: url, download: filename, class: "hidden-link" });
  document.body.append(a);
  a.click();
  a.remove();
  window.setTimeout(() => URL.revokeObjectURL(url), 10_000);
}
