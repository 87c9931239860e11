// <bodyfit-size-advisor>: the facade a shop's page loads (docs/size-advisor.md). Only this file is
// fetched before the shopper interacts: a button in a box of fixed height (the host's own, so
// nothing moves when it upgrades or opens) and the attribute plumbing. The advisor itself (panel.js:
// the dialog, the sizing engine, its wasm and data) is imported on the first pointer or keyboard
// intent, and the 3D body only when the shopper asks to see it.

// The facade's label in each catalogue language (the rest of the words live in messages.js).
const kFacadeLabel = { en: "Find my size", de: "Meine Größe finden" };
const kFacadeDone = { en: "Your size:", de: "Ihre Größe:" };

const kStyle = `
:host{display:block;box-sizing:border-box;height:var(--bodyfit-facade-height,44px);contain:layout;
font:var(--bodyfit-font,inherit);color:var(--bodyfit-fg,#1d2127)}
:host([hidden]){display:none}
button{box-sizing:border-box;height:100%;min-width:44px;padding:0 1em;font:inherit;cursor:pointer;
color:var(--bodyfit-accent-fg,#fff);background:var(--bodyfit-accent,#1f5fbf);border:0;
border-radius:var(--bodyfit-radius,6px)}
button:hover{filter:brightness(1.1)}
button:focus-visible{outline:3px solid var(--bodyfit-focus,#ffbf47);outline-offset:2px}`;

function languageOf(locale) {
  const language = String(locale || "en")
    .toLowerCase()
    .split(/[-_]/)[0];
  return language in kFacadeLabel ? language : "en";
}

export class SizeAdvisorElement extends HTMLElement {
  static observedAttributes = ["chart", "in-stock", "sex", "units", "locale", "fit", "model-base"];

  #button;
  #panel = null; // the loaded advisor (panel.js), null until the first interaction
  #loading = null;
  #size = null; // the last recommended or selected size, shown on the button

  constructor() {
    super();
    const root = this.attachShadow({ mode: "open" });
    root.innerHTML = `<style>${kStyle}</style><button type="button" part="button"></button>`;
    this.#button = root.querySelector("button");
    this.#button.setAttribute("aria-haspopup", "dialog");
    this.#button.addEventListener("click", () => this.open());
    // Intent before the click starts the download a little earlier; nothing runs until then.
    for (const type of ["pointerenter", "focus"])
      this.#button.addEventListener(type, () => this.#load().catch(() => {}), { once: true });
    this.#label();
  }

  attributeChangedCallback(name) {
    if (name === "locale") this.#label();
    this.#panel?.attributeChanged(name);
  }

  /** Opens the advisor (loading it first if needed). */
  async open() {
    let panel;
    try {
      panel = await this.#load();
    } catch (e) {
      this.dispatchEvent(
        new CustomEvent("error", {
          detail: { code: "Engine", message: String(e?.message ?? e), field: null },
          bubbles: true,
          composed: true,
        }),
      );
      return;
    }
    panel.open();
  }

  /** Closes the advisor's dialog, if open. */
  close() {
    this.#panel?.close("api");
  }

  /** Deletes every measurement the advisor holds, in memory and remembered on this device. */
  forget() {
    if (this.#panel) this.#panel.forget();
    else globalThis.localStorage?.removeItem("bodyfit-size-advisor");
  }

  /** The facade's button shows the shopper's size once there is one (panel.js calls this). */
  setSize(size) {
    this.#size = size;
    this.#label();
  }

  /** The facade's button, so the dialog can give focus back to it. */
  get facadeButton() {
    return this.#button;
  }

  #label() {
    const language = languageOf(this.getAttribute("locale"));
    this.#button.textContent =
      this.#size == null ? kFacadeLabel[language] : `${kFacadeDone[language]} ${this.#size}`;
  }

  #load() {
    this.#loading ??= import("./panel.js").then(({ AdvisorPanel }) => {
      this.#panel = new AdvisorPanel(this, this.shadowRoot);
      return this.#panel;
    });
    this.#loading.catch(() => (this.#loading = null)); // a failed download may be retried
    return this.#loading;
  }
}

if (!customElements.get("bodyfit-size-advisor"))
  customElements.define("bodyfit-size-advisor", SizeAdvisorElement);
