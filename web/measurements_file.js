// The measurements file (export and import) and downloads. No three.js here: this is part of the
// first load, the mesh exporters (exports.js) are not.

export const kMeasurementsFormat = "bodyfit measurements";

/** The measurements file: what was asked (model units), what the body has, what was predicted. */
export function measurementsJson({ sex, requested, achieved, predicted }) {
  const doc = {
    format: kMeasurementsFormat,
    version: 1,
    units: { length: "mm", body_mass: "kg" },
    sex,
    measurements: requested,
    achieved,
    predicted,
  };
  return new Blob([`${JSON.stringify(doc, null, 2)}\n`], { type: "application/json" });
}

/**
 * Reads a measurements JSON: the file above, or a plain {name: value} object (mm, kg). Returns
 * {sex?, measurements}; throws an Error with a message for people when it is not one.
 */
export function parseMeasurementsJson(text) {
  let doc;
  try {
    doc = JSON.parse(text);
  } catch {
    throw new Error("the file is not JSON");
  }
  if (doc === null || typeof doc !== "object" || Array.isArray(doc)) {
    throw new Error("the file does not hold an object of measurements");
  }
  const isOurs = doc.format === kMeasurementsFormat;
  const measurements = isOurs ? doc.measurements : doc;
  if (measurements === null || typeof measurements !== "object" || Array.isArray(measurements)) {
    throw new Error('"measurements" is not an object');
  }
  const values = {};
  for (const [name, value] of Object.entries(measurements)) {
    if (typeof value !== "number" || !Number.isFinite(value)) {
      throw new Error(`${name} is not a number`);
    }
    values[name] = value;
  }
  const sex = isOurs && (doc.sex === "female" || doc.sex === "male") ? doc.sex : undefined;
  return { sex, measurements: values };
}

/** Saves a Blob as a file through a temporary link (no server round trip). */
export function download(blob, fileName) {
  const url = URL.createObjectURL(blob);
  const link = document.createElement("a");
  link.href = url;
  link.download = fileName;
  document.body.append(link);
  link.click();
  link.remove();
  // The download has started by the next task; revoking later would only keep memory alive.
  setTimeout(() => URL.revokeObjectURL(url), 0);
}
