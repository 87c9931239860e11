// What the page knows about a measurement beyond the model's own description: its label, its
// group in the editor, its allowed range, and how close an achieved value is to the requested one.
import { unitOf, formatNumber, formatValue } from "./units.js";

export const kGroups = [
  { id: "lengths", title: "Lengths and heights", kinds: ["height", "euclidean", "geodesic"] },
  { id: "girths", title: "Girths", kinds: ["girth"] },
  { id: "mass", title: "Body mass", kinds: ["volume"] },
];

// The slider (and the accepted range of the numeric field) spans the model's population mean
// ± kRangeSd standard deviations: wide enough for nearly every adult of the survey, narrow enough
// that the model is not asked for bodies it has never seen.
export const kRangeSd = 4;

// ISO 20685-1 allowance bands: within the allowance, near (up to kNearFactor × allowance), outside.
export const kNearFactor = 2;

export function groupOf(measurement) {
  return kGroups.find((g) => g.kinds.includes(measurement.kind))?.id ?? "lengths";
}

/** "waist_circumference" → "Waist circumference". */
export function labelOf(name) {
  const words = name.replaceAll("_", " ");
  return words.charAt(0).toUpperCase() + words.slice(1);
}

/** The allowed range {min, max} in model units (mm, kg). */
export function rangeOf(measurement) {
  const { populationMean: mean, populationSd: sd } = measurement;
  let min = mean - kRangeSd * sd;
  let max = mean + kRangeSd * sd;
  // A model that states its own plausible range narrows ours, never widens it.
  if (Number.isFinite(measurement.min)) min = Math.max(min, measurement.min);
  if (Number.isFinite(measurement.max)) max = Math.min(max, measurement.max);
  return { min: Math.max(min, 0.1 * mean), max };
}

/**
 * Measurements from a link or a file (name → value, model units), checked against a model's
 * `measurements`: {accepted: name → quantised value, problems: [sentence]} for unknown names and
 * values outside rangeOf, worded in `units` ('metric' | 'imperial').
 */
export function acceptMeasurements(values, measurements, units) {
  const accepted = {};
  const problems = [];
  for (const [name, value] of Object.entries(values)) {
    const m = measurements.find((x) => x.name === name);
    if (!m) {
      problems.push(`unknown measurement "${name}"`);
      continue;
    }
    const { min, max } = rangeOf(m);
    const unit = unitOf(m, units);
    if (!(value >= min && value <= max)) {
      problems.push(
        `${labelOf(name)} ${formatValue(value, unit)} is outside ` +
          `${formatNumber(min, unit)}–${formatValue(max, unit)}`,
      );
      continue;
    }
    accepted[name] = quantiseWithin(value, name, { min, max });
  }
  return { accepted, problems };
}

/** 'within' | 'near' | 'outside' for an achieved value against the requested one. */
export function fitClass(requested, achieved, allowance) {
  const error = Math.abs(achieved - requested);
  if (error <= allowance) return "within";
  if (error <= kNearFactor * allowance) return "near";
  return "outside";
}

/**
 * A value as the page stores it: 0.01 mm, or 1 g for body mass. Every value entering the state
 * goes through this, and the URL writes exactly these digits, so a link reopens the same numbers.
 */
export function quantise(value, name) {
  const decimals = name === "body_mass" ? 3 : 2;
  return Number(value.toFixed(decimals));
}

/**
 * A value clamped into `range` and quantised, still inside it: rounding the range's own end
 * (mean + 4 SD, any number of decimals) to 0.01 mm could step past it, and the estimator
 * refuses a value outside its plausible range.
 */
export function quantiseWithin(value, name, { min, max }) {
  const decimals = name === "body_mass" ? 3 : 2;
  const scale = 10 ** decimals;
  const q = quantise(Math.min(max, Math.max(min, value)), name);
  if (q > max) return Math.floor(max * scale) / scale;
  if (q < min) return Math.ceil(min * scale) / scale;
  return q;
}
