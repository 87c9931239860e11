// Display units. The model works in millimetres (body_mass in kilograms); the page stores those
// and converts only to show a value or to read what the user typed, so switching units back and
// forth never changes a stored value.

export const kUnitSystems = {
  metric: { length: "cm", mass: "kg" },
  imperial: { length: "in", mass: "lb" },
};

// Millimetres (or kg) per display unit.
const kScale = { mm: 1, cm: 10, in: 25.4, kg: 1, lb: 0.45359237 };
// Decimals shown (and the slider step, 10^-decimals).
const kDecimals = { mm: 0, cm: 1, in: 1, kg: 1, lb: 1 };

/** The display unit of a measurement ('mass' for body mass, 'length' for everything else). */
export function unitOf(measurement, system) {
  const units = kUnitSystems[system] ?? kUnitSystems.metric;
  return measurement.kind === "volume" ? units.mass : units.length;
}

export function toDisplay(value, unit) {
  return value / kScale[unit];
}

export function fromDisplay(value, unit) {
  return value * kScale[unit];
}

export function decimalsOf(unit) {
  return kDecimals[unit];
}

export function stepOf(unit) {
  return 10 ** -kDecimals[unit];
}

/** A model value (mm or kg) as display text without the unit, e.g. "82.4". */
export function formatNumber(value, unit) {
  return toDisplay(value, unit).toFixed(kDecimals[unit]);
}

/** A model value as display text with its unit, e.g. "82.4 cm". */
export function formatValue(value, unit) {
  return `${formatNumber(value, unit)} ${unit}`;
}

/** A difference with its sign, e.g. "+0.3 cm" or "−1.2 cm". */
export function formatDelta(delta, unit) {
  const text = Math.abs(toDisplay(delta, unit)).toFixed(kDecimals[unit]);
  if (Number(text) === 0) return `±${text} ${unit}`;
  return `${delta < 0 ? "−" : "+"}${text} ${unit}`;
}

/**
 * Parses what the user typed in display units ("82.4", "82,4", " 82 "). Returns the model value or
 * null when it is not a plain finite number (letters, empty, "1e999", two decimal marks).
 */
export function parseDisplay(text, unit) {
  const normalised = String(text)
    .trim()
    .replace(",", ".")
    .replace(/^\u2212/, "-");
  if (!/^[-+]?(\d+\.?\d*|\.\d+)$/.test(normalised)) return null;
  const value = Number(normalised);
  return Number.isFinite(value) ? fromDisplay(value, unit) : null;
}
