// Layout and accessibility probes for the browser tests: measured in the page, on the real layout
// (element boxes, line boxes, scroll containers, tab stops, focus styles), plus axe-core.
// `installProbe(page)` defines window.__probe; the functions below call it.
import assert from "node:assert/strict";
import fs from "node:fs";
import path from "node:path";
import { kRepoRoot, kResultsDir } from "./helpers.mjs";

export const kPhones = [
  { width: 390, height: 844 },
  { width: 360, height: 740 },
];
export const kDesktop = { width: 1280, height: 800 };
// The width WCAG 1.4.10 (reflow) asks content to fit without sideways scrolling.
export const kReflow = { width: 320, height: 640 };
export const kMinTarget = 24; // CSS px, WCAG 2.2 2.5.8

const kAxeScript = path.join(kRepoRoot, "node_modules/axe-core/axe.min.js");

/** Defines window.__probe in the page (idempotent). */
export function installProbe(page) {
  return page.evaluate(probeSource);
}

// Runs in the page.
function probeSource() {
  if (window.__probe) return;
  const kInteractive =
    'button, input, select, textarea, a[href], [tabindex]:not([tabindex="-1"]), [contenteditable]';

  const shown = (el) =>
    !el.disabled &&
    !el.closest("[hidden], [inert]") &&
    el.checkVisibility({ checkVisibilityCSS: true }) &&
    el.getClientRects().length > 0;

  // What the pointer hits and what shows focus: a check box or radio inside a label is operated
  // (and, here, outlined) through its label.
  const targetOf = (el) =>
    (el.type === "checkbox" || el.type === "radio") && el.closest("label")
      ? el.closest("label")
      : el;

  const describe = (el) => {
    const name =
      el.getAttribute("aria-label") ||
      (el.labels?.[0]?.textContent ?? "").trim() ||
      el.textContent.trim() ||
      el.getAttribute("title") ||
      "";
    const id = el.id ? `#${el.id}` : "";
    const value = el.type === "radio" ? `[value=${el.value}]` : "";
    return `${el.tagName.toLowerCase()}${id}${value} "${name.slice(0, 40)}"`;
  };

  const box = (el) => {
    const r = el.getBoundingClientRect();
    return {
      left: r.left,
      top: r.top,
      right: r.right,
      bottom: r.bottom,
      width: r.width,
      height: r.height,
    };
  };

  const controls = () => [...document.querySelectorAll(kInteractive)].filter(shown);

  // Keyboard tab stops in document order; radios of a group are one stop (arrows move inside).
  const tabStops = () => {
    const groups = new Set();
    const stops = [];
    for (const el of controls()) {
      if (el.tabIndex < 0) continue;
      if (el.type === "radio") {
        if (groups.has(el.name)) continue;
        groups.add(el.name);
      }
      stops.push(el);
    }
    return stops;
  };

  // Lines a label's text and inline controls take: boxes that share a line overlap vertically.
  const lineCount = (el) => {
    const rects = [];
    const walker = document.createTreeWalker(el, NodeFilter.SHOW_TEXT | NodeFilter.SHOW_ELEMENT);
    for (let node = walker.nextNode(); node; node = walker.nextNode()) {
      if (node.nodeType === Node.TEXT_NODE) {
        if (!node.textContent.trim()) continue;
        const range = document.createRange();
        range.selectNodeContents(node);
        rects.push(...[...range.getClientRects()].filter((r) => r.width > 0));
      } else if (node.matches("input, img, svg") && shown(node) && node.offsetWidth > 1) {
        rects.push(node.getBoundingClientRect());
      }
    }
    const lines = [];
    for (const r of rects.sort((a, b) => a.top - b.top)) {
      const line = lines.find((l) => r.top < l.bottom - 1 && r.bottom > l.top + 1);
      if (line) {
        line.top = Math.min(line.top, r.top);
        line.bottom = Math.max(line.bottom, r.bottom);
      } else lines.push({ top: r.top, bottom: r.bottom });
    }
    return lines.length;
  };

  const focusStyle = (el) => {
    const s = getComputedStyle(targetOf(el));
    return {
      outline:
        s.outlineStyle === "none"
          ? "none"
          : `${s.outlineStyle} ${s.outlineWidth} ${s.outlineColor}`,
      boxShadow: s.boxShadow,
    };
  };

  window.__probe = {
    /** Every visible control's pointer target box. */
    targets: () => controls().map((el) => ({ what: describe(el), ...box(targetOf(el)) })),

    /** Labels, buttons and other one-line texts that take more than one line. */
    wrapped: () =>
      [
        ...document.querySelectorAll(
          "button, label, legend, h1, h2, .unit, .verdict, .view-controls .check, #copy-feedback",
        ),
      ]
        .filter(shown)
        .map((el) => ({ what: describe(el), lines: lineCount(el) }))
        .filter((x) => x.lines > 1),

    /** Elements other than the document that scroll (their content overflows a scrolling box). */
    scrollers: () => {
      const out = [];
      for (const el of document.querySelectorAll("body *")) {
        const s = getComputedStyle(el);
        const scrollsY = /auto|scroll/.test(s.overflowY) && el.scrollHeight > el.clientHeight + 1;
        const scrollsX = /auto|scroll/.test(s.overflowX) && el.scrollWidth > el.clientWidth + 1;
        if (scrollsY || scrollsX) out.push({ what: describe(el), x: scrollsX, y: scrollsY });
      }
      const doc = document.scrollingElement;
      return {
        elements: out,
        documentY: doc.scrollHeight > doc.clientHeight + 1,
        documentX: doc.scrollWidth > doc.clientWidth + 1,
      };
    },

    tabStops: () =>
      tabStops().map((el, i) => {
        el.dataset.probe = String(i);
        return { index: i, what: describe(el), blurred: focusStyle(el) };
      }),

    /** The focused control: its probe index, focus style and whether something covers it. */
    focused: () => {
      const el = document.activeElement;
      if (!el || el === document.body) return null;
      const target = targetOf(el);
      const r = target.getBoundingClientRect();
      const [x, y] = [(r.left + r.right) / 2, (r.top + r.bottom) / 2];
      const onTop = document.elementFromPoint(x, y);
      const inView = x >= 0 && y >= 0 && x < innerWidth && y < innerHeight;
      return {
        index: el.dataset.probe === undefined ? null : Number(el.dataset.probe),
        what: describe(el),
        style: focusStyle(el),
        box: box(target),
        visible: inView && !!onTop && (target.contains(onTop) || onTop.contains(target)),
      };
    },

    box: (selector) => {
      const el = document.querySelector(selector);
      return el && shown(el) ? box(el) : null;
    },
  };
}

