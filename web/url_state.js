// The page state in the URL fragment, so that a link reopens the same body:
//   #sex=female&units=metric&tapes=1&m=stature:1650,waist_circumference:820
// Values are in model units (mm, kg for body_mass), whatever the display units, so a link means
// the same body everywhere. The fragment never reaches a server, and changing it does not reload.

import { quantise } from "./measurements.js";

const kSexes = ["female", "male"];
const kUnits = ["metric", "imperial"];
const kPoseIds = ["rest", "tpose", "relaxed", "walk"]; // rig.js kPoses

/** State → fragment text (with its leading '#'). Included measurements only, in model order. */
export function encodeState({ sex, units, tapes, values, included, pose }, order) {
  const pairs = order
    .filter((name) => included.has(name) && Number.isFinite(values[name]))
    .map((name) => `${name}:${quantise(values[name], name)}`);
  const params = new URLSearchParams({ sex, units, tapes: tapes ? "1" : "0" });
  if (pose && pose !== "rest") params.set("pose", pose);
  // Commas and colons stay readable: URLSearchParams would percent-encode them.
  return `#${params.toString()}&m=${pairs.join(",")}`;
}

/**
 * Fragment text → the parts of the state it sets, or null when it holds no state. Unknown keys
 * and malformed pairs are reported in `problems` and otherwise ignored; the app checks names and
 * ranges against the model.
 */
export function decodeState(hash) {
  const text = hash.replace(/^#/, "");
  if (text === "") return null;
  const params = new URLSearchParams(text);
  const state = { problems: [] };
  const sex = params.get("sex");
  if (sex !== null) {
    if (kSexes.includes(sex)) state.sex = sex;
    else state.problems.push(`sex "${sex}"`);
  }
  const units = params.get("units");
  if (units !== null) {
    if (kUnits.includes(units)) state.units = units;
    else state.problems.push(`units "${units}"`);
  }
  const tapes = params.get("tapes");
  if (tapes !== null) state.tapes = tapes !== "0";
  const pose = params.get("pose");
  if (pose !== null) {
    if (kPoseIds.includes(pose)) state.pose = pose;
    else state.problems.push(`pose "${pose}"`);
  }
  const m = params.get("m");
  if (m !== null) {
    state.measurements = {};
    for (const pair of m.split(",").filter(Boolean)) {
      const [name, raw, extra] = pair.split(":");
      const value = Number(raw);
      if (
        !name ||
        raw === undefined ||
        extra !== undefined ||
        raw === "" ||
        !Number.isFinite(value)
      ) {
        state.problems.push(`"${pair}"`);
        continue;
      }
      state.measurements[name] = value;
    }
  }
  return state;
}
