/** A short intro: four animated cards, Next / Start. */
import { h } from "./dom";

interface Card {
  title: string;
  text: string;
  art: string; // inline SVG, animated by styles.css
}

const SVG = (body: string): string =>
  `<svg viewBox="0 0 240 140" role="img" aria-hidden="true" class="intro-art">${body}</svg>`;

const GRIPPER = `<g class="g-body"><rect x="-22" y="-38" width="44" height="14" rx="3"/><rect x="-5" y="-52" width="10" height="14" rx="2"/></g>
  <rect class="g-finger g-left" x="-22" y="-24" width="7" height="26" rx="2"/>
  <rect class="g-finger g-right" x="15" y="-24" width="7" height="26" rx="2"/>`;

const CARDS: Card[] = [
  {
    title: "Read the instruction",
    text: "Each task is one step of an appliance's manual — like “Pull the lever down”.",
    art: SVG(`<rect x="60" y="20" width="120" height="100" rx="8" class="a-paper"/>
      <rect x="76" y="40" width="88" height="8" rx="4" class="a-line a-l1"/>
      <rect x="76" y="58" width="70" height="8" rx="4" class="a-line a-l2"/>
      <rect x="76" y="76" width="80" height="8" rx="4" class="a-line a-l3 a-hl"/>
      <rect x="76" y="94" width="56" height="8" rx="4" class="a-line a-l4"/>`),
  },
  {
    title: "Guide the gripper",
    text: "The robot's hand follows a path of waypoints. Select one and drag its arrows to move it.",
    art: SVG(`<path d="M30 110 C 80 20, 160 20, 210 100" class="a-path"/>
      <circle cx="30" cy="110" r="6" class="a-wp open"/><circle cx="120" cy="42" r="6" class="a-wp open"/>
      <circle cx="210" cy="100" r="6" class="a-wp closed"/>
      <g class="a-travel">${GRIPPER}</g>`),
  },
  {
    title: "Grab and operate the part",
    text: "Hold the highlighted part with the gripper (or push it with closed fingers), then move it the way the instruction says.",
    art: SVG(`<rect x="40" y="96" width="160" height="30" rx="4" class="a-machine"/>
      <g class="a-lever"><rect x="112" y="40" width="16" height="60" rx="4" class="a-part"/></g>
      <g transform="translate(120 46)" class="a-grab">${GRIPPER}</g>`),
  },
  {
    title: "Play it back, then submit",
    text: "Press play to check the motion. Undo anything with Ctrl+Z. About ten short tasks.",
    art: SVG(`<rect x="20" y="92" width="200" height="8" rx="4" class="a-rail"/>
      <circle cx="30" cy="96" r="7" class="a-wp open"/><circle cx="100" cy="96" r="7" class="a-wp closed"/>
      <circle cx="150" cy="96" r="7" class="a-wp holding"/><circle cx="210" cy="96" r="7" class="a-wp open"/>
      <rect x="28" y="78" width="3" height="36" class="a-playhead"/>
      <path d="M104 30 L104 62 L132 46 Z" class="a-play"/>`),
  },
];

/** Resolves when the worker presses Start (or skips). */
export function showIntro(root: HTMLElement): Promise<void> {
  return new Promise((resolve) => {
    let index = 0;
    const art = h("div", { class: "intro-art-box" });
    const title = h("h2", { id: "intro-title" });
    const text = h("p", { class: "intro-text" });
    const dots = h("div", { class: "intro-dots", "aria-hidden": "true" }, ...CARDS.map(() => h("i", {})));
    const next = h("button", { type: "button", class: "primary", "data-testid": "intro-next" }, "Next");
    const start = h("button", { type: "button", class: "primary", "data-testid": "intro-start" }, "Start the tutorial");
    const skip = h("button", { type: "button", class: "link" }, "Skip intro");
    const counter = h("span", { class: "muted small" });
    const el = h(
      "div",
      { class: "overlay intro-overlay", "data-testid": "intro", role: "dialog", "aria-modal": "true", "aria-labelledby": "intro-title" },
      h(
        "div",
        { class: "dialog intro" },
        h("div", { class: "intro-brand" }, "Robobarista"),
        art,
        title,
        text,
        dots,
        h("div", { class: "intro-actions" }, skip, counter, h("span", { class: "spacer" }), next, start),
      ),
    );
    const show = (): void => {
      const card = CARDS[index]!;
      art.innerHTML = card.art;
      title.textContent = card.title;
      text.textContent = card.text;
      counter.textContent = `${index + 1} / ${CARDS.length}`;
      dots.querySelectorAll("i").forEach((d, i) => d.classList.toggle("on", i === index));
      const last = index === CARDS.length - 1;
      next.hidden = last;
      start.hidden = !last;
      (last ? start : next).focus();
    };
    const finish = (): void => {
      el.remove();
      document.removeEventListener("keydown", onKey);
      resolve();
    };
    const onKey = (e: KeyboardEvent): void => {
      if (e.key === "ArrowRight" && index < CARDS.length - 1) {
        index += 1;
        show();
      } else if (e.key === "ArrowLeft" && index > 0) {
        index -= 1;
        show();
      }
    };
    next.addEventListener("click", () => {
      index = Math.min(CARDS.length - 1, index + 1);
      show();
    });
    start.addEventListener("click", finish);
    skip.addEventListener("click", finish);
    document.addEventListener("keydown", onKey);
    root.append(el);
    show();
  });
}