export async function probe(page, name, ...args) {
  await installProbe(page);
  return page.evaluate(([n, a]) => window.__probe[n](...a), [name, args]);
}

export function intersects(a, b) {
  return a.left < b.right && b.left < a.right && a.top < b.bottom && b.top < a.bottom;
}

/** Asserts that every target is at least 24 × 24 CSS px and inside the viewport horizontally. */
export function assertTargets(targets, viewportWidth) {
  const small = targets.filter((t) => t.width < kMinTarget - 0.01 || t.height < kMinTarget - 0.01);
  assert.deepEqual(
    small.map((t) => `${t.what} ${t.width.toFixed(1)}×${t.height.toFixed(1)}`),
    [],
    "targets under 24 × 24 px",
  );
  const outside = targets.filter((t) => t.left < -0.5 || t.right > viewportWidth + 0.5);
  assert.deepEqual(
    outside.map((t) => `${t.what} ${t.left.toFixed(0)}–${t.right.toFixed(0)}`),
    [],
    "targets reaching out of the viewport",
  );
}

/**
 * Walks the page with Tab from the top: every tab stop once, in document order, then past the
 * last one (no trap). Returns the stops with their focused style and whether they were covered.
 */
export async function tabWalk(page) {
  const stops = await probe(page, "tabStops");
  await page.evaluate(() => {
    document.activeElement?.blur();
    window.scrollTo(0, 0);
  });
  const visited = [];
  for (let i = 0; i < stops.length + 2; i++) {
    await page.keyboard.press("Tab");
    const focused = await probe(page, "focused");
    if (!focused) break; // past the last stop: focus left the document
    if (focused.index === null) {
      visited.push(focused);
      continue;
    }
    if (visited.length && focused.index <= visited.at(-1).index) break; // wrapped round
    visited.push(focused);
  }
  return { stops, visited };
}

/** axe-core on the page; returns its violations and writes them to test-results/axe-<name>.json. */
export async function runAxe(page, name) {
  await page.addScriptTag({ path: kAxeScript });
  const results = await page.evaluate(async () => {
    const r = await window.axe.run(document, { resultTypes: ["violations"] });
    return { version: window.axe.version, violations: r.violations };
  });
  fs.mkdirSync(kResultsDir, { recursive: true });
  fs.writeFileSync(path.join(kResultsDir, `axe-${name}.json`), JSON.stringify(results, null, 2));
  return results;
}

/** One line per violation: impact, rule, how many nodes, the first targets. */
export function summariseAxe(violations) {
  return violations.map(
    (v) =>
      `${v.impact} ${v.id} (${v.nodes.length}): ${v.nodes
        .slice(0, 3)
        .map((n) => n.target.join(" "))
        .join(", ")}`,
  );
}

export function seriousViolations(violations) {
  return violations.filter((v) => v.impact === "serious" || v.impact === "critical");
}
