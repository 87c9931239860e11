// The shopper's units: height in cm or ft + in, weight in kg, lb or st + lb, tape girths in cm or
// in. The engine works in mm and kg; everything the shopper types is converted here, and every
// length shown to them is formatted here (numbers through Intl.NumberFormat in their locale).

export const kInchMm = 25.4;
export const kPoundKg = 0.45359237;
export const kStonePounds = 14;

/** The unit systems the `units` attribute accepts: height, weight and tape units. */
export const kUnitSystems = Object.freeze({
  metric: { height: "cm", weight: "kg", length: "cm" },
  us: { height: "ftin", weight: "lb", length: "in" },
  uk: { height: "ftin", weight: "stlb", length: "in" },
});

export const kHeightUnits = ["cm", "ftin"];
export const kWeightUnits = ["kg", "lb", "stlb"];
export const kLengthUnits = ["cm", "in"];

/** The unit system for a `units` attribute value; unknown values fall back to metric. */
export function unitSystem(name) {
  return kUnitSystems[name] ?? kUnitSystems.metric;
}

// Intl.NumberFormat objects are slow to make (measured in Chromium: the submit's largest cost
// besides the engine was making them afresh on every render), so each locale's are made once.
const decimalSeparators = new Map();
const formatters = new Map();

function decimalSeparator(locale) {
  if (!decimalSeparators.has(locale))
    decimalSeparators.set(
      locale,
      new Intl.NumberFormat(locale).formatToParts(1.5).find((p) => p.type === "decimal")?.value ??
        ".",
    );
  return decimalSeparators.get(locale);
}

/** The Formatter of a locale, made once per page. */
export function formatterFor(locale) {
  if (!formatters.has(locale)) formatters.set(locale, new Formatter(locale));
  return formatters.get(locale);
}

/** Parses a number typed in the shopper's locale ("1,5" in German, "1.5" in English); NaN if not. */
export function parseLocaleNumber(text, locale) {
  const s = String(text ?? "").trim();
  if (s === "") return NaN;
  const normalised = s.replace(/\s/g, "").replace(decimalSeparator(locale), ".").replace(",", ".");
  if (!/^[+-]?(\d+\.?\d*|\.\d+)$/.test(normalised)) return NaN;
  return Number(normalised);
}

/** A height (mm) from its fields: {cm} or {ft, in}. NaN when a field is not a number. */
export function heightToMm(unit, fields) {
  if (unit === "cm") return fields.cm * 10;
  const ft = fields.ft;
  const inch = Number.isNaN(fields.in) ? 0 : fields.in;
  return (ft * 12 + inch) * kInchMm;
}

/** The fields of a height (mm) in a unit: {cm} or {ft, in} (inches to 0.5). */
export function heightFromMm(unit, mm) {
  if (unit === "cm") return { cm: Math.round(mm / 10) };
  const totalIn = Math.round((mm / kInchMm) * 2) / 2;
  const ft = Math.floor(totalIn / 12);
  return { ft, in: totalIn - ft * 12 };
}

/** A weight (kg) from its fields: {kg}, {lb} or {st, lb}. */
export function weightToKg(unit, fields) {
  if (unit === "kg") return fields.kg;
  if (unit === "lb") return fields.lb * kPoundKg;
  const lb = Number.isNaN(fields.lb) ? 0 : fields.lb;
  return (fields.st * kStonePounds + lb) * kPoundKg;
}

/** The fields of a weight (kg) in a unit (kg to 0.5, pounds whole). */
export function weightFromKg(unit, kg) {
  if (unit === "kg") return { kg: Math.round(kg * 2) / 2 };
  const lb = Math.round(kg / kPoundKg);
  if (unit === "lb") return { lb };
  return { st: Math.floor(lb / kStonePounds), lb: lb % kStonePounds };
}

/** A tape length (mm) from a number in cm or in. */
export function lengthToMm(unit, value) {
  return unit === "in" ? value * kInchMm : value * 10;
}

/** A tape length (mm) as a number in cm (0.5) or in (0.25). */
export function lengthFromMm(unit, mm) {
  return unit === "in" ? Math.round((mm / kInchMm) * 4) / 4 : Math.round(mm / 5) / 2;
}

export class Formatter {
  constructor(locale) {
    this.locale = locale;
    this.one = new Intl.NumberFormat(locale, { maximumFractionDigits: 1 });
    this.two = new Intl.NumberFormat(locale, { maximumFractionDigits: 2 });
    this.percent = new Intl.NumberFormat(locale, { style: "percent", maximumFractionDigits: 0 });
  }

  /** "89 cm" / "35 in" for a length in mm. */
  length(unit, mm) {
    const v = lengthFromMm(unit, mm);
    return `${(unit === "in" ? this.two : this.one).format(v)} ${unit}`;
  }

  /** "86–90 cm", "up to 80 cm", "from 114 cm" for an interval {lo, hi} in mm. */
  interval(unit, { lo, hi }, words) {
    if (lo != null && hi != null) return `${this.number(unit, lo)}–${this.length(unit, hi)}`;
    if (hi != null) return words.upTo(this.length(unit, hi));
    if (lo != null) return words.from(this.length(unit, lo));
    return words.any;
  }

  number(unit, mm) {
    return (unit === "in" ? this.two : this.one).format(lengthFromMm(unit, mm));
  }

  /** "172 cm" / "5 ft 8 in" for a height in mm. */
  height(unit, mm) {
    if (unit === "cm") return `${this.one.format(Math.round(mm / 10))} cm`;
    const f = heightFromMm("ftin", mm);
    return `${f.ft} ft ${this.one.format(f.in)} in`;
  }

  /** "68 kg" / "150 lb" / "10 st 10 lb" for a weight in kg. */
  weight(unit, kg) {
    const f = weightFromKg(unit, kg);
    if (unit === "kg") return `${this.one.format(f.kg)} kg`;
    if (unit === "lb") return `${this.one.format(f.lb)} lb`;
    return `${f.st} st ${f.lb} lb`;
  }
}
