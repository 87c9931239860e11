// The advisor behind the facade: a modal dialog that asks height, weight (and sex when the chart
// is unisex) and a fit preference, then at most three ask-next tape measurements, and shows the
// size, how sure it is, the alternative, per-zone verdicts in the shopper's units and the reason.
// State lives in this object only; localStorage is written only after "remember me" (store.js).
// Steps are rendered from state as HTML (small and rebuilt whole), so a live attribute change
// re-renders the step the shopper is on without losing what they typed.
import { AdvisorError, chartSex, fetchChart, sizingFor, warmUp } from "./engine.js";
import { kPictures } from "./how_to_measure.js";
import { messagesFor } from "./messages.js";
import { kPanelStyle } from "./panel_style.js";
import { forgetProfile, loadProfile, saveProfile } from "./store.js";
import {
  formatterFor,
  heightFromMm,
  heightToMm,
  lengthFromMm,
  lengthToMm,
  parseLocaleNumber,
  unitSystem,
  weightFromKg,
  weightToKg,
} from "./units.js";

const kMaxQuestions = 3;
const kSureEnough = 0.8; // stop asking once the top size is this likely
const kIcons = { tight: "−−", slightly_tight: "−", good: "✓", slightly_loose: "+", loose: "++" };
const kFits = ["tight", "regular", "loose"];

