// The measurement editor: one row per measurement of the model, grouped, each with an include
// toggle, a slider between − / + steppers and a numeric field in display units, the fit of the
// achieved value (or the prediction, when left out) and an error line for what cannot be sent.
// The steppers are the single-pointer alternative to dragging the slider (WCAG 2.2 2.5.7); the
// verdict is a word and a symbol as well as a colour (WCAG 1.4.1).
//
// The editor owns no state: the app passes values and the included set in (render) and hears
// about every edit through callbacks. Invalid text never reaches a callback.
import { kGroups, groupOf, labelOf, rangeOf, fitClass } from "./measurements.js";
import {
  unitOf,
  toDisplay,
  fromDisplay,
  formatNumber,
  formatValue,
  formatDelta,
  parseDisplay,
  stepOf,
} from "./units.js";

const kFitWords = {
  within: "within the ISO 20685-1 allowance",
  near: "near: up to twice the allowance",
  outside: "outside the allowance",
};

// What a row shows before its achieved value: a symbol of its own shape for each verdict (hidden
// from screen readers, which read the word), so the verdict never rests on colour alone.
export const kVerdicts = {
  within: { symbol: "✓", word: "within" },
  near: { symbol: "!", word: "near" },
  outside: { symbol: "✗", word: "outside" },
};

// A stepper press moves the value by this many slider steps: 1 cm, 1 in, 1 kg or 1 lb. The
// slider's own step (0.1) stays for the arrow keys and fine dragging.
const kStepperSteps = 10;

function element(tag, props = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(props)) {
    if (key === "dataset") Object.assign(node.dataset, value);
    else if (key in node && !key.startsWith("aria")) node[key] = value;
    else node.setAttribute(key, value);
  }
  node.append(...children);
  return node;
}

function stepperButton(text, name, id) {
  return element("button", { type: "button", id, className: "stepper", "aria-label": name }, text);
}

export class MeasurementEditor {
  /**
   * callbacks: onValue(name, value, phase) with phase 'drag' (slider moving) or 'commit' (released,
   * Enter, blur); onInclude(name, included); onFocus(name | null).
   */
  constructor(container, callbacks) {
    this.container = container;
    this.callbacks = callbacks;
    this.rows = new Map();
    this.units = "metric";
    this.values = {};
    this.included = new Set();
    this.result = null;
  }

  /** Builds a row for every measurement of the model (its `measurements` array). */
  setModel(measurements) {
    this.container.replaceChildren();
    this.rows.clear();
    for (const group of kGroups) {
      const members = measurements.filter((m) => groupOf(m) === group.id);
      if (members.length === 0) continue;
      const list = element("div", { className: "group-rows" });
      for (const m of members) list.append(this.createRow(m));
      const heading = element("h2", { id: `group-${group.id}` }, group.title);
      this.container.append(
        element("section", { className: "group", "aria-labelledby": heading.id }, heading, list),
      );
    }
  }

  createRow(m) {
    const id = m.name.replaceAll("_", "-");
    const label = labelOf(m.name);
    const row = {
      measurement: m,
      range: rangeOf(m),
      include: element("input", {
        type: "checkbox",
        id: `use-${id}`,
        className: "include",
        "aria-label": `Use ${label}`,
        title: "Use this measurement (unchecked: predicted from the others)",
      }),
      label: element("label", { htmlFor: `value-${id}`, id: `label-${id}` }, label),
      slider: element("input", {
        type: "range",
        id: `slider-${id}`,
        "aria-label": `${label} slider`,
      }),
      decrease: stepperButton("−", `Decrease ${label}`, `down-${id}`),
      increase: stepperButton("+", `Increase ${label}`, `up-${id}`),
      field: element("input", {
        type: "text",
        id: `value-${id}`,
        className: "value",
        inputMode: "decimal",
        autocomplete: "off",
        spellcheck: false,
        "aria-describedby": `unit-${id} fit-${id} error-${id} desc-${id}`,
      }),
      unit: element("span", { id: `unit-${id}`, className: "unit" }),
      fit: element("div", { id: `fit-${id}`, className: "fit" }),
      error: element("div", { id: `error-${id}`, className: "error-text", hidden: true }),
      // Read by screen readers with the field; shown to everyone in the viewer's caption on focus
      // (showing it inside the row would shift the rows below under the pointer).
      desc: element("div", { id: `desc-${id}`, className: "visually-hidden" }, m.description ?? ""),
      invalid: false,
    };
    row.root = element(
      "div",
      { className: "row", dataset: { name: m.name } },
      element(
        "div",
        { className: "row-head" },
        element("label", { className: "include-target" }, row.include),
        row.label,
        row.desc,
      ),
      element(
        "div",
        { className: "row-controls" },
        row.decrease,
        row.slider,
        row.increase,
        row.field,
        row.unit,
      ),
      row.fit,
      row.error,
    );
    this.rows.set(m.name, row);

    row.include.addEventListener("change", () => {
      this.callbacks.onInclude(m.name, row.include.checked);
    });
    row.slider.addEventListener("input", () => this.onSlider(row, "drag"));
    row.slider.addEventListener("change", () => this.onSlider(row, "commit"));
    row.decrease.addEventListener("click", () => this.onStepper(row, -1));
    row.increase.addEventListener("click", () => this.onStepper(row, +1));
    row.field.addEventListener("input", () => this.validateField(row));
    row.field.addEventListener("change", () => this.onField(row));
    row.root.addEventListener("focusin", () => this.callbacks.onFocus(m.name));
    row.root.addEventListener("focusout", (e) => {
      if (!row.root.contains(e.relatedTarget)) this.callbacks.onFocus(null);
    });
    return row.root;
  }

