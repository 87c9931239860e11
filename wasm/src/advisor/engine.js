// The advisor's sizing engine: the sizing-only wasm module (dist/bodyfit_sizing.mjs, built from the
// sizing code alone), the sizing file of each sex (dist/sizing/), and size charts fetched from the
// shop's URL. Nothing here sends anything: the chart and the files are plain GET requests without
// a query, and every measurement stays in this page's memory.
import createBodyfitSizingModule from "../../dist/bodyfit_sizing.mjs";
import { loadSizingJson } from "../sizing.js";

const kSizingUrls = {
  female: new URL("../../dist/sizing/female.json", import.meta.url),
  male: new URL("../../dist/sizing/male.json", import.meta.url),
};

/** A failure the advisor shows and reports in its `error` event. */
export class AdvisorError extends Error {
  constructor(code, message, field = null) {
    super(message);
    this.name = "AdvisorError";
    this.code = code;
    this.field = field;
  }
}

let rawModule = null;
const sizings = new Map(); // sex → Promise<Sizing>

function engine() {
  rawModule ??= createBodyfitSizingModule().catch((e) => {
    rawModule = null;
    throw new AdvisorError("Engine", String(e?.message ?? e));
  });
  return rawModule;
}

/** The sizing model of a sex ("female" / "male"), loaded once per page. */
export function sizingFor(sex) {
  if (!sizings.has(sex)) {
    const loading = Promise.all([engine(), fetchText(kSizingUrls[sex], "Engine")]).then(
      ([raw, text]) => loadSizingJson(raw, text),
    );
    loading.catch(() => sizings.delete(sex));
    sizings.set(sex, loading);
  }
  return sizings.get(sex);
}

/**
 * One throwaway recommendation (with ask-next) for a mid-range body. The first recommendation in
 * a page pays for compiling the engine's wasm functions (the browser compiles them lazily, on
 * first call, and optimises them later), and the fixed draws are made then; run while the shopper
 * types, this takes that out of the submit.
 */
export function warmUp(sizing, chart) {
  const mid = (name) => {
    const m = sizing.measurements.find((x) => x.name === name);
    return (m.min + m.max) / 2;
  };
  sizing.recommend(chart, { stature: mid("stature"), body_mass: mid("body_mass") });
}

/** The chart's text from its URL; AdvisorError 'ChartLoad' when it cannot be fetched. */
export function fetchChart(url) {
  if (!url) return Promise.reject(new AdvisorError("ChartLoad", "no chart attribute", "chart"));
  return fetchText(new URL(url, document.baseURI), "ChartLoad");
}

async function fetchText(url, code) {
  let response;
  try {
    response = await fetch(url, { credentials: "same-origin" });
  } catch (e) {
    throw new AdvisorError(
      code,
      `${url}: ${e?.message ?? e}`,
      code === "ChartLoad" ? "chart" : null,
    );
  }
  if (!response.ok)
    throw new AdvisorError(
      code,
      `${url}: HTTP ${response.status}`,
      code === "ChartLoad" ? "chart" : null,
    );
  return response.text();
}

/** The sex a chart is for, read from its text without the engine ("unisex" when unsure). */
export function chartSex(text) {
  try {
    const sex = JSON.parse(text)?.sex;
    return sex === "female" || sex === "male" ? sex : "unisex";
  } catch {
    return "unisex";
  }
}
