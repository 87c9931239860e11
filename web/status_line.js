// The status line under the body: what the estimator is doing, the median round trip of each kind
// of update as the page sees it, and how long the first body took.

function median(values) {
  if (values.length === 0) return null;
  const sorted = [...values].sort((a, b) => a - b);
  return sorted[Math.floor(sorted.length / 2)];
}

function formatMs(ms) {
  return ms < 10 ? `${ms.toFixed(1)} ms` : `${Math.round(ms)} ms`;
}

/**
 * running: the stage being requested now ('linear', 'full') or undefined; pending: estimates in
 * flight; sex: the loaded model's, or null while loading; timings: {stage: [ms]}.
 */
export function statusText({ running, pending, sex, timings, firstBodyMs, vertices }) {
  const parts = [];
  if (running === "linear") parts.push("Live");
  else if (running) parts.push("Refining…");
  else if (pending > 0) parts.push("Working…");
  else parts.push(sex ? `Ready · ${sex} model` : "Loading…");
  for (const stage of ["linear", "full"]) {
    const ms = median(timings[stage]);
    if (ms !== null) parts.push(`${stage} ${formatMs(ms)}`);
  }
  if (firstBodyMs !== null) parts.push(`first body ${formatMs(firstBodyMs)}`);
  if (vertices !== null) parts.push(`${vertices.toLocaleString("en-US")} vertices`);
  return parts.join(" · ");
}
