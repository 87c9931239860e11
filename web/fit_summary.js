// The summary above the editor: how many used measurements the body meets within their ISO
// 20685-1 allowance, and the estimator's warnings in its own plain words.
import { fitClass } from "./measurements.js";

/** Fills `summary` (a <p>) and `warnings` (a <ul>) from an estimate; `info(name)` → MeasurementInfo. */
export function renderFitSummary(summary, warnings, result, info) {
  const counts = { within: 0, near: 0, outside: 0 };
  for (const [name, requested] of Object.entries(result.requested)) {
    const achieved = result.achieved[name];
    const m = info(name);
    if (m && Number.isFinite(achieved)) counts[fitClass(requested, achieved, m.allowance)]++;
  }
  const used = Object.keys(result.requested).length;
  const predicted = Object.keys(result.predicted).length;
  summary.textContent =
    used === 0
      ? "No measurement is used: this is the population's mean body."
      : `${used} used: ${counts.within} within, ${counts.near} near, ${counts.outside} outside ` +
        `the allowance. ${predicted} predicted from them.`;
  summary.dataset.fit = counts.outside ? "outside" : counts.near ? "near" : "within";
  warnings.replaceChildren(
    ...result.warnings.map((w) => Object.assign(document.createElement("li"), { textContent: w })),
  );
}