function esc(text) {
  return String(text).replace(
    /[&<>"']/g,
    (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c],
  );
}

export class AdvisorPanel {
  constructor(host, root) {
    this.host = host;
    const style = document.createElement("style");
    style.textContent = kPanelStyle;
    this.dialog = document.createElement("dialog");
    this.dialog.setAttribute("part", "dialog");
    this.dialog.setAttribute("aria-labelledby", "advisor-title");
    root.append(style, this.dialog);
    this.dialog.addEventListener("close", () => this.#onClosed());
    this.dialog.addEventListener("click", (e) => this.#onClick(e));
    this.dialog.addEventListener("submit", (e) => this.#onSubmit(e));
    this.dialog.addEventListener("change", (e) => this.#onChange(e));
    this.dialog.addEventListener("input", (e) => this.#onInput(e));
    this.closeReason = "dismiss";
    this.chartToken = 0;
    this.chart = null; // {sizing, chart, info, url}
    this.body = null; // the 3D view while shown
    const system = unitSystem(host.getAttribute("units"));
    this.state = {
      step: "loading",
      sex: host.getAttribute("sex") === "male" ? "male" : "female",
      heightUnit: system.height,
      weightUnit: system.weight,
      fit: kFits.includes(host.getAttribute("fit")) ? host.getAttribute("fit") : "regular",
      text: {}, // field id → what the shopper typed
      entered: {}, // measurement → mm (body_mass kg)
      asked: [],
      question: null,
      rec: null,
      selected: null,
      fieldError: null, // {field, message}
      fatal: null, // AdvisorError
      remember: false,
      notice: "",
    };
    const profile = loadProfile();
    if (profile) this.#restore(profile);
  }

  get words() {
    return messagesFor(this.host.getAttribute("locale") || document.documentElement.lang);
  }

  get locale() {
    return this.host.getAttribute("locale") || document.documentElement.lang || "en";
  }

  get lengthUnit() {
    return this.state.heightUnit === "cm" ? "cm" : "in";
  }

  open() {
    if (!this.dialog.open) this.dialog.showModal();
    this.closeReason = "dismiss";
    if (!this.chart && this.state.step !== "error") this.#loadChart(true);
    else this.#render();
  }

  close(reason) {
    this.closeReason = reason;
    this.dialog.close();
  }

  attributeChanged(name) {
    if (name === "chart" || (name === "sex" && this.chart?.unisex)) {
      if (name === "sex")
        this.state.sex = this.host.getAttribute("sex") === "male" ? "male" : "female";
      this.chart = null;
      if (this.dialog.open) this.#loadChart(false);
      return;
    }
    if (name === "units") {
      const system = unitSystem(this.host.getAttribute("units"));
      this.#convertHeight(system.height);
      this.#convertWeight(system.weight);
    }
    if (name === "fit" && kFits.includes(this.host.getAttribute("fit")))
      this.state.fit = this.host.getAttribute("fit");
    if ((name === "in-stock" || name === "fit") && this.state.rec) this.#recommend(false);
    else if (this.dialog.open) this.#render({ keepFocus: true });
  }

  forget() {
    forgetProfile();
    Object.assign(this.state, {
      text: {},
      entered: {},
      asked: [],
      question: null,
      rec: null,
      selected: null,
      remember: false,
      fieldError: null,
      step: this.chart ? "basics" : this.state.step,
      notice: this.words.forgotten,
    });
    this.#disposeBody();
    this.host.setSize(null);
    if (this.dialog.open) this.#render();
  }

  // ---- loading -------------------------------------------------------------------------------

  async #loadChart(first) {
    const token = ++this.chartToken;
    const url = this.host.getAttribute("chart");
    this.state.step = "loading";
    this.#render();
    try {
      const text = await fetchChart(url);
      const declared = chartSex(text);
      const sex = declared === "unisex" ? this.state.sex : declared;
      const sizing = await sizingFor(sex);
      let chart;
      try {
        chart = sizing.parseChart(text);
      } catch (e) {
        throw new AdvisorError("SizeChart", e.message, "chart");
      }
      if (token !== this.chartToken) return chart.dispose();
      this.chart?.chart.dispose();
      this.chart = { sizing, chart, info: chart.info, url, unisex: declared === "unisex" };
      this.state.sex = sex;
      this.state.fatal = null;
      this.#emit("ready", {
        chart: url,
        chartName: chart.info.name,
        garment: chart.info.garment,
        sex,
        sizes: chart.info.sizes.map((s) => s.label),
        inStock: this.#inStock(),
      });
      if (this.state.rec) this.#recommend(false);
      else {
        this.state.step = "basics";
        this.#render();
        this.#warmUp();
      }
    } catch (e) {
      if (token !== this.chartToken) return;
      this.#fail(
        e instanceof AdvisorError ? e : new AdvisorError("Engine", String(e?.message ?? e)),
      );
    }
    void first;
  }

  /** Warms the engine and the locale's number formats up when the page is idle (engine.js). */
  #warmUp() {
    const chart = this.chart;
    const idle = globalThis.requestIdleCallback ?? ((f) => setTimeout(f, 0));
    idle(() => {
      if (this.chart !== chart || this.state.rec) return;
      formatterFor(this.locale);
      try {
        warmUp(chart.sizing, chart.chart);
      } catch {
        // Only a warm-up: a real recommendation reports any engine error itself.
      }
    });
  }

  #fail(error) {
    this.state.fatal = error;
    this.state.step = "error";
    this.#emit("error", { code: error.code, message: error.message, field: error.field });
    this.#render();
  }

  #inStock() {
    const raw = this.host.getAttribute("in-stock");
    const labels = this.chart?.info.sizes.map((s) => s.label) ?? [];
    if (raw == null || raw.trim() === "") return labels;
    const wanted = raw.split(/[\s,]+/).filter(Boolean);
    return labels.filter((l) => wanted.includes(l));
  }

  // ---- events from the dialog ----------------------------------------------------------------

  #onClosed() {
    this.#disposeBody();
    this.#emit("close", { size: this.state.selected, reason: this.closeReason });
  }

  #onClick(e) {
    const target = e.target.closest("button");
    if (!target) return;
    const action = target.dataset.action;
    if (action === "close") this.close("button");
    else if (action === "skip") this.#showResult();
    else if (action === "size") this.#select(target.dataset.size);
    else if (action === "cart") this.#addToCart();
    else if (action === "body") this.#showBody();
    else if (action === "forget") this.forget();
    else if (action === "restart") {
      Object.assign(this.state, { step: "basics", asked: [], question: null, fieldError: null });
      this.#disposeBody();
      this.#render();
    } else if (action === "retry") this.#loadChart(false);
    else if (action === "view") this.body?.setView(target.dataset.view);
  }

  #onInput(e) {
    if (e.target.name) this.state.text[e.target.name] = e.target.value;
  }

  #onChange(e) {
    const t = e.target;
    if (t.name === "height-unit") this.#convertHeight(t.value);
    else if (t.name === "weight-unit") this.#convertWeight(t.value);
    else if (t.name === "fit") this.state.fit = t.value;
    else if (t.name === "remember") this.#setRemember(t.checked);
    else if (t.name === "sex" && this.state.sex !== t.value) {
      this.state.sex = t.value;
      this.chart = null;
      this.#loadChart(false);
      return;
    } else return;
    if (t.name === "height-unit" || t.name === "weight-unit") this.#render({ keepFocus: true });
  }

  #onSubmit(e) {
    e.preventDefault();
    this.state.notice = "";
    if (e.target.dataset.form === "basics") this.#submitBasics();
    else if (e.target.dataset.form === "question") this.#submitAnswer();
  }

  // ---- units ---------------------------------------------------------------------------------

  #num(id) {
    return parseLocaleNumber(this.state.text[id], this.locale);
  }

  #heightMm() {
    const u = this.state.heightUnit;
    return u === "cm"
      ? heightToMm("cm", { cm: this.#num("h-cm") })
      : heightToMm("ftin", { ft: this.#num("h-ft"), in: this.#num("h-in") });
  }

  #weightKg() {
    const u = this.state.weightUnit;
    if (u === "kg") return weightToKg("kg", { kg: this.#num("w-kg") });
    if (u === "lb") return weightToKg("lb", { lb: this.#num("w-lb") });
    return weightToKg("stlb", { st: this.#num("w-st"), lb: this.#num("w-stlb") });
  }

  #setText(values) {
    const f = formatterFor(this.locale);
    for (const [id, v] of Object.entries(values)) this.state.text[id] = f.two.format(v);
  }

  #convertHeight(unit) {
    if (unit === this.state.heightUnit) return;
    const mm = this.#heightMm();
    this.state.heightUnit = unit;
    if (!Number.isFinite(mm)) return;
    const f = heightFromMm(unit, mm);
    this.#setText(unit === "cm" ? { "h-cm": f.cm } : { "h-ft": f.ft, "h-in": f.in });
  }

  #convertWeight(unit) {
    if (unit === this.state.weightUnit) return;
    const kg = this.#weightKg();
    this.state.weightUnit = unit;
    if (!Number.isFinite(kg)) return;
    const f = weightFromKg(unit, kg);
    if (unit === "kg") this.#setText({ "w-kg": f.kg });
    else if (unit === "lb") this.#setText({ "w-lb": f.lb });
    else this.#setText({ "w-st": f.st, "w-stlb": f.lb });
  }

  /** A value checked against the sizing model's plausible range; sets fieldError if it fails. */
  #check(name, value, field, show) {
    const w = this.words;
    const label = w.names[name] ?? name;
    if (!Number.isFinite(value)) {
      const empty = !(this.state.text[field] ?? "").trim();
      return this.#invalid(field, empty ? w.errors.missing(label) : w.errors.notNumber(label));
    }
    const m = this.chart.sizing.measurements.find((x) => x.name === name);
    if (value < m.min || value > m.max)
      return this.#invalid(field, w.errors.range(label, show(m.min), show(m.max)));
    return true;
  }

  #invalid(field, message) {
    this.state.fieldError = { field, message };
    this.#emit("error", { code: "InvalidInput", message, field });
    this.#render({ focus: field });
    return false;
  }

  // ---- steps ---------------------------------------------------------------------------------

  #submitBasics() {
    const f = formatterFor(this.locale);
    const hField = this.state.heightUnit === "cm" ? "h-cm" : "h-ft";
    const wField = { kg: "w-kg", lb: "w-lb", stlb: "w-st" }[this.state.weightUnit];
    const stature = this.#heightMm();
    if (!this.#check("stature", stature, hField, (mm) => f.height(this.state.heightUnit, mm)))
      return;
    const mass = this.#weightKg();
    if (!this.#check("body_mass", mass, wField, (kg) => f.weight(this.state.weightUnit, kg)))
      return;
    this.state.fieldError = null;
    this.state.entered = { stature, body_mass: mass };
    this.state.asked = [];
    this.#recommend(true);
  }

  #submitAnswer() {
    const name = this.state.question;
    const f = formatterFor(this.locale);
    const value = lengthToMm(this.lengthUnit, this.#num("answer"));
    if (!this.#check(name, value, "answer", (mm) => f.length(this.lengthUnit, mm))) return;
    this.state.fieldError = null;
    this.state.entered[name] = value;
    this.state.text.answer = "";
    this.#recommend(true);
  }

  /** Recommends from what was entered; `ask` goes on to the next question when one helps. */
  #recommend(ask) {
    if (!this.chart) return;
    let rec;
    const start = performance.now();
    try {
      rec = this.chart.sizing.recommend(this.chart.chart, this.state.entered, {
        fit: this.state.fit,
        inStock: this.#inStock(),
      });
      // A User Timing entry, for the page's own monitoring and bench/advisor_weight.mjs.
      performance.measure("bodyfit-advisor:recommend", { start, end: performance.now() });
    } catch (e) {
      this.#fail(new AdvisorError(e.code ?? "Engine", e.message));
      return;
    }
    this.state.rec = rec;
    this.state.selected = rec.best;
    if (this.state.remember) this.#save();
    const best = rec.sizes.find((s) => s.label === rec.best);
    const next = rec.askNext.find((a) => !this.state.asked.includes(a.measurement));
    if (ask && next && best.probability < kSureEnough && this.state.asked.length < kMaxQuestions) {
      this.state.question = next.measurement;
      this.state.asked.push(next.measurement);
      this.state.step = "question";
      this.#render();
      return;
    }
    this.#showResult();
  }

  #showResult() {
    const rec = this.state.rec;
    this.state.step = "result";
    this.host.setSize(this.state.selected);
    const best = rec.sizes.find((s) => s.label === rec.best);
    const runner = rec.sizes.find((s) => s.label === rec.runnerUp);
    this.#emit("recommend", {
      size: rec.best,
      probability: best.probability,
      confidence: this.#confidence(best.probability),
      alternative: rec.runnerUp,
      alternativeProbability: runner?.probability ?? 0,
      between: rec.between,
      decidingZone: rec.decidingZone,
      noSizeFits: rec.noSizeFits ? { end: rec.noSizeFits.end, zone: rec.noSizeFits.zone } : null,
      zones: best.zones.map((z) => ({
        measurement: z.measurement,
        level: z.level,
        entered: z.entered,
      })),
      sizes: rec.sizes.map((s) => ({
        label: s.label,
        probability: s.probability,
        inStock: s.inStock,
      })),
      fit: this.state.fit,
      questionsAsked: this.state.asked.length,
    });
    this.#render();
  }

  #select(label) {
    this.state.selected = label;
    this.host.setSize(label);
    const size = this.state.rec.sizes.find((s) => s.label === label);
    this.#emit("select", {
      size: label,
      recommended: label === this.state.rec.best,
      probability: size.probability,
    });
    const hadBody = this.body !== null;
    this.#render({ focus: `size-${label}` });
    if (hadBody) this.#showBody(); // the same body, its tapes coloured for the chosen size
  }

  #addToCart() {
    const label = this.state.selected;
    this.#emit("add-to-cart", {
      size: label,
      recommended: label === this.state.rec.best,
      probability: this.state.rec.sizes.find((s) => s.label === label).probability,
    });
  }

  async #showBody() {
    const view = this.dialog.querySelector("[data-body]");
    if (!view || this.body) return;
    const w = this.words;
    view.hidden = false;
    const status = view.querySelector("[role=status]");
    status.textContent = w.bodyLoading;
    try {
      const { BodyView } = await import("./body_view.js");
      const sizeFit = this.state.rec.sizes.find((s) => s.label === this.state.selected);
      this.body = await BodyView.create(view.querySelector(".view"), {
        modelUrl: new URL(
          `${this.state.sex}.bfmodel`,
          new URL(this.host.getAttribute("model-base") || "models/", document.baseURI),
        ),
        entered: this.state.entered,
        zones: sizeFit.zones,
      });
      status.textContent = "";
      view.querySelector(".legend").hidden = false;
      view.querySelector(".views").hidden = false;
    } catch (e) {
      status.textContent = w.errors.body;
      this.#emit("error", { code: "Body", message: String(e?.message ?? e), field: null });
    }
  }

  #disposeBody() {
    this.body?.dispose();
    this.body = null;
  }

  // ---- remember me ---------------------------------------------------------------------------

  #setRemember(on) {
    this.state.remember = on;
    if (on) this.#save();
    else forgetProfile();
  }

  #save() {
    const s = this.state;
    saveProfile({
      sex: s.sex,
      heightUnit: s.heightUnit,
      weightUnit: s.weightUnit,
      fit: s.fit,
      text: s.text,
      entered: s.entered,
    });
  }

  #restore(p) {
    const s = this.state;
    if (p.heightUnit === "cm" || p.heightUnit === "ftin") s.heightUnit = p.heightUnit;
    if (["kg", "lb", "stlb"].includes(p.weightUnit)) s.weightUnit = p.weightUnit;
    if (kFits.includes(p.fit)) s.fit = p.fit;
    if (p.sex === "female" || p.sex === "male") s.sex = p.sex;
    if (p.text && typeof p.text === "object") s.text = { ...p.text, answer: "" };
    s.remember = true;
  }

  // ---- rendering -----------------------------------------------------------------------------

  #emit(type, detail) {
    this.host.dispatchEvent(new CustomEvent(type, { detail, bubbles: true, composed: true }));
  }

  #confidence(p) {
    return p >= 0.75 ? "high" : p >= 0.45 ? "medium" : "low";
  }

  #render({ focus = null, keepFocus = false } = {}) {
    const active = keepFocus ? this.dialog.querySelector(":focus")?.id : null;
    this.#disposeBody();
    const w = this.words;
    const s = this.state;
    const steps = {
      loading: () => `<p role="status">${esc(w.loading)}</p>`,
      error: () => this.#errorHtml(),
      basics: () => this.#basicsHtml(),
      question: () => this.#questionHtml(),
      result: () => this.#resultHtml(),
    };
    this.dialog.lang = this.locale;
    this.dialog.innerHTML = `<header part="header"><h2 id="advisor-title" tabindex="-1" part="title">${esc(w.title)}</h2>
<button type="button" data-action="close" part="close" aria-label="${esc(w.close)}">✕</button></header>
<div class="body">${steps[s.step]()}<p class="note" role="status" aria-live="polite">${esc(s.notice)}</p></div>`;
    const target =
      (focus && this.dialog.querySelector(`#${CSS.escape(focus)}`)) ||
      (active && this.dialog.querySelector(`#${CSS.escape(active)}`)) ||
      this.dialog.querySelector("[autofocus]") ||
      this.dialog.querySelector("#advisor-title");
    target?.focus();
  }

  #errorHtml() {
    const w = this.words;
    const e = this.state.fatal;
    const text =
      e.code === "ChartLoad"
        ? w.errors.chart(this.host.getAttribute("chart") ?? "")
        : e.code === "SizeChart"
          ? w.errors.chartInvalid(e.message)
          : w.errors.engine;
    return `<p class="error" role="alert" part="error">${esc(text)}</p>
<div class="actions"><button type="button" data-action="retry">${esc(w.retry)}</button></div>`;
  }

  #field(id, label, unit) {
    const err = this.state.fieldError?.field === id;
    return `<div class="unit"><input type="text" inputmode="decimal" autocomplete="off" id="${id}" name="${id}"
 part="input" aria-label="${esc(label)}" value="${esc(this.state.text[id] ?? "")}"
 ${err ? 'aria-invalid="true" aria-describedby="field-error"' : ""}><span aria-hidden="true">${esc(unit)}</span></div>`;
  }

  #errorLine() {
    const e = this.state.fieldError;
    return `<p class="error" id="field-error" role="alert">${e ? esc(e.message) : ""}</p>`;
  }

  #select_(name, label, options, value) {
    return `<label for="${name}-select" class="visually">${esc(label)}</label><select id="${name}-select" name="${name}" part="input">${options
      .map(
        (o) =>
          `<option value="${o}"${o === value ? " selected" : ""}>${esc(this.words[o])}</option>`,
      )
      .join("")}</select>`;
  }

  #basicsHtml() {
    const w = this.words;
    const s = this.state;
    const c = this.chart;
    const height =
      s.heightUnit === "cm"
        ? this.#field("h-cm", `${w.height} (${w.cm})`, w.cm)
        : this.#field("h-ft", `${w.height} (${w.ft})`, w.ft) +
          this.#field("h-in", `${w.height} (${w.in})`, w.in);
    const weight =
      s.weightUnit === "kg"
        ? this.#field("w-kg", `${w.weight} (${w.kg})`, w.kg)
        : s.weightUnit === "lb"
          ? this.#field("w-lb", `${w.weight} (${w.lb})`, w.lb)
          : this.#field("w-st", `${w.weight} (${w.st})`, w.st) +
            this.#field("w-stlb", `${w.weight} (${w.lb})`, w.lb);
    const sex = c.unisex
      ? `<fieldset><legend>${esc(w.sex)}</legend><div class="choices">${["female", "male"]
          .map(
            (x) =>
              `<label><input type="radio" name="sex" value="${x}"${x === s.sex ? " checked" : ""}>${esc(w[x])}</label>`,
          )
          .join("")}</div></fieldset>`
      : "";
    const fitNames = { tight: w.fitTight, regular: w.fitRegular, loose: w.fitLoose };
    return `<p class="note">${esc(w.chartFor(c.info.name))}</p>
<p class="note">${esc(w.privacy)}</p>
<form data-form="basics" part="form" novalidate>${sex}
<fieldset><legend>${esc(w.height)}</legend><div class="row">${height}${this.#select_("height-unit", w.unitsHeight, ["cm", "ftin"], s.heightUnit)}</div></fieldset>
<fieldset><legend>${esc(w.weight)}</legend><div class="row">${weight}${this.#select_("weight-unit", w.unitsWeight, ["kg", "lb", "stlb"], s.weightUnit)}</div></fieldset>
<fieldset><legend>${esc(w.fit)}</legend><div class="choices">${kFits
      .map(
        (x) =>
          `<label><input type="radio" name="fit" value="${x}"${x === s.fit ? " checked" : ""}>${esc(fitNames[x])}</label>`,
      )
      .join("")}</div></fieldset>
${this.#errorLine()}
<div class="actions"><button type="submit" class="primary" part="primary">${esc(w.submit)}</button></div></form>
${this.#rememberHtml()}`;
  }

  #rememberHtml() {
    const w = this.words;
    return `<label class="check"><input type="checkbox" name="remember" id="remember"${this.state.remember ? " checked" : ""}>${esc(w.remember)}</label>
<div class="actions"><button type="button" data-action="forget" part="forget">${esc(w.forget)}</button></div>`;
  }

  #pictureHtml(name) {
    const p = kPictures[this.state.sex];
    const tape = p?.tapes[name];
    if (!tape) return "";
    const w = this.words;
    return `<svg viewBox="${p.viewBox}" role="img" aria-label="${esc(w.picture(w.names[name] ?? name))}">
<path d="${p.silhouette}" fill="#c9ced4"/>
<path d="${tape.back}" fill="none" stroke="#1f5fbf" stroke-width="${p.stroke}" stroke-dasharray="${p.stroke * 2}" opacity=".7"/>
<path d="${tape.front}" fill="none" stroke="#0a3d91" stroke-width="${p.stroke * 1.6}" stroke-linecap="round"/></svg>`;
  }

  #questionHtml() {
    const w = this.words;
    const s = this.state;
    const name = s.question;
    const label = w.names[name] ?? name;
    return `<p class="note">${esc(w.question(s.asked.length, kMaxQuestions))} · ${esc(w.optional)}</p>
<form data-form="question" part="form" novalidate>
<label for="answer">${esc(label)} (${esc(this.lengthUnit)})</label>
<div class="how">${this.#pictureHtml(name)}<div><strong>${esc(w.howTo)}</strong><p>${esc(w.how[name] ?? "")}</p></div></div>
<div class="row">${this.#field("answer", `${label} (${this.lengthUnit})`, this.lengthUnit).replace("aria-label", "autofocus aria-label")}</div>
${this.#errorLine()}
<div class="actions"><button type="submit" class="primary" part="primary">${esc(w.next)}</button>
<button type="button" data-action="skip">${esc(w.skip)}</button></div></form>`;
  }

  #resultHtml() {
    const w = this.words;
    const s = this.state;
    const rec = s.rec;
    const f = formatterFor(this.locale);
    const unit = this.lengthUnit;
    const best = rec.sizes.find((x) => x.label === rec.best);
    const runner = rec.sizes.find((x) => x.label === rec.runnerUp);
    const sel = rec.sizes.find((x) => x.label === s.selected) ?? best;
    const pct = (p) => f.percent.format(p);
    const sureWords = { high: w.sureHigh, medium: w.sureMedium, low: w.sureLow }[
      this.#confidence(best.probability)
    ];
    const iv = (i) =>
      f.interval(unit, i, { upTo: (x) => `≤ ${x}`, from: (x) => `≥ ${x}`, any: "—" });
    const zoneName = (m) => w.names[m] ?? m;
    const rows = sel.zones
      .map(
        (z) => `<tr><th scope="row">${esc(zoneName(z.measurement))}</th>
<td>${esc(f.length(unit, z.predicted))} <small>(${esc(z.entered ? w.entered : w.estimated)})</small></td>
<td>${esc(iv(z.interval))}</td>
<td><span class="verdict ${z.level}"><span class="icon" aria-hidden="true">${kIcons[z.level]}</span>${esc(w.levels[z.level])}</span></td></tr>`,
      )
      .join("");
    const reasons = best.zones.map((z) => {
      const body = f.length(unit, z.predicted);
      const args = [zoneName(z.measurement), body, best.label, iv(z.interval)];
      if (z.level === "good") return w.reasonInside(...args);
      const side = z.level.endsWith("tight") ? "hi" : "lo";
      if (!z.level.startsWith("slightly")) return w.reasonOutside(...args, side);
      const { lo, hi } = z.interval;
      const inside = (lo == null || z.predicted >= lo) && (hi == null || z.predicted <= hi);
      return inside ? w.reasonNear(...args, side) : w.reasonJust(...args, side);
    });
    const inputs = Object.keys(s.entered).map((n) => w.names[n] ?? n);
    reasons.push(w.reasonFrom(w.and(inputs)));
    const sizes = rec.sizes
      .map(
        (
          x,
        ) => `<button type="button" id="size-${esc(x.label)}" data-action="size" data-size="${esc(x.label)}" part="size"
 aria-pressed="${x.label === s.selected}"${x.inStock ? "" : " disabled"}>${esc(x.label)}<small>${esc(x.inStock ? pct(x.probability) : w.outOfStock)}</small></button>`,
      )
      .join("");
    const legend = ["tight", "slightly_tight", "good", "slightly_loose", "loose"]
      .map(
        (l) =>
          `<li class="verdict ${l}"><span class="icon" aria-hidden="true">${kIcons[l]}</span>${esc(w.levels[l])}</li>`,
      )
      .join("");
    return `<section part="result" aria-labelledby="result-title">
<h3 id="result-title">${esc(w.result)}</h3>
<p class="big" data-size="${esc(rec.best)}">${esc(rec.between && runner ? w.between(best.label, runner.label) : best.label)}</p>
<p class="sure">${esc(w.sure(sureWords, pct(best.probability)))}</p>
${runner ? `<p>${esc(w.alternative(runner.label, pct(runner.probability)))}</p>` : ""}
${rec.between && rec.decidingZone ? `<p>${esc(w.betweenWhy(zoneName(rec.decidingZone)))}</p>` : ""}
${rec.noSizeFits ? `<p class="error">${esc(w.noSizeFits(zoneName(rec.noSizeFits.zone), rec.noSizeFits.end))}</p>` : ""}
<ul>${reasons.map((r) => `<li>${esc(r)}</li>`).join("")}</ul>
<h3>${esc(w.zones)} — ${esc(sel.label)}</h3>
<table part="zones"><tbody>${rows}</tbody></table>
<h3 id="sizes-title">${esc(w.otherSizes)}</h3>
<div class="sizes" role="group" aria-labelledby="sizes-title">${sizes}</div>
<p class="note">${esc(w.selected(s.selected))}</p>
<div class="actions"><button type="button" class="primary" data-action="cart" part="primary">${esc(w.addToCart(s.selected))}</button>
<button type="button" data-action="body" part="see-body">${esc(w.seeBody)}</button>
<button type="button" data-action="restart">${esc(w.startOver)}</button></div>
<div data-body hidden part="body-view"><h3>${esc(w.bodyTitle)}</h3><p role="status"></p>
<div class="views actions" role="group" aria-label="${esc(w.bodyViews)}" hidden>${[
      "front",
      "side",
      "back",
    ]
      .map((v) => `<button type="button" data-action="view" data-view="${v}">${esc(w[v])}</button>`)
      .join("")}</div>
<div class="view"></div><ul class="legend" aria-label="${esc(w.legend)}" hidden>${legend}</ul></div>
${this.#rememberHtml()}</section>`;
  }
}
