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

interface PlotArea {
  ctx: CanvasRenderingContext2D;
  w: number;
  hgt: number;
  pad: { left: number; right: number; top: number; bottom: number };
  plotW: number;
  plotH: number;
  top: number;
}

/** The canvas sized to its box (device pixels), cleared or filled with ``background``,
 * with four grid lines labelled 0..``top`` (``highest`` rounded up to a multiple of 4):
 * where a plot draws. */
function plotArea(canvas: HTMLCanvasElement, bottom: number, highest: number, background: string | null): PlotArea | null {
  const top = Math.max(4, Math.ceil(highest / 4) * 4); // whole numbers on the four grid lines
  const ratio = Math.min(2, window.devicePixelRatio || 1);
  const w = canvas.clientWidth || 520;
  const hgt = canvas.clientHeight || 200;
  canvas.width = Math.round(w * ratio);
  canvas.height = Math.round(hgt * ratio);
  const ctx = canvas.getContext("2d");
  if (!ctx) return null;
  ctx.scale(ratio, ratio);
  if (background === null) ctx.clearRect(0, 0, w, hgt);
  else {
    ctx.fillStyle = background;
    ctx.fillRect(0, 0, w, hgt);
  }
  const pad = { left: 36, right: 10, top: 10, bottom };
  const plotW = w - pad.left - pad.right;
  const plotH = hgt - pad.top - pad.bottom;
  ctx.font = "11px system-ui, sans-serif";
  ctx.fillStyle = "#8d96a7";
  ctx.strokeStyle = "#2b3240";
  for (let k = 0; k <= 4; k++) {
    const y = pad.top + plotH - (plotH * k) / 4;
    ctx.beginPath();
    ctx.moveTo(pad.left, y);
    ctx.lineTo(w - pad.right, y);
    ctx.stroke();
    ctx.fillText(String((top * k) / 4), 6, y + 4);
  }
  return { ctx, w, hgt, pad, plotW, plotH, top };
}

/** A histogram of ``values`` on a canvas: bars of ``width``, axis labels, a marker line. */
export function drawHistogram(canvas: HTMLCanvasElement, values: readonly number[], width: number, label: string, marker?: number): void {
  const { edges, counts } = bins(values, width);
  const area = plotArea(canvas, 34, Math.max(1, ...counts), null);
  if (!area) return;
  const { ctx, w, hgt, pad, plotW, plotH, top } = area;
  const barW = plotW / counts.length;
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

export interface Bar {
  label: string;
  value: number;
  /** drawn as a tick across the bar: the value wanted */
  target?: number;
}

/** Bars of ``values`` on a canvas (one per label, a target tick on each), axis and caption. */
export function drawBars(canvas: HTMLCanvasElement, bars: readonly Bar[], caption: string): void {
  // the panel's colour behind: the PNG download is not transparent
  const area = plotArea(canvas, 40, Math.max(1, ...bars.map((b) => Math.max(b.value, b.target ?? 0))), "#151922");
  if (!area) return;
  const { ctx, hgt, pad, plotW, plotH, top } = area;
  const barW = plotW / Math.max(1, bars.length);
  bars.forEach((b, i) => {
    const x = pad.left + i * barW;
    const barH = (plotH * b.value) / top;
    const done = b.target !== undefined && b.value >= b.target;
    ctx.fillStyle = done ? "#3fb950" : "#4c8dff";
    ctx.fillRect(x + Math.min(4, barW * 0.15), pad.top + plotH - barH, Math.max(1, barW - 2 * Math.min(4, barW * 0.15)), barH);
    if (b.target !== undefined) {
      const y = pad.top + plotH - (plotH * b.target) / top;
      ctx.strokeStyle = "#f0a020";
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.moveTo(x + 1, y);
      ctx.lineTo(x + barW - 1, y);
      ctx.stroke();
      ctx.lineWidth = 1;
    }
    if (bars.length <= 24 || i % Math.ceil(bars.length / 24) === 0) {
      ctx.fillStyle = "#8d96a7";
      ctx.fillText(b.label.slice(0, Math.max(3, Math.floor(barW / 6))), x + 2, hgt - pad.bottom + 14);
    }
  });
  ctx.fillStyle = "#8d96a7";
  ctx.fillText(caption, pad.left, hgt - 8);
}

/** A plot panel: a canvas, its caption, and a button that saves it as a PNG. */
export function plotPanel(title: string, testId: string, draw: (canvas: HTMLCanvasElement) => void): HTMLElement {
  const canvas = h("canvas", { class: "histogram", "data-testid": testId, "aria-label": title });
  const save = h("button", { type: "button", class: "secondary small-button", "data-testid": `${testId}-png` }, "PNG");
  save.addEventListener("click", () => canvas.toBlob((blob) => blob && download(blob, `${testId}.png`), "image/png"));
  const el = h("section", { class: "panel plot" }, h("div", { class: "plot-head" }, h("h2", {}, title), save), canvas);
  requestAnimationFrame(() => draw(canvas));
  return el;
}

/** Calls ``tick`` every ``ms`` while ``wanted()`` says so (checked after each tick), until
 * ``stop``: a page polls while a job runs and stops when it is left. Ticks never overlap. */
export class Poller {
  private timer: ReturnType<typeof setTimeout> | null = null;
  private stopped = false;

  constructor(
    private readonly tick: () => Promise<void>,
    private readonly wanted: () => boolean,
    private readonly ms: number,
  ) {}

  /** Schedule the next tick if one is wanted and none is scheduled. */
  poke(): void {
    if (this.stopped || this.timer !== null || !this.wanted()) return;
    this.timer = setTimeout(() => {
      this.timer = null;
      if (this.stopped) return;
      this.tick().then(
        () => this.poke(),
        () => this.poke(),
      );
    }, this.ms);
  }

  get scheduled(): boolean {
    return this.timer !== null;
  }

  stop(): void {
    this.stopped = true;
    if (this.timer !== null) clearTimeout(this.timer);
    this.timer = null;
  }
}

/** A button that copies ``text()`` to the clipboard and says so. */
export function copyButton(text: () => string, attrs: Record<string, string> = {}): HTMLButtonElement {
  const button = h("button", { type: "button", class: "secondary small-button", ...attrs }, "Copy");
  button.addEventListener("click", () => {
    const done = (label: string): void => {
      button.textContent = label;
      window.setTimeout(() => (button.textContent = "Copy"), 2000);
    };
    if (!navigator.clipboard) {
      done("Select and copy");
      return;
    }
    navigator.clipboard.writeText(text()).then(
      () => done("Copied"),
      () => done("Select and copy"),
    );
  });
  return button;
}