  onSlider(row, phase) {
    const unit = unitOf(row.measurement, this.units);
    const value = fromDisplay(Number(row.slider.value), unit);
    this.setInvalid(row, null);
    row.field.value = formatNumber(value, unit);
    this.callbacks.onValue(row.measurement.name, value, phase);
  }

  /**
   * One stepper press: the value shown (the prediction, for a row left out) moves by
   * kStepperSteps slider steps, kept inside the range, and is committed like a typed value.
   */
  onStepper(row, direction) {
    const unit = unitOf(row.measurement, this.units);
    const shown = Number(row.slider.value);
    const next = shown + direction * kStepperSteps * stepOf(unit);
    const { min, max } = row.range;
    const value = Math.min(max, Math.max(min, fromDisplay(Number(next.toFixed(8)), unit)));
    this.setInvalid(row, null);
    row.field.value = formatNumber(value, unit);
    row.slider.value = row.field.value;
    this.callbacks.onValue(row.measurement.name, value, "commit");
  }

  /** Parses the field; shows what is wrong next to it. Returns the value, or null if invalid. */
  validateField(row) {
    const unit = unitOf(row.measurement, this.units);
    const value = parseDisplay(row.field.value, unit);
    const { min, max } = row.range;
    const rangeText = `${formatNumber(min, unit)}–${formatValue(max, unit)}`;
    if (value === null) {
      this.setInvalid(row, `Enter a number from ${rangeText}.`);
      return null;
    }
    // Compare what the user can see: a typed "40.0" at a minimum shown as 40.0 is accepted.
    const shown = Number(toDisplay(value, unit).toFixed(8));
    const lo = Number(formatNumber(min, unit));
    const hi = Number(formatNumber(max, unit));
    if (shown < lo || shown > hi) {
      this.setInvalid(row, `Out of range: allowed ${rangeText}.`);
      return null;
    }
    this.setInvalid(row, null);
    return Math.min(max, Math.max(min, value));
  }

  onField(row) {
    const value = this.validateField(row);
    if (value === null) return; // never sent; the body stays as it is
    this.callbacks.onValue(row.measurement.name, value, "commit");
  }

  setInvalid(row, message) {
    row.invalid = message !== null;
    row.error.hidden = !row.invalid;
    row.error.textContent = message ?? "";
    row.field.setAttribute("aria-invalid", String(row.invalid));
    row.root.classList.toggle("invalid", row.invalid);
  }

  /** Redraws every row from values (model units), the included set and the display units. */
  render({ values, included, units }) {
    this.values = values;
    this.included = included;
    this.units = units;
    for (const row of this.rows.values()) this.renderRow(row);
  }

  renderRow(row) {
    const { name } = row.measurement;
    const unit = unitOf(row.measurement, this.units);
    const included = this.included.has(name);
    const predicted = this.result?.predicted?.[name];
    const value = included ? this.values[name] : (predicted?.mean ?? this.values[name]);
    const step = stepOf(unit);

    row.include.checked = included;
    row.root.classList.toggle("left-out", !included);
    row.unit.textContent = unit;
    row.slider.step = String(step);
    row.slider.min = formatNumber(row.range.min, unit);
    row.slider.max = formatNumber(row.range.max, unit);
    if (Number.isFinite(value)) {
      row.slider.value = formatNumber(value, unit);
      row.slider.setAttribute("aria-valuetext", formatValue(value, unit));
      // Don't overwrite what the user is typing, nor an invalid entry they still have to fix.
      if (document.activeElement !== row.field && !row.invalid) {
        row.field.value = formatNumber(value, unit);
      }
    }
    this.renderFit(row, unit, included, predicted);
  }

  renderFit(row, unit, included, predicted) {
    const { name, allowance } = row.measurement;
    const achieved = this.result?.achieved?.[name];
    delete row.root.dataset.fit;
    row.fit.replaceChildren();
    if (!included) {
      row.fit.textContent = predicted
        ? `predicted ${formatNumber(predicted.mean, unit)} ± ${formatValue(predicted.sd, unit)}`
        : "left out";
      row.fit.title = "Not used: the model predicts it from the measurements you gave (mean ± SD)";
      return;
    }
    const requested = this.result?.requested?.[name];
    if (!Number.isFinite(achieved) || !Number.isFinite(requested)) {
      row.fit.textContent = "";
      return;
    }
    const fit = fitClass(requested, achieved, allowance);
    row.root.dataset.fit = fit;
    const { symbol, word } = kVerdicts[fit];
    row.fit.append(
      element(
        "span",
        { className: "verdict" },
        element("span", { className: "verdict-symbol", "aria-hidden": "true" }, symbol),
        word,
      ),
      ` · achieved ${formatValue(achieved, unit)} (${formatDelta(achieved - requested, unit)})`,
    );
    row.fit.title = `${kFitWords[fit]} of ${formatValue(allowance, unit)}`;
  }

  /** Shows an estimate's requested / achieved / predicted values. */
  setResult(result) {
    this.result = result;
    for (const row of this.rows.values()) {
      this.renderRow(row);
    }
  }

  /** Forgets every invalid entry (a preset or an import replaces what was typed). */
  clearErrors() {
    for (const row of this.rows.values()) this.setInvalid(row, null);
  }

  focusField(name) {
    this.rows.get(name)?.field.focus();
  }
}
